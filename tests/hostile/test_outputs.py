"""Hostile outputs: output paths that are devices, FIFOs or symlinks, outputs that are the command's own inputs,
outputs whose directory is missing or is a file (c1 data loss); bad snapshot intervals and trailing slashes;
a full disk (the message names the path); strict JSON on stdout."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tests.hostile.harness import Case, Call, check_case, params, registrar, DEFAULT_TIMEOUT, strict_constant
from tests.hostile.inputs import (TINY_SPEC, base, cal, est, field_scene, make_mknod, mkdir_existing,
                                  partial_case, scene_case, sim, write)

CASES: list[Case] = []
case = registrar(CASES)


def make_target(d: Path, kind: str, name: str):
    """An output path of ``kind``: (path, expect, msg_contains, drain, allow)."""
    p = d / name
    if kind == "fifo":
        os.mkfifo(p)
        return "error_or_ok", (), (name,)
    if kind == "null":
        make_mknod(p, (1, 3))
        return "error_or_ok", (), ()
    if kind == "full":
        make_mknod(p, (1, 7))
        return "error", (name,), ()          # write-through fails with ENOSPC: the message names the path
    if kind == "symlink":
        (d / "precious.dat").write_bytes(b"precious bytes\n")
        os.symlink("precious.dat", p)
        return "error", (), ()
    if kind == "symlink_dir":
        (d / "elsewhere").mkdir()
        os.symlink("elsewhere", p)
        return "error", (), ()
    raise ValueError(kind)


def _out_case(kind, slot):
    def setup(d, a, fx):
        base(d, a)
        write(d, "tiny.toml", TINY_SPEC)
        if slot == "simulate-o":
            target = "target.csv"
            args_fn = lambda: sim("s.toml", target)  # noqa: E731
            allow = (target,)
        elif slot == "snapshots":
            target = "target.npz"
            args_fn = lambda: sim("s.toml", "out.csv", "--snapshots", target)  # noqa: E731
            allow = ("out.csv", target)
        elif slot == "calibrate":
            target = "target.npz"
            args_fn = lambda: cal("--spec", "tiny.toml", "--out", target)  # noqa: E731
            allow = (target,)
        elif slot == "estimate-plot":
            target = "target.png"
            args_fn = lambda: est("sig.csv", "--plot", target)  # noqa: E731
            allow = (target,)
        elif slot == "plot-signal":
            target = "target.png"
            args_fn = lambda: ["plot", "signal", "sig.csv", "-o", target]  # noqa: E731
            allow = (target,)
        expect, contains, drain = make_target(d, kind, target)
        # an exit-0 run may write *through* the node (its inode, mode and device stay: checked by `tree`)
        # but may create nothing else except the regular outputs of the slot
        allow_ok = tuple(x for x in allow if x != target)
        return Call(args_fn(), expect=expect, msg_contains=contains, drain=drain, allow=allow_ok,
                    timeout=40 if slot == "calibrate" else DEFAULT_TIMEOUT)
    return setup


for _slot, _kinds in [("simulate-o", ("fifo", "null", "full", "symlink", "symlink_dir")),
                      ("snapshots", ("fifo", "null", "full", "symlink")),
                      ("calibrate", ("fifo", "null", "full", "symlink")),
                      ("estimate-plot", ("null", "symlink")),
                      ("plot-signal", ("fifo", "symlink"))]:
    for _k in _kinds:
        case("c1", f"output-{_slot}-{_k}", _out_case(_k, _slot),
             slow=(_slot, _k) in {("snapshots", "null"), ("calibrate", "null"), ("plot-signal", "fifo"),
                                  ("simulate-o", "symlink_dir")})


def _overwrite(make_args, prep=None):
    def setup(d, a, fx):
        base(d, a)
        a.copy("snap", d, "snap.npz")
        if prep:
            prep(d)
        return Call(make_args(d))
    return setup


def _hardlink(d):
    os.link(d / "s.toml", d / "hard.toml")


def _symlink_in(d):
    os.symlink("s.toml", d / "alias.toml")


def _spec_with_scene(d):
    write(d, "base.toml", "[chain]\ngrains = 100\n")
    write(d, "spec.toml", "[calibration]\nvi = [0.1]\ndepths = [20, 40]\nscene = \"base.toml\"\n")


def _subdir(d):
    (d / "sub").mkdir()


OVERWRITES = {
    "simulate-o-is-scene": (lambda d: sim("s.toml", "s.toml"), None),
    "simulate-o-is-scene-other-spelling": (lambda d: sim("s.toml", "sub/../s.toml"), _subdir),
    "simulate-o-is-scene-absolute": (lambda d: sim("s.toml", str(d / "s.toml")), None),
    "simulate-o-hardlink-of-scene": (lambda d: sim("s.toml", "hard.toml"), _hardlink),
    "simulate-o-symlink-to-scene": (lambda d: sim("s.toml", "alias.toml"), _symlink_in),
    "simulate-o-equals-snapshots-csv": (lambda d: sim("s.toml", "x.csv", "--snapshots", "x.csv"), None),
    "simulate-o-equals-snapshots-npz": (lambda d: sim("s.toml", "x.npz", "--snapshots", "x.npz"), None),
    "simulate-snapshots-is-scene": (lambda d: sim("s.toml", "out.csv", "--snapshots", "s.toml"), None),
    "calibrate-out-is-scene": (lambda d: cal("--scene", "s.toml", "--vi", "0.1", "--depths", "20,40",
                                             "--out", "s.toml"), None),
    "calibrate-out-is-spec": (lambda d: cal("--spec", "spec.toml", "--out", "spec.toml"), _spec_with_scene),
    "calibrate-out-is-spec-scene": (lambda d: cal("--spec", "spec.toml", "--out", "base.toml"), _spec_with_scene),
    "estimate-plot-is-signal": (lambda d: est("sig.csv", "--plot", "sig.csv"), None),
    "estimate-plot-is-table": (lambda d: est("sig.csv", "--plot", "t.npz"), None),
    "estimate-plot-is-scene": (lambda d: est("sig.csv", "--scene", "s.toml", "--plot", "s.toml"), None),
    "plot-signal-o-is-signal": (lambda d: ["plot", "signal", "sig.csv", "-o", "sig.csv"], None),
    "plot-snapshots-o-is-input": (lambda d: ["plot", "snapshots", "snap.npz", "-o", "snap.npz"], None),
}
_SLOW_OVERWRITES = {"simulate-o-is-scene-absolute", "simulate-o-equals-snapshots-csv", "calibrate-out-is-spec",
                    "estimate-plot-is-scene", "plot-snapshots-o-is-input", "estimate-plot-is-table"}
for _name, (_fn, _prep) in OVERWRITES.items():
    case("c1", f"overwrite-{_name}", _overwrite(_fn, _prep), slow=_name in _SLOW_OVERWRITES)


def _file_as_dir(d):
    write(d, "plain", "not a directory\n")


PARTIALS = {
    "simulate-snapshots-missing-dir": (lambda d: sim("s.toml", "out.csv", "--snapshots", "missing/x.npz"), None,
                                       ("missing/x.npz",)),
    "simulate-o-missing-dir": (lambda d: sim("s.toml", "missing/out.csv"), None, ("missing/out.csv",)),
    "simulate-snapshots-is-directory": (lambda d: sim("s.toml", "out.csv", "--snapshots", "existing"),
                                        mkdir_existing, ("existing",)),
    "simulate-snapshots-parent-is-file": (lambda d: sim("s.toml", "out.csv", "--snapshots", "plain/x.npz"),
                                          _file_as_dir, ("plain/x.npz",)),
    "simulate-o-parent-is-file": (lambda d: sim("s.toml", "plain/out.csv"), _file_as_dir, ("plain/out.csv",)),
    "estimate-plot-missing-dir": (lambda d: est("sig.csv", "--plot", "missing/p.png"), None, ("missing/p.png",)),
    "plot-signal-missing-dir": (lambda d: ["plot", "signal", "sig.csv", "-o", "missing/p.png"], None,
                                ("missing/p.png",)),
    "calibrate-out-missing-dir": (lambda d: cal("--scene", "s.toml", "--vi", "0.1", "--depths", "20,40",
                                                "--out", "missing/t.npz"), None, ("missing/t.npz",)),
    "calibrate-out-parent-is-file": (lambda d: cal("--scene", "s.toml", "--vi", "0.1", "--depths", "20,40",
                                                   "--out", "plain/t.npz"), _file_as_dir, ("plain/t.npz",)),
}
for _name, (_fn, _prep, _contains) in PARTIALS.items():
    case("c1", f"partial-{_name}", partial_case(_fn, _prep, _contains),
         slow=_name in ("simulate-o-missing-dir", "plot-signal-missing-dir", "calibrate-out-missing-dir",
                        "calibrate-out-parent-is-file", "simulate-o-parent-is-file"))


for _val in ("nan", "inf", "1e-300"):
    case("c3", f"simulate-snapshot-interval-{_val}",
         (lambda val: lambda d, a, fx: (base(d, a), Call(sim("s.toml", "out.csv", "--snapshots", "snap.npz",
                                                             "--snapshot-interval", val)))[1])(_val))


MINOR = {
    "snapshot-interval-0": lambda d: sim("s.toml", "out.csv", "--snapshots", "snap.npz", "--snapshot-interval", "0"),
    "snapshot-interval-negative": lambda d: sim("s.toml", "out.csv", "--snapshots", "snap.npz",
                                                "--snapshot-interval=-1"),
    "o-trailing-slash-missing-dir": lambda d: sim("s.toml", "outdir/"),
    "o-trailing-slash-existing-dir": lambda d: sim("s.toml", "existing/"),
    "calibrate-out-trailing-slash": lambda d: cal("--scene", "s.toml", "--vi", "0.1", "--depths", "20,40",
                                                  "--out", "tdir/"),
}
for _name, _fn in MINOR.items():
    case("c4", f"minor-{_name}", partial_case(lambda d, fn=_fn: fn(d), mkdir_existing if "existing" in _name else None))


def _units_json_case(text):
    def check(d, r):
        json.loads(r.stdout, parse_constant=strict_constant)
    return scene_case(text, lambda: ["units", "hostile.toml", "--json"], expect="error_or_ok", check_ok=check)


case("c4", "units-json-strict-huge-mass", _units_json_case(field_scene("chain", "mass", "1e300")))
case("c4", "units-json-strict-tiny-gravity", _units_json_case(field_scene("chain", "gravity", "1e-300")))
case("c4", "units-json-strict-huge-coefficient", _units_json_case(field_scene("chain", "contact_coefficient",
                                                                               "1e300")))


def _full_case(make_args, target):
    def setup(d, a, fx):
        base(d, a)
        make_mknod(d / target, (1, 7))
        return Call(make_args(), msg_contains=(target, "space"))
    return setup


case("c5", "enospc-names-path-estimate-plot", _full_case(lambda: est("sig.csv", "--plot", "full.png"), "full.png"))
case("c5", "enospc-names-path-plot-signal", _full_case(lambda: ["plot", "signal", "sig.csv", "-o", "full.png"],
                                                       "full.png"))


@pytest.mark.parametrize("c", params(CASES))
def test_hostile(c: Case, tmp_path, assets, request):
    check_case(c, tmp_path, assets, request)
