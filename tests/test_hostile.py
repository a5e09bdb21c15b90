"""Hostile-input tests of the command line (issue 12).

Every case runs the command line in its own ``tmp_path`` (cwd): in this process through
``minefinder.cli.run`` (fast), or -- for the cases that could hang or allocate if a guard regressed (FIFOs,
devices, oversized inputs, runs that would not fit) -- as ``python -m minefinder ...`` in a subprocess with
the package taken from ``$MINEFINDER_SRC`` (default: the repository root), under an address-space limit
(``RLIMIT_AS``, 4 GiB) and a wall-clock timeout. Unless a case says otherwise it asserts:

* exit code 2, stderr exactly one line starting ``error: ``, no ``Traceback`` anywhere;
* nothing left behind and nothing changed: the directory tree (names, file types, inodes, permission
  bits, device numbers, symlink targets, file contents) is identical before and after;
* the refusal was cheap: no timeout, and (subprocess cases) peak RSS below 1 GiB.

Classes (the test ids start with them), after the sections of the issue:

* ``c1`` data loss: device / FIFO / symlink outputs, outputs that are inputs, partial outputs;
* ``c2`` unbounded inputs: non-regular or oversized input files, expanding tables, scenes and grids that
  would allocate or run for days;
* ``c3`` tracebacks: edge values in scenes, table metadata, flags and calibration specs;
* ``c4`` silently wrong: corrupt tables, ignored flags, records contradicting their contract, numerics;
* ``c5`` unclear messages: errors without a path, BOM, control characters, huge values, spec messages.

Where the issue allows an alternative to refusing, the case accepts it explicitly: output devices may be
*written through* (exit 0, node untouched); records that contradict their contract may give exit 0 with a
non-empty ``warnings`` list in ``estimate --json``; the numerics cases accept exit 0 when the answer is
right (checked against a physical bound or a reference run) or a ``warning`` on stderr.

Plus: two concurrent ``calibrate`` runs on one ``--out``; a ``kill -9`` + ``--resume`` with two specs; a
hypothesis property test over generated scene TOML documents. ``-m slow`` adds the longer variants.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import resource
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

SRC = os.environ.get("MINEFINDER_SRC") or str(Path(__file__).resolve().parent.parent)
MEM_LIMIT = 4 << 30            # RLIMIT_AS of every child
RSS_LIMIT = 1 << 30            # a refusal must not have needed this much memory
DEFAULT_TIMEOUT = 10.0         # a refusal takes < 2 s; a hang is a failure
HUGE_INT = 10 ** 400           # an integer above 1e308
SPARSE_SIZE = 2 << 30          # oversized (sparse) input files
BIG_TEXT = 5_000_000           # a 5 MB value inside a TOML file


# ==========================================================================================================
# running the command line
# ==========================================================================================================
def _child_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["MPLBACKEND"] = "Agg"
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.setdefault("NUMBA_CACHE_DIR", os.path.join(tempfile.gettempdir(), "minefinder-hostile-numba-cache"))
    env.pop("PYTHONWARNINGS", None)          # RuntimeWarnings must not leak; do not hide them
    env["COLUMNS"] = "200"
    return env


def _limit_memory(limit=MEM_LIMIT):
    def preexec():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    return preexec


@dataclass
class Result:
    args: list
    rc: int | None
    stdout: str
    stderr: str
    timed_out: bool
    maxrss: int           # bytes
    seconds: float

    def describe(self) -> str:
        tail = self.stderr.strip().splitlines()[-3:]
        return (f"minefinder {' '.join(map(_short, self.args))}\n  rc={self.rc} timed_out={self.timed_out} "
                f"maxrss={self.maxrss / 2**20:.0f} MiB t={self.seconds:.1f}s\n  stderr tail: {tail!r}")


def _short(a) -> str:
    a = str(a)
    return a if len(a) < 80 else a[:60] + f"...({len(a)} chars)"


def start_cli(args, cwd, *, mem=MEM_LIMIT, stdout=None, stderr=None):
    return subprocess.Popen([sys.executable, "-m", "minefinder", *map(str, args)], cwd=cwd, env=_child_env(),
                            stdin=subprocess.DEVNULL, stdout=stdout if stdout is not None else subprocess.DEVNULL,
                            stderr=stderr if stderr is not None else subprocess.PIPE,
                            preexec_fn=_limit_memory(mem), start_new_session=True)


def run_cli(args, cwd, *, timeout=DEFAULT_TIMEOUT, mem=MEM_LIMIT) -> Result:
    """Run the CLI; capture output in unlinked temporary files (never in ``cwd``); measure peak RSS."""
    args = [str(a) for a in args]
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.monotonic()
        proc = subprocess.Popen([sys.executable, "-m", "minefinder", *args], cwd=cwd, env=_child_env(),
                                stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                                preexec_fn=_limit_memory(mem), start_new_session=True)
        timed_out, status, ru = False, None, None
        deadline = t0 + timeout
        while True:
            pid, status, ru = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() > deadline:
                timed_out = True
                with _suppress():
                    os.killpg(proc.pid, signal.SIGKILL)
                _, status, ru = os.wait4(proc.pid, 0)
                break
            time.sleep(0.01)
        proc.returncode = os.waitstatus_to_exitcode(status)
        _reap_group(proc.pid)
        seconds = time.monotonic() - t0
        out.seek(0)
        err.seek(0)
        return Result(args, None if timed_out else proc.returncode, out.read().decode("utf-8", "replace"),
                      err.read().decode("utf-8", "replace"), timed_out, ru.ru_maxrss * 1024, seconds)


def run_inproc(args, cwd) -> Result:
    """Run ``minefinder.cli.run(args)`` in this process with ``cwd`` as working directory; capture both
    streams (Python warnings that reach stderr included)."""
    import contextlib
    import io

    from minefinder.cli import run

    args = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    t0 = time.monotonic()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = run(args)
    finally:
        os.chdir(old)
    return Result(args, rc, out.getvalue(), err.getvalue(), False, 0, time.monotonic() - t0)


def _reap_group(pgid):
    """Kill whatever the child left running in its process group (loky workers of a killed run)."""
    with _suppress():
        os.killpg(pgid, signal.SIGKILL)


class _suppress:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return exc[0] is not None and issubclass(exc[0], (OSError, ProcessLookupError))


# ==========================================================================================================
# the directory before and after
# ==========================================================================================================
def _entry(p: Path):
    st = os.lstat(p)
    kind = stat.S_IFMT(st.st_mode)
    info = {"mode": st.st_mode, "ino": st.st_ino}
    if stat.S_ISLNK(st.st_mode):
        info["link"] = os.readlink(p)
    elif stat.S_ISREG(st.st_mode):
        info["size"] = st.st_size
        if st.st_size <= 64 << 20:
            h = hashlib.sha256()
            with open(p, "rb") as fh:
                for chunk in iter(lambda: fh.read(1 << 20), b""):
                    h.update(chunk)
            info["sha"] = h.hexdigest()
        else:
            info["mtime"] = st.st_mtime_ns
    elif kind in (stat.S_IFCHR, stat.S_IFBLK):
        info["rdev"] = st.st_rdev
    return info


def tree(root: Path) -> dict:
    out = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            p = Path(dirpath, name)
            out[str(p.relative_to(root))] = _entry(p)
    return out


def tree_diff(before: dict, after: dict, allowed=()) -> list[str]:
    problems = []
    for k in sorted(set(before) | set(after)):
        if any(k == a or k.startswith(a.rstrip("/") + "/") for a in allowed):
            continue
        if k not in after:
            problems.append(f"removed {k}")
        elif k not in before:
            problems.append(f"left behind {k} ({_node_kind(after[k])})")
        elif before[k] != after[k]:
            problems.append(f"changed {k}: {before[k]} -> {after[k]}")
    return problems


def _node_kind(info):
    m = info["mode"]
    return ("dir" if stat.S_ISDIR(m) else "link" if stat.S_ISLNK(m) else "fifo" if stat.S_ISFIFO(m)
            else "chardev" if stat.S_ISCHR(m) else "file")


# ==========================================================================================================
# shared inputs: a small scene, its signal, a small table, a snapshot archive (built once by the CLI itself)
# ==========================================================================================================
SCENE = """\
[chain]
grains = 200

[[impurity]]
depth = 80
count = 5
mass = 0.5

[impulse]
velocity = 0.1

[sensor]
grains = [1]
sample_interval = 0.002
duration = "auto"
"""

PRISTINE = """\
[chain]
grains = {grains}
{chain_extra}
[impulse]
velocity = {vi!r}

[sensor]
grains = [1]
sample_interval = {si!r}
duration = {duration}
{solver}
"""

SPEC = """\
[calibration]
vi = [0.05, 0.1]
depths = [20, 40, 80, 120]

[scene.chain]
grains = 200
"""

TINY_SPEC = """\
[calibration]
vi = [0.1]
depths = [20, 40]

[scene.chain]
grains = 100
"""


@dataclass
class Assets:
    root: Path
    scene: Path
    sig: Path
    table: Path
    snap: Path
    n3_table: Path

    def copy(self, name, dst: Path, as_name=None) -> Path:
        target = dst / (as_name or getattr(self, name).name)
        shutil.copyfile(getattr(self, name), target)
        return target


@pytest.fixture(scope="session")
def assets(tmp_path_factory) -> Assets:
    root = tmp_path_factory.mktemp("assets")
    (root / "scene.toml").write_text(SCENE)
    (root / "spec.toml").write_text(SPEC)
    r = run_inproc(["simulate", "scene.toml", "-o", "sig.csv", "--snapshots", "snap.npz", "-q"], root)
    assert r.rc == 0, r.describe()
    r = run_inproc(["calibrate", "--spec", "spec.toml", "--out", "table.npz", "--backend", "serial", "-q"], root)
    assert r.rc == 0, r.describe()
    # The children's numba cache (their own NUMBA_CACHE_DIR) is filled once here, with time to compile, so no
    # case's short timeout is spent compiling.
    r = run_cli(["simulate", "scene.toml", "-o", "warm.csv", "-q"], root, timeout=600)
    assert r.rc == 0, r.describe()
    n3 = Path(SRC) / "calibration" / "paper-n3.npz"
    if not n3.is_file():   # installed layout
        n3 = Path(SRC) / "minefinder" / "calibration" / "paper-n3.npz"
    return Assets(root, root / "scene.toml", root / "sig.csv", root / "table.npz", root / "snap.npz", n3)


@pytest.fixture(scope="session")
def signal_arrays(assets):
    """(t, v) of the shared signal, read with numpy (not minefinder)."""
    data = np.loadtxt(assets.sig, delimiter=",", comments="#", skiprows=2)
    return data[:, 0], data[:, 1]


def write_signal_csv(path: Path, t, v, units="program"):
    with open(path, "w") as fh:
        if units:
            fh.write(f"# units: {units}\n")
        fh.write("t,v\n")
        for a, b in zip(t, v):
            fh.write(f"{float(a)!r},{float(b)!r}\n")


def table_with(src: Path, dst: Path, *, meta=None, fits=None, arrays=None, raw_meta=None, raw_fits=None):
    """Copy a table, changing its metadata (a function of the dict), fits or arrays (name -> function)."""
    with np.load(src, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    m = json.loads(str(data["meta"][()]))
    if meta is not None:
        m = meta(m)
    data["meta"] = np.array(raw_meta if raw_meta is not None else json.dumps(m))
    if fits is not None or raw_fits is not None:
        f = json.loads(str(data["fits"][()]))
        data["fits"] = np.array(raw_fits if raw_fits is not None else json.dumps(fits(f)))
    for name, fn in (arrays or {}).items():
        data[name] = fn(data[name].copy())
    with open(dst, "wb") as fh:
        np.savez_compressed(fh, **data)
    return dst


def bomb_table(src: Path, dst: Path, name: str, shape: tuple, dtype=np.float32):
    """A table whose array ``name`` has ``shape`` of zeros, streamed compressed (small file, huge array)."""
    with np.load(src, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    with zipfile.ZipFile(dst, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for k, a in data.items():
            if k == name:
                continue
            with zf.open(k + ".npy", "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, a, allow_pickle=False)
        with zf.open(name + ".npy", "w", force_zip64=True) as fh:
            hdr = {"descr": np.lib.format.dtype_to_descr(np.dtype(dtype)), "fortran_order": False, "shape": shape}
            np.lib.format.write_array_header_1_0(fh, hdr)
            remaining = int(np.prod(shape)) * np.dtype(dtype).itemsize
            block = bytes(64 << 20)
            while remaining > 0:
                n = min(remaining, len(block))
                fh.write(block[:n])
                remaining -= n
    return dst


@pytest.fixture(scope="session")
def bombs(assets, tmp_path_factory):
    root = tmp_path_factory.mktemp("bombs")
    with np.load(assets.table) as z:
        V, D, M, _ = z["template"].shape
    return {
        # 1.4 GB of float32 templates (V, D, M, L) in a ~6 MB file; the metadata says L = 160
        "template": bomb_table(assets.table, root / "template_bomb.npz", "template", (V, D, M, 45_000_000)),
        # 1.2 GB pristine signals (V, P); the metadata says P ~ 5000
        "pristine_v": bomb_table(assets.table, root / "pristine_bomb.npz", "pristine_v", (V, 150_000_000)),
    }


def make_mknod(path: Path, major_minor):
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(*major_minor))
    except (PermissionError, OSError) as exc:
        pytest.skip(f"cannot create a character device here ({exc})")
    return path


# ==========================================================================================================
# the cases
# ==========================================================================================================
@dataclass
class Call:
    args: list
    expect: str = "error"          # error | error_or_warning | ok | error_or_ok
    msg_contains: tuple = ()       # substrings the error line must contain (any-of groups: tuple of tuples)
    msg_excludes: tuple = (".tmp",)
    max_stderr: int = 2000         # a one-line error longer than this is not a clear message
    allow: tuple = ()              # paths (relative) that an exit-0 run may create or change
    check_ok: Callable | None = None   # extra check of an exit-0 run: fn(tmp_path, result)
    drain: tuple = ()              # FIFOs to read from while the command runs (write-through allowed)
    timeout: float = DEFAULT_TIMEOUT
    rss_limit: int = RSS_LIMIT


@dataclass
class Case:
    cls: str
    name: str
    setup: Callable                # fn(d: Path, a: Assets, fx: dict) -> Call
    marks: tuple = ()
    needs: tuple = ()              # extra fixtures: "bombs", "signal_arrays"

    @property
    def subprocess(self) -> bool:
        """Cases a regression could turn into a hang or a huge allocation run in a bounded subprocess."""
        return self.cls == "c2" or any(k in self.name for k in ("fifo", "chardev", "numerics"))


CASES: list[Case] = []


def case(cls, name, setup, marks=(), needs=(), slow=False):
    """Register a case; ``slow`` ones (more variants of a failure already covered by default, and the
    numerics cases, which compile and run reference simulations) need ``-m slow``."""
    slow = slow or name.startswith("numerics-")
    CASES.append(Case(cls, name, setup, tuple(marks) + ((pytest.mark.slow,) if slow else ()), needs))


def write(d: Path, name: str, text: str | bytes) -> Path:
    p = d / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return p


def sim(scene_name="s.toml", out="out.csv", *extra):
    return ["simulate", scene_name, "-o", out, "-q", *extra]


def est(sig="sig.csv", *extra, vi="0.1", table="t.npz"):
    return ["estimate", sig, "--vi", vi, "--table", table, "--json", *extra]


def cal(*extra):
    return ["calibrate", "--backend", "serial", "-q", *extra]


def base(d, a):
    """The usual inputs of a case: s.toml (scene), sig.csv (its signal), t.npz (its table)."""
    write(d, "s.toml", SCENE)
    a.copy("sig", d, "sig.csv")
    a.copy("table", d, "t.npz")


def scene_with(chain="", impurity="", impulse="velocity = 0.1", sensor=None, solver="", top="", grains=200,
               duration='"auto"'):
    sensor = sensor if sensor is not None else f"grains = [1]\nsample_interval = 0.002\nduration = {duration}"
    text = f"{top}\n[chain]\ngrains = {grains}\n{chain}\n\n[impulse]\n{impulse}\n\n[sensor]\n{sensor}\n"
    if impurity:
        text += f"\n[[impurity]]\n{impurity}\n"
    if solver:
        text += f"\n[solver]\n{solver}\n"
    return text


# ---------------------------------------------------------------------------------------------------------
# c1: data loss
# ---------------------------------------------------------------------------------------------------------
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


def _partial(make_args, prep=None, contains=()):
    def setup(d, a, fx):
        base(d, a)
        if prep:
            prep(d)
        return Call(make_args(d), msg_contains=contains)
    return setup


def _mkdir_existing(d):
    (d / "existing").mkdir()


def _file_as_dir(d):
    write(d, "plain", "not a directory\n")


PARTIALS = {
    "simulate-snapshots-missing-dir": (lambda d: sim("s.toml", "out.csv", "--snapshots", "missing/x.npz"), None,
                                       ("missing/x.npz",)),
    "simulate-o-missing-dir": (lambda d: sim("s.toml", "missing/out.csv"), None, ("missing/out.csv",)),
    "simulate-snapshots-is-directory": (lambda d: sim("s.toml", "out.csv", "--snapshots", "existing"),
                                        _mkdir_existing, ("existing",)),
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
    case("c1", f"partial-{_name}", _partial(_fn, _prep, _contains),
         slow=_name in ("simulate-o-missing-dir", "plot-signal-missing-dir", "calibrate-out-missing-dir",
                        "calibrate-out-parent-is-file", "simulate-o-parent-is-file"))


# ---------------------------------------------------------------------------------------------------------
# c2: unbounded inputs
# ---------------------------------------------------------------------------------------------------------
def _input_case(make_args, kind, name):
    def setup(d, a, fx):
        base(d, a)
        p = d / name
        if kind == "fifo":
            os.mkfifo(p)             # nobody writes: a reader that opens it blocks forever
        elif kind == "zero":
            os.symlink("/dev/zero", p)
        elif kind == "null":
            make_mknod(p, (1, 3))
        elif kind == "sparse":
            with open(p, "wb") as fh:
                fh.write(b"# units: program\nt,v\n0,-0.1\n" if name.endswith(".csv") else
                         b"[chain]\ngrains = 200\n" if name.endswith(".toml") else b"PK\x03\x04")
                fh.truncate(SPARSE_SIZE)
        return Call(make_args(name), msg_contains=(name,))
    return setup


INPUTS = {
    "estimate-signal": lambda n: est(n),
    "estimate-table": lambda n: est("sig.csv", table=n),
    "estimate-scene": lambda n: est("sig.csv", "--scene", n),
    "simulate-scene": lambda n: sim(n),
    "units-scene": lambda n: ["units", n],
    "calibrate-spec": lambda n: cal("--spec", n, "--out", "t2.npz"),
    "calibrate-scene": lambda n: cal("--scene", n, "--out", "t2.npz"),
    "table-show": lambda n: ["table", "show", n],
    "plot-signal": lambda n: ["plot", "signal", n, "-o", "p.png"],
    "plot-snapshots": lambda n: ["plot", "snapshots", n, "-o", "p.png"],
}
_SUFFIX = {"estimate-signal": ".csv", "estimate-table": ".npz", "estimate-scene": ".toml", "simulate-scene": ".toml",
           "units-scene": ".toml", "calibrate-spec": ".toml", "calibrate-scene": ".toml", "table-show": ".npz",
           "plot-signal": ".csv", "plot-snapshots": ".npz"}
_DEFAULT_INPUTS = {("fifo", "estimate-signal"), ("fifo", "simulate-scene"), ("fifo", "plot-signal"),
                   ("zero", "estimate-signal"), ("sparse", "estimate-signal"), ("sparse", "simulate-scene"),
                   ("sparse", "calibrate-spec")}
for _slot, _fn in INPUTS.items():
    for _kind in ("fifo", "zero", "sparse"):
        if _kind == "zero" and _slot not in ("estimate-signal", "estimate-table", "simulate-scene",
                                             "calibrate-spec", "plot-signal"):
            continue
        if _kind == "sparse" and _slot in ("plot-snapshots", "calibrate-scene", "estimate-scene"):
            continue
        case("c2", f"input-{_kind}-{_slot}", _input_case(_fn, _kind, "in" + _SUFFIX[_slot]),
             slow=(_kind, _slot) not in _DEFAULT_INPUTS)
case("c2", "input-chardev-estimate-signal", _input_case(INPUTS["estimate-signal"], "null", "in.csv"), slow=True)


def _bomb_case(which, command):
    def setup(d, a, fx):
        base(d, a)
        os.symlink(fx["bombs"][which], d / "bomb.npz")
        args = est("sig.csv", table="bomb.npz") if command == "estimate" else ["table", "show", "bomb.npz"]
        return Call(args, msg_contains=("bomb.npz",), timeout=30)
    return setup


for _which in ("template", "pristine_v"):
    for _cmd in ("estimate", "table-show"):
        case("c2", f"table-expands-{_which}-{_cmd}", _bomb_case(_which, _cmd), needs=("bombs",))


def _scene_case(text, make_args=None, contains=(), expect="error", timeout=DEFAULT_TIMEOUT, check_ok=None,
                allow=()):
    def setup(d, a, fx):
        base(d, a)
        write(d, "hostile.toml", text)
        args = make_args() if make_args else sim("hostile.toml")
        return Call(args, msg_contains=contains, expect=expect, timeout=timeout, check_ok=check_ok, allow=allow)
    return setup


HUGE_SCENES = {
    "grains-1e9": scene_with(grains=1_000_000_000, duration="1.0"),
    "grains-1e12": scene_with(grains=10 ** 12, duration="1.0"),
    "grains-1e9-auto": scene_with(grains=1_000_000_000),
    "duration-1e6": scene_with(duration="1e6"),
    "duration-1e7-coarse-samples": scene_with(sensor="grains = [1]\nsample_interval = 1e4\nduration = 1e7"),
    "sample-interval-1e-9": scene_with(sensor="grains = [1]\nsample_interval = 1e-9\nduration = \"auto\""),
    "dt-1e-12": scene_with(solver="method = \"srkn4\"\ndt = 1e-12"),
    "dt-1e-9-verlet": scene_with(solver="method = \"verlet\"\ndt = 1e-9"),
    "many-sensors": scene_with(grains=2_000_000, sensor="grains = [1, 2000000]\nsample_interval = 1e-6\n"
                                                        "duration = 1000.0"),
}
for _name, _text in HUGE_SCENES.items():
    case("c2", f"scene-{_name}", _scene_case(_text), slow=_name in ("grains-1e9-auto", "dt-1e-9-verlet", "many-sensors"))
case("c2", "scene-snapshot-interval-1e-6",      # every step of 20 000 grains: > 1 GB of snapshots
     _scene_case(scene_with(grains=20000, duration="30.0"),
                 lambda: sim("hostile.toml", "out.csv", "--snapshots", "snap.npz", "--snapshot-interval", "1e-6"),
                 timeout=30))
case("c2", "units-grains-1e12", _scene_case(scene_with(grains=10 ** 12, duration="1.0"),
                                            lambda: ["units", "hostile.toml", "--json"], expect="error_or_ok"))

GRIDS = {
    "vi-geometric-1e9": ["--vi", "0.01:0.1:1000000000g"],
    "depths-1-to-1e12": ["--depths", "1:1e12:1"],
    "depths-step-1e-9": ["--depths", "20:180:1e-9"],
    "impurity-mass-geometric-1e8": ["--impurity-mass", "0.1:0.9:100000000g"],
    "runs-161000": ["--vi", "0.01:0.1:1000g", "--depths", "20:180:1"],
}
for _name, _flags in GRIDS.items():
    case("c2", f"calibrate-grid-{_name}",
         (lambda flags: lambda d, a, fx: (base(d, a), Call(cal("--scene", "s.toml", *flags, "--out", "t2.npz"))
                                          )[1])(_flags),
         slow=_name in ("depths-step-1e-9", "impurity-mass-geometric-1e8"))
case("c2", "calibrate-spec-grid-string-1e9",
     lambda d, a, fx: (write(d, "big.toml", '[calibration]\nvi = "0.01:0.1:1000000000g"\n[scene.chain]\n'
                                            'grains = 200\n'),
                       Call(cal("--spec", "big.toml", "--out", "t2.npz")))[1])


# ---------------------------------------------------------------------------------------------------------
# c3: tracebacks
# ---------------------------------------------------------------------------------------------------------
def _field_scene(section, key, value):
    """The shared scene with ``section.key = value`` (TOML source text of the value)."""
    sections = {"chain": {"grains": "200"}, "impurity": {"depth": "80", "count": "5", "mass": "0.5"},
                "impulse": {"velocity": "0.1"},
                "sensor": {"grains": "[1]", "sample_interval": "0.002", "duration": '"auto"'}, "solver": {}}
    sections[section][key] = value
    out = []
    for name, kv in sections.items():
        if not kv:
            continue
        out.append(f"[[{name}]]" if name == "impurity" else f"[{name}]")
        out += [f"{k} = {v}" for k, v in kv.items()]
        out.append("")
    return "\n".join(out)


HUGE_INT_FIELDS = [("chain", k) for k in ("grains", "diameter", "mass", "contact_coefficient", "exponent",
                                          "gravity", "top_load", "damping", "wall_contact_coefficient")] + \
                  [("impurity", k) for k in ("depth", "count", "mass", "contact_coefficient")] + \
                  [("impulse", "velocity"), ("sensor", "sample_interval"), ("sensor", "duration"),
                   ("solver", "dt")]
_DEFAULT_HUGE_INT = {("chain", "grains"), ("chain", "mass"), ("chain", "exponent"), ("chain", "gravity"),
                     ("impurity", "depth"), ("impulse", "velocity"), ("sensor", "duration"), ("solver", "dt")}
for _sec, _key in HUGE_INT_FIELDS:
    case("c3", f"scene-int-above-1e308-{_sec}.{_key}",
         _scene_case(_field_scene(_sec, _key, str(HUGE_INT)), contains=(_key,)),
         slow=(_sec, _key) not in _DEFAULT_HUGE_INT)
case("c3", "scene-int-above-1e308-sensor.grains",
     _scene_case(_field_scene("sensor", "grains", f"[1, {HUGE_INT}]"), contains=("grains",)))
case("c3", "units-int-above-1e308-chain.mass",
     _scene_case(_field_scene("chain", "mass", str(HUGE_INT)), lambda: ["units", "hostile.toml"],
                 contains=("mass",)), slow=True)

EXTREME_FLOATS = [("chain", "mass", "1e308"), ("chain", "mass", "5e-324"), ("chain", "contact_coefficient", "1e308"),
                  ("chain", "contact_coefficient", "5e-324"), ("chain", "gravity", "1e308"),
                  ("chain", "gravity", "5e-324"), ("chain", "exponent", "1e308"),
                  ("chain", "top_load", "1e308"), ("chain", "damping", "1e308"),
                  ("chain", "wall_contact_coefficient", "5e-324"), ("impurity", "mass", "1e308"),
                  ("impurity", "mass", "5e-324"), ("impulse", "velocity", "1e308"),
                  ("impulse", "velocity", "5e-324"), ("solver", "dt", "1e-308"), ("sensor", "sample_interval", "5e-324")]
_DEFAULT_EXTREME = {("chain", "mass", "1e308"), ("chain", "mass", "5e-324"), ("chain", "contact_coefficient", "5e-324"),
                    ("chain", "gravity", "5e-324"), ("chain", "exponent", "1e308"), ("chain", "top_load", "1e308"),
                    ("impulse", "velocity", "5e-324"), ("solver", "dt", "1e-308"),
                    ("chain", "wall_contact_coefficient", "5e-324")}
for _sec, _key, _val in EXTREME_FLOATS:
    case("c3", f"scene-extreme-{_sec}.{_key}={_val}", _scene_case(_field_scene(_sec, _key, _val), contains=(_key,)),
         slow=(_sec, _key, _val) not in _DEFAULT_EXTREME)

DEEP = 100_000
NESTED = {
    "array": "[chain]\ngrains = " + "[" * DEEP + "]" * DEEP + "\n",
    "inline-table": "x = " + "{a = " * DEEP + "1" + "}" * DEEP + "\n",
}
for _kind, _text in NESTED.items():
    for _slot, _fn in {"simulate": lambda: sim("hostile.toml"), "units": lambda: ["units", "hostile.toml"],
                       "calibrate-spec": lambda: cal("--spec", "hostile.toml", "--out", "t2.npz"),
                       "estimate-scene": lambda: est("sig.csv", "--scene", "hostile.toml")}.items():
        if _kind == "inline-table" and _slot not in ("simulate", "calibrate-spec"):
            continue
        case("c3", f"nested-{_kind}-100000-{_slot}", _scene_case(_text, _fn, contains=("hostile.toml",)),
             slow=(_kind, _slot) not in {("array", "simulate"), ("array", "calibrate-spec"),
                                         ("inline-table", "simulate")})

case("c3", "scene-one-grain-free-bottom",
     _scene_case(scene_with(grains=1, chain='gravity = 0.0\nbottom = "free"', duration="1.0"), expect="error_or_ok",
                 allow=("out.csv",)))
case("c3", "scene-two-grains-free-bottom",
     _scene_case(scene_with(grains=2, chain='gravity = 0.0\nbottom = "free"', duration="1.0"), expect="error_or_ok",
                 allow=("out.csv",)))


def _drop(*path):
    def fn(m):
        node = m
        for k in path[:-1]:
            node = node[k]
        del node[path[-1]]
        return m
    return fn


def _set(*path, value):
    def fn(m):
        node = m
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
        return m
    return fn


META_MUTATIONS = {
    "no-sample_interval": _drop("sample_interval"),
    "sample_interval-string": _set("sample_interval", value="fast"),
    "sample_interval-zero": _set("sample_interval", value=0),
    "sample_interval-negative": _set("sample_interval", value=-0.002),
    "no-exponent": _drop("exponent"),
    "exponent-string": _set("exponent", value="n"),
    "exponent-null": _set("exponent", value=None),
    "no-template": _drop("template"),
    "template-int": _set("template", value=5),
    "template-dt-zero": _set("template", "dt", value=0),
    "template-pre-string": _set("template", "pre", value="x"),
    "no-grids": _drop("grids"),
    "grids-list": _set("grids", value=[]),
    "grids-count-string": _set("grids", "count", value="five"),
    "no-solver": _drop("solver"),
    "solver-string": _set("solver", value="srkn4"),
    "solver-dt-null": _set("solver", "dt", value=None),
    "base_scene-int": _set("base_scene", value=5),
    "no-backscatter_offset": _drop("backscatter_offset"),
}


def _meta_case(mutate, command, raw_fits=None):
    def setup(d, a, fx):
        base(d, a)
        table_with(a.table, d / "bad.npz", meta=mutate, raw_fits=raw_fits)
        args = est("sig.csv", table="bad.npz") if command == "estimate" else ["table", "show", "bad.npz"]
        return Call(args, msg_contains=("bad.npz",))
    return setup


_SLOW_META = {"sample_interval-zero", "sample_interval-negative", "exponent-null", "template-dt-zero",
              "template-pre-string", "grids-count-string", "solver-dt-null", "no-backscatter_offset"}
for _name, _mut in META_MUTATIONS.items():
    case("c3", f"table-meta-{_name}-estimate", _meta_case(_mut, "estimate"), slow=_name in _SLOW_META)
    if _name in ("no-sample_interval", "no-exponent", "exponent-string", "no-template", "template-int",
                 "no-grids", "grids-list", "grids-count-string", "no-solver", "solver-string", "base_scene-int"):
        case("c3", f"table-meta-{_name}-table-show", _meta_case(_mut, "show"),
             slow=_name not in ("no-exponent", "no-grids", "solver-string", "base_scene-int"))
case("c3", "table-fits-list-table-show", _meta_case(lambda m: m, "show", raw_fits="[1, 2]"))
case("c3", "table-fits-list-estimate", _meta_case(lambda m: m, "estimate", raw_fits="[1, 2]"))
case("c3", "table-fits-string-table-show", _meta_case(lambda m: m, "show", raw_fits='"fits"'))

FLAGS = {
    "false-alarm-1e-17": ["--false-alarm", "1e-17"],
    "false-alarm-0": ["--false-alarm", "0"],
    "false-alarm-1": ["--false-alarm", "1"],
    "false-alarm-negative": ["--false-alarm=-0.5"],
    "false-alarm-nan": ["--false-alarm", "nan"],
    "noise-1e300": ["--noise", "1e300"],
    "noise-negative": ["--noise=-1"],
    "noise-nan": ["--noise", "nan"],
    "noise-inf": ["--noise", "inf"],
}
for _name, _flags in FLAGS.items():
    case("c3", f"estimate-flag-{_name}", (lambda flags: lambda d, a, fx: (base(d, a), Call(est("sig.csv", *flags))
                                                                           )[1])(_flags),
         slow=_name not in ("false-alarm-1e-17", "noise-1e300", "noise-nan"))

VI_FLAGS = {"vi-0": "0", "vi-negative": "-0.1", "vi-nan": "nan", "vi-inf": "inf", "vi-1e300": "1e300",
            "vi-1e-300": "1e-300"}
for _name, _vi in VI_FLAGS.items():
    case("c3", f"estimate-flag-{_name}",
         (lambda vi: lambda d, a, fx: (base(d, a), Call(["estimate", "sig.csv", f"--vi={vi}", "--table", "t.npz",
                                                         "--json"]))[1])(_vi), slow=_name != "vi-nan")

FEATURE_FLAGS = {
    "vr--1e308": ["--vr=-1e308", "--tr", "3"],
    "vr-nan": ["--vr", "nan", "--tr", "3"],
    "vr-0": ["--vr", "0", "--tr", "3"],
    "tr-negative": ["--vr=-0.008", "--tr=-5"],
    "tr-inf": ["--vr=-0.008", "--tr", "inf"],
    "tr-1e300": ["--vr=-0.008", "--tr", "1e300"],
}
def _no_depth(d, r):
    out = json.loads(r.stdout, parse_constant=_strict)
    assert out.get("depth") is None, f"a depth ({out.get('depth')}) from features no calibrated echo can have"


for _name, _flags in FEATURE_FLAGS.items():
    # an arrival far beyond the wall echo may be answered without a depth (exit 0, "depth": null)
    case("c3", f"estimate-features-{_name}",
         (lambda flags, name: lambda d, a, fx: (base(d, a), Call(["estimate", "--vi", "0.1", "--table", "t.npz",
                                                                  "--json", *flags],
                                                                 expect="error_or_ok" if name == "tr-1e300" else "error",
                                                                 check_ok=_no_depth))[1])(_flags, _name),
         slow=_name not in ("vr--1e308", "tr-1e300"))


def _scaled_signal(factor):
    def setup(d, a, fx):
        base(d, a)
        t, v = fx["signal_arrays"]
        write_signal_csv(d / "scaled.csv", t, v * factor)
        return Call(est("scaled.csv"), expect="error_or_warning")
    return setup


case("c3", "estimate-signal-scaled-1e300", _scaled_signal(1e300), needs=("signal_arrays",))
case("c3", "estimate-signal-scaled-1e-300", _scaled_signal(1e-300), needs=("signal_arrays",))

for _val in ("nan", "inf", "1e-300"):
    case("c3", f"simulate-snapshot-interval-{_val}",
         (lambda val: lambda d, a, fx: (base(d, a), Call(sim("s.toml", "out.csv", "--snapshots", "snap.npz",
                                                             "--snapshot-interval", val)))[1])(_val))

SPECS = {
    "calibration-is-array": "calibration = [1, 2]\n",
    "scene-is-int": "scene = 5\n[calibration]\nvi = [0.1]\n",
    "calibration-scene-is-int": "[calibration]\nscene = 5\nvi = [0.1]\n",
    "solver-dt-1e-300": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\nsolver = { method = \"srkn4\", dt = 1e-300 }\n"
                        "[scene.chain]\ngrains = 100\n",
    "template-length-1e12": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\ntemplate = { dt = 0.01, pre = 0.2, "
                            "length = 1e12 }\n[scene.chain]\ngrains = 100\n",
    "template-dt-1e-300": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\ntemplate = { dt = 1e-300, pre = 0.0, "
                          "length = 1.6 }\n[scene.chain]\ngrains = 100\n",
    "sample-interval-1e-300": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\nsample_interval = 1e-300\n"
                              "[scene.chain]\ngrains = 100\n",
    "count-above-1e308": f"[calibration]\nvi = [0.1]\ndepths = [20, 40]\ncount = {HUGE_INT}\n"
                         "[scene.chain]\ngrains = 100\n",
    "backscatter-offset-above-1e308": f"[calibration]\nvi = [0.1]\ndepths = [20, 40]\nbackscatter_offset = "
                                      f"{HUGE_INT}\n[scene.chain]\ngrains = 100\n",
    "depths-above-1e308": f"[calibration]\nvi = [0.1]\ndepths = [20, {HUGE_INT}]\n[scene.chain]\ngrains = 100\n",
    "vi-denormal": "[calibration]\nvi = [5e-324]\ndepths = [20, 40]\n[scene.chain]\ngrains = 100\n",
    "exponent-above-1e308": f"[calibration]\nexponent = {HUGE_INT}\nvi = [0.1]\ndepths = [20, 40]\n[scene.chain]\ngrains = 100\n",
    "mass-ratio-1e308": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\nmass_ratios = [1e308]\n"
                        "[scene.chain]\ngrains = 100\n",
    "fit-is-array": "[calibration]\nvi = [0.1]\ndepths = [20, 40]\nfit = [1, 2]\n[scene.chain]\ngrains = 100\n",
}
for _name, _text in SPECS.items():
    case("c3", f"spec-{_name}",
         (lambda text: lambda d, a, fx: (write(d, "hostile.toml", text),
                                         Call(cal("--spec", "hostile.toml", "--out", "t2.npz"), timeout=30))[1])(_text))


# ---------------------------------------------------------------------------------------------------------
# c4: silently wrong
# ---------------------------------------------------------------------------------------------------------
def _nan_at(index, value=np.nan):
    def fn(a):
        a = a.astype(a.dtype)
        a[index] = value
        return a
    return fn


CORRUPT_TABLES = {
    "pristine-inf": {"pristine_v": _nan_at((0, 100), np.inf)},
    "pristine-nan": {"pristine_v": _nan_at((1, 4000))},
    "template-nan": {"template": _nan_at((1, 2, 0, 50))},
    "template-inf": {"template": _nan_at((0, 0, 0, 10), np.inf)},
    "pristine-truncated": {"pristine_v": lambda a: a[:, :50].copy()},
    "template-truncated": {"template": lambda a: a[..., :3].copy()},
    "peak-time-nan": {"peak_time": _nan_at((1, 2, 0))},
    "onset-time-nan": {"onset_time": _nan_at((1, 1, 0))},
    "peak-velocity-inf": {"peak_velocity": _nan_at((1, 2, 0), np.inf)},
    "wall-echo-negative": {"wall_echo_time": lambda a: -a},
    "leading-peak-nan": {"leading_peak": _nan_at((1, 79))},
    "template-valid-beyond-length": {"template_valid": lambda a: a * 0 + 10 ** 6},
    "vi-grid-negative": {"vi": lambda a: np.array([-0.1, 0.1])},
}


def _corrupt_case(arrays=None, meta=None, command="estimate"):
    def setup(d, a, fx):
        base(d, a)
        table_with(a.table, d / "bad.npz", arrays=arrays, meta=meta)
        args = est("sig.csv", table="bad.npz") if command == "estimate" else ["table", "show", "bad.npz"]
        return Call(args, msg_contains=("bad.npz",))
    return setup


for _name, _arrays in CORRUPT_TABLES.items():
    case("c4", f"table-corrupt-{_name}", _corrupt_case(arrays=_arrays),
         slow=_name in ("template-inf", "peak-velocity-inf", "pristine-nan"))


def _depths_beyond(a):
    return np.array([20, 40, 80, 100000])


def _grid_meta_beyond(m):
    m["grids"]["depth"] = [20, 40, 80, 100000]
    return m


case("c4", "table-depths-beyond-chain-estimate", _corrupt_case(arrays={"depth": _depths_beyond}, meta=_grid_meta_beyond))
case("c4", "table-depths-beyond-chain-table-show",
     _corrupt_case(arrays={"depth": _depths_beyond}, meta=_grid_meta_beyond, command="show"))
case("c4", "table-mass-ratio-one", _corrupt_case(arrays={"mass_ratio": lambda a: np.array([1.0])}))
case("c4", "table-meta-grids-disagree-with-arrays",
     _corrupt_case(meta=_set("grids", "vi", value=[0.01, 0.02])))


def _flag_case(make_args, prep=None, contains=()):
    def setup(d, a, fx):
        base(d, a)
        if prep:
            prep(d, a)
        return Call(make_args(d, a), msg_contains=contains)
    return setup


# --vi 0.1 program units in m/s (velocity unit 1e-5 m / 1.0102e-3 s): only the file's declaration contradicts
case("c4", "estimate-units-si-on-program-file",
     _flag_case(lambda d, a: est("sig.csv", "--units", "si", vi=repr(0.1 * 1e-5 / 1.0102e-3)), contains=("units",)))
case("c4", "estimate-exponent-2.5-with-n3-table",
     _flag_case(lambda d, a: ["estimate", "sig.csv", "--vi", "0.1", "--exponent", "2.5", "--table", str(a.n3_table),
                              "--json"], contains=("exponent",)))
case("c4", "estimate-exponent-3-with-n2.5-table",
     _flag_case(lambda d, a: est("sig.csv", "--exponent", "3"), contains=("exponent",)))
case("c4", "plot-signal-exponent-3-with-n2.5-table",
     _flag_case(lambda d, a: ["plot", "signal", "sig.csv", "-o", "p.png", "--estimate", "--exponent", "3",
                              "--table", "t.npz"], contains=("exponent",)))

IGNORED_SCENES = {
    "impurity-material-without-chain-material": scene_with(impurity='depth = 80\ncount = 5\nmaterial = "ptfe"'),
    "impurity-diameter-without-material": scene_with(impurity="depth = 80\ncount = 5\nmass = 0.5\ndiameter = 50.0"),
    "wall-material-without-chain-material": scene_with(chain='wall_material = "steel"'),
    "impurity-material-beside-mass": scene_with(impurity='depth = 80\ncount = 5\nmass = 0.5\nmaterial = "ptfe"'),
}
for _name, _text in IGNORED_SCENES.items():
    _field = "diameter" if _name.startswith("impurity-diameter") else "material"
    case("c4", f"scene-ignored-{_name}-simulate", _scene_case(_text, contains=(_field,)))
    case("c4", f"scene-ignored-{_name}-units", _scene_case(_text, lambda: ["units", "hostile.toml"],
                                                           contains=(_field,)),
         slow=not _name.startswith("impurity-material-without"))

EMPTY_SCENES = {"empty": "", "only-units": 'units = "program"\n', "only-impulse": "[impulse]\nvelocity = 0.1\n",
                "only-comments": "# a scene\n\n# nothing here\n"}
for _name, _text in EMPTY_SCENES.items():
    case("c4", f"scene-{_name}-simulate", _scene_case(_text, contains=("chain",)),
         slow=_name in ("only-comments", "only-units"))
case("c4", "scene-empty-units", _scene_case("", lambda: ["units", "hostile.toml"], contains=("chain",)))
case("c4", "scene-empty-calibrate", _scene_case("", lambda: cal("--scene", "hostile.toml", "--out", "t2.npz"),
                                                contains=("chain",)))
case("c4", "scene-empty-estimate", _scene_case("", lambda: est("sig.csv", "--scene", "hostile.toml"),
                                               contains=("chain",)))


def _record_case(transform, vi="0.1"):
    def setup(d, a, fx):
        base(d, a)
        t, v = fx["signal_arrays"]
        t2, v2 = transform(t.copy(), v.copy())
        write_signal_csv(d / "rec.csv", t2, v2)
        return Call(est("rec.csv", vi=vi), expect="error_or_warning")
    return setup


def _leading_zeros(t, v, n=500):
    dt = t[1] - t[0]
    return np.arange(t.size + n) * dt, np.concatenate([np.zeros(n), v])


RECORDS = {
    "500-leading-zeros": _leading_zeros,
    "flipped-sign": lambda t, v: (t, -v),
    "all-zero": lambda t, v: (t, v * 0),
    "constant": lambda t, v: (t, v * 0 + 0.05),
    "t-shifted-plus-1": lambda t, v: (t + 1.0, v),
    "t-shifted-minus-1": lambda t, v: (t - 1.0, v),
    "v-times-1000": lambda t, v: (t, v * 1000),
    "v-times-1e-3": lambda t, v: (t, v * 1e-3),
    "time-reversed": lambda t, v: (t, v[::-1].copy()),
}
for _name, _fn in RECORDS.items():
    case("c4", f"record-{_name}", _record_case(_fn), needs=("signal_arrays",))
case("c4", "record-other-vi", _record_case(lambda t, v: (t, v), vi="0.05"), needs=("signal_arrays",))


# numerics: exit 0 only if the answer is right (or with a warning on stderr), else exit 2
def _read_csv_out(path):
    data = np.loadtxt(path, delimiter=",", comments="#", skiprows=2, ndmin=2)
    return data[:, 0], data[:, 1]


def _damping_case(gamma, expect="error_or_ok"):
    """A damped chain cannot gain energy: the kinetic energy of all grains (snapshots) stays below the impulse's
    ½·m₁·vᵢ². The impurity grains (mass 0.5) make γ·dt/m large at the automatic step."""
    def check(d, r):
        with np.load(d / "snap.npz") as z:
            v = z["v"]
        ke = 0.5 * np.sum(v ** 2, axis=1)          # grain mass 1, impurity 0.5: an upper bound
        ratio = float(ke.max() / (0.5 * 0.1 ** 2))
        assert ratio <= 1.001, f"damping {gamma}: kinetic energy reaches {ratio:.3g} × the impulse energy"
    text = scene_with(chain=f"damping = {gamma}", impurity="depth = 80\ncount = 5\nmass = 0.5")
    return _scene_case(text, lambda: sim("hostile.toml", "out.csv", "--snapshots", "snap.npz",
                                         "--snapshot-interval", "0.1"),
                       expect=expect, check_ok=check, allow=("out.csv", "snap.npz"))


for _g in (150, 175, 200):
    case("c4", f"numerics-damping-{_g}", _damping_case(_g))


def _reference_case(text_fn, ref_factor=16, tol=1e-4, vi=None, expect="error_or_ok"):
    """Run a scene with the automatic step (--json gives dt), then with dt = the sample interval / k
    (k >= ref_factor·si/dt_auto); the signals must agree to tol·vi, or the run must warn or refuse."""
    def setup(d, a, fx):
        write(d, "hostile.toml", text_fn(solver=""))

        def check(dd, r):
            if re.search(r"warn", r.stderr, re.I):
                return
            summary = json.loads(r.stdout, parse_constant=_strict)
            dt_auto, si = summary["dt"], summary["sample_interval"]
            k = max(1, math.ceil(ref_factor * si / dt_auto))
            with tempfile.TemporaryDirectory() as ref:
                Path(ref, "ref.toml").write_text(text_fn(solver=f'[solver]\nmethod = "srkn4"\ndt = {si / k!r}\n'))
                rr = run_cli(sim("ref.toml", "ref.csv"), ref, timeout=60)
                assert rr.rc == 0, rr.describe()
                _, v_ref = _read_csv_out(Path(ref, "ref.csv"))
            _, v = _read_csv_out(dd / "out.csv")
            n = min(v.size, v_ref.size)
            vi_ = vi if vi is not None else abs(v[0])
            err = np.max(np.abs(v[:n] - v_ref[:n])) / vi_
            assert err <= tol, f"automatic step {dt_auto:g}: signal error {err:.3g}·vi > {tol:g}·vi, no warning"
        return Call(sim("hostile.toml", "out.csv", "--json"), expect=expect, check_ok=check,
                    allow=("out.csv",), timeout=60)
    return setup


def _pristine_text(grains, chain, vi, duration, si=0.002):
    def fn(solver):
        return PRISTINE.format(grains=grains, chain_extra=chain, vi=vi, si=si, duration=duration, solver=solver)
    return fn


case("c4", "numerics-auto-step-gravity0-top-load-1e-12",
     _reference_case(_pristine_text(50, "gravity = 0.0\ntop_load = 1e-12", 0.1, "10.0")))
case("c4", "numerics-auto-step-one-grain", _reference_case(_pristine_text(1, "", 0.1, "5.0")))
case("c4", "numerics-auto-step-n2-vi10", _reference_case(_pristine_text(100, "exponent = 2.0", 10.0, "3.0")))


def _tiny_vi_case(vi):
    """v/vi of a vi = 1e-8 impulse and of a tiny impulse must agree to 1e-3 (linear regime), or refuse."""
    def setup(d, a, fx):
        write(d, "hostile.toml", _pristine_text(100, "", vi, "4.0")(solver=""))

        def check(dd, r):
            with tempfile.TemporaryDirectory() as ref:
                Path(ref, "ref.toml").write_text(_pristine_text(100, "", 1e-8, "4.0")(solver=""))
                rr = run_cli(sim("ref.toml", "ref.csv"), ref, timeout=60)
                assert rr.rc == 0, rr.describe()
                _, v_ref = _read_csv_out(Path(ref, "ref.csv"))
            _, v = _read_csv_out(dd / "out.csv")
            n = min(v.size, v_ref.size)
            err = np.max(np.abs(v[:n] / vi - v_ref[:n] / 1e-8))
            assert err <= 1e-3, f"vi = {vi:g}: v/vi differs from the linear response by {err:.3g}"
        return Call(sim("hostile.toml", "out.csv"), expect="error_or_ok", check_ok=check, allow=("out.csv",),
                    timeout=60)
    return setup


# controls: ordinary scenes must pass the same checks (they validate the checks, not the code)
case("c4", "numerics-auto-step-control-paper-chain", _reference_case(_pristine_text(200, "", 0.1, "6.0"), expect="ok"))
case("c4", "numerics-damping-control-1", _damping_case(1, expect="ok"))
for _vi in (1e-15, 1e-20):
    case("c4", f"numerics-tiny-vi-{_vi:g}", _tiny_vi_case(_vi))

MINOR = {
    "depths-10.5": lambda d: cal("--scene", "s.toml", "--vi", "0.1", "--depths", "10.5", "--out", "t2.npz"),
    "depths-list-halves": lambda d: cal("--scene", "s.toml", "--vi", "0.1", "--depths", "20.5,40.5",
                                        "--out", "t2.npz"),
    "depths-step-7.5": lambda d: cal("--scene", "s.toml", "--vi", "0.1", "--depths", "20:60:7.5", "--out", "t2.npz"),
    "snapshot-interval-0": lambda d: sim("s.toml", "out.csv", "--snapshots", "snap.npz", "--snapshot-interval", "0"),
    "snapshot-interval-negative": lambda d: sim("s.toml", "out.csv", "--snapshots", "snap.npz",
                                                "--snapshot-interval=-1"),
    "o-trailing-slash-missing-dir": lambda d: sim("s.toml", "outdir/"),
    "o-trailing-slash-existing-dir": lambda d: sim("s.toml", "existing/"),
    "calibrate-out-trailing-slash": lambda d: cal("--scene", "s.toml", "--vi", "0.1", "--depths", "20,40",
                                                  "--out", "tdir/"),
}
for _name, _fn in MINOR.items():
    case("c4", f"minor-{_name}", _partial(lambda d, fn=_fn: fn(d), _mkdir_existing if "existing" in _name else None))


def _strict(name):
    raise ValueError(f"bare {name} in JSON output")


def _units_json_case(text):
    def check(d, r):
        json.loads(r.stdout, parse_constant=_strict)
    return _scene_case(text, lambda: ["units", "hostile.toml", "--json"], expect="error_or_ok", check_ok=check)


case("c4", "units-json-strict-huge-mass", _units_json_case(_field_scene("chain", "mass", "1e300")))
case("c4", "units-json-strict-tiny-gravity", _units_json_case(_field_scene("chain", "gravity", "1e-300")))
case("c4", "units-json-strict-huge-coefficient", _units_json_case(_field_scene("chain", "contact_coefficient",
                                                                               "1e300")))


# ---------------------------------------------------------------------------------------------------------
# c5: unclear messages
# ---------------------------------------------------------------------------------------------------------
EIO = "/proc/self/mem"       # a regular file whose read fails with EIO
EIO_SLOTS = {
    "simulate-scene": lambda: sim(EIO),
    "units-scene": lambda: ["units", EIO],
    "calibrate-spec": lambda: cal("--spec", EIO, "--out", "t2.npz"),
    "calibrate-scene": lambda: cal("--scene", EIO, "--out", "t2.npz"),
    "estimate-signal": lambda: est(EIO),
    "estimate-table": lambda: est("sig.csv", table=EIO),
    "estimate-scene": lambda: est("sig.csv", "--scene", EIO),
    "table-show": lambda: ["table", "show", EIO],
}
for _slot, _fn in EIO_SLOTS.items():
    case("c5", f"eio-names-path-{_slot}",
         (lambda fn: lambda d, a, fx: (base(d, a), Call(fn(), msg_contains=(EIO,)))[1])(_fn),
         slow=_slot not in ("simulate-scene", "calibrate-spec", "estimate-signal", "estimate-scene"))


def _full_case(make_args, target):
    def setup(d, a, fx):
        base(d, a)
        make_mknod(d / target, (1, 7))
        return Call(make_args(), msg_contains=(target, "space"))
    return setup


case("c5", "enospc-names-path-estimate-plot", _full_case(lambda: est("sig.csv", "--plot", "full.png"), "full.png"))
case("c5", "enospc-names-path-plot-signal", _full_case(lambda: ["plot", "signal", "sig.csv", "-o", "full.png"],
                                                       "full.png"))


def _bom_case(make_args, text=SCENE, name="bom.toml", allow=()):
    def setup(d, a, fx):
        base(d, a)
        write(d, name, "\ufeff" + text)
        return Call(make_args(), expect="ok", allow=allow, timeout=40)
    return setup


case("c5", "bom-scene-simulate", _bom_case(lambda: sim("bom.toml"), allow=("out.csv",)))
case("c5", "bom-scene-units", _bom_case(lambda: ["units", "bom.toml"]))
case("c5", "bom-scene-estimate", _bom_case(lambda: est("sig.csv", "--scene", "bom.toml")))
case("c5", "bom-spec-calibrate", _bom_case(lambda: cal("--spec", "bom.toml", "--out", "t2.npz"), text=TINY_SPEC,
                                           allow=("t2.npz",)))

NEWLINE_KEYS = {
    "chain-key": ('[chain]\ngrains = 200\n"gra\\nins" = 5\n', lambda: sim("hostile.toml"), "ins"),
    "section": ('["cha\\nin"]\ngrains = 200\n', lambda: sim("hostile.toml"), "in"),
    "spec-key": ('[calibration]\n"v\\ni" = [0.1]\n', lambda: cal("--spec", "hostile.toml", "--out", "t2.npz"), "i"),
    "impurity-key": ('[chain]\ngrains = 200\n[[impurity]]\ndepth = 5\n"ma\\nss" = 0.5\n', lambda: sim("hostile.toml"),
                     "ss"),
}
for _name, (_text, _fn, _tail) in NEWLINE_KEYS.items():
    # the whole key must be shown (escaped), not cut at the newline
    case("c5", f"newline-in-key-{_name}", _scene_case(_text, _fn, contains=("\\n" + _tail,)))

_X = "x" * BIG_TEXT
HUGE_VALUES = {
    "chain-bottom": (f'[chain]\ngrains = 200\nbottom = "{_X}"\n', lambda: sim("hostile.toml")),
    "solver-method": (f'[chain]\ngrains = 200\n[solver]\nmethod = "{_X}"\n', lambda: sim("hostile.toml")),
    "units": (f'units = "{_X}"\n[chain]\ngrains = 200\n', lambda: sim("hostile.toml")),
    "sensor-duration": (f'[chain]\ngrains = 200\n[sensor]\nduration = "{_X}"\n', lambda: sim("hostile.toml")),
    "unknown-key": (f'[chain]\ngrains = 200\n{_X} = 1\n', lambda: sim("hostile.toml")),
    "unknown-section": (f'[{_X}]\na = 1\n', lambda: sim("hostile.toml")),
    "spec-solver-method": (f'[calibration]\ndepths = [20, 40]\nsolver = {{ method = "{_X}" }}\n[scene.chain]\n'
                           'grains = 100\n',
                           lambda: cal("--spec", "hostile.toml", "--out", "t2.npz")),
    "material": (f'[chain]\ngrains = 200\nmaterial = "{_X}"\n', lambda: sim("hostile.toml")),
}
for _name, (_text, _fn) in HUGE_VALUES.items():
    case("c5", f"huge-value-truncated-{_name}", _scene_case(_text, _fn),
         slow=_name not in ("chain-bottom", "unknown-key", "units", "spec-solver-method"))


def _parts_case(manifest: str | None, resume=True):
    def setup(d, a, fx):
        base(d, a)
        parts = d / "t2.npz.parts"
        parts.mkdir()
        with np.load(a.snap) as z:    # any small valid .npz as a finished checkpoint
            np.savez(parts / "pristine-0.npz", t=z["t"][:3])
        if manifest is not None:
            (parts / "manifest.json").write_text(manifest)
        args = cal("--scene", "s.toml", "--vi", "0.1", "--depths", "20,40", "--out", "t2.npz",
                   *(["--resume"] if resume else []))
        return Call(args, msg_contains=("manifest",), timeout=30)
    return setup


case("c5", "resume-missing-manifest", _parts_case(None))
case("c5", "resume-corrupt-manifest", _parts_case("{not json"))
case("c5", "resume-manifest-not-an-object", _parts_case("[1, 2]"))

SPEC_TYPES = {
    "fit-depth_min-string": ('fit = { depth_min = "a" }', ("depth_min", "depth min")),
    "fit-mass_ratio-string": ('fit = { mass_ratio = "a" }', ("mass_ratio", "mass ratio")),
    "fit-reference_vi-string": ('fit = { reference_vi = "a" }', ("reference_vi", "reference vi")),
    "template-dt-string": ('template = { dt = "a" }', "dt"),
    "template-length-string": ('template = { length = "a" }', "length"),
    "solver-dt-string": ('solver = { dt = "fast" }', "dt"),
    "count-string": ('count = "5"', "count"),
    "sample_interval-string": ('sample_interval = "x"', "sample_interval"),
    "backscatter_offset-string": ('backscatter_offset = "x"', "backscatter_offset"),
    "impurity_contact_ratio-string": ('impurity_contact_ratio = "x"', ("impurity_contact_ratio",
                                                                        "impurity contact ratio")),
}
for _name, (_line, _field) in SPEC_TYPES.items():
    case("c5", f"spec-type-names-field-{_name}",
         (lambda line, fld: lambda d, a, fx: (write(d, "hostile.toml", f"[calibration]\nvi = [0.1]\ndepths = [20, 40]\n"
                                                                        f"{line}\n[scene.chain]\ngrains = 100\n"),
                                              Call(cal("--spec", "hostile.toml", "--out", "t2.npz"),
                                                   msg_contains=(fld,), timeout=30))[1])(_line, _field),
         slow=_name in ("fit-reference_vi-string", "template-length-string", "sample_interval-string",
                        "backscatter_offset-string"))


# ==========================================================================================================
# the parametrized test
# ==========================================================================================================
def _drain(path: Path, stop: threading.Event):
    """Read a FIFO while the command runs (so a write-through never blocks)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError:
        return
    try:
        while not stop.is_set():
            try:
                if not os.read(fd, 1 << 16):
                    time.sleep(0.005)
            except BlockingIOError:
                time.sleep(0.005)
            except OSError:
                return
    finally:
        os.close(fd)


def _params():
    out = []
    for c in CASES:
        marks = list(c.marks)
        out.append(pytest.param(c, id=f"{c.cls}-{c.name}", marks=marks))
    return out


PY_WARNING = re.compile(r"^\S.*:\d+: \w*Warning: ", re.M)


def _one_line_error(r: Result, call: Call) -> list[str]:
    problems = []
    lines = r.stderr.splitlines()
    if "Traceback" in r.stderr or "Traceback" in r.stdout:
        problems.append("a traceback")
    if len(lines) != 1:
        problems.append(f"{len(lines)} stderr lines instead of one")
    elif not lines[0].startswith("error: "):
        problems.append("stderr does not start with 'error: '")
    if len(r.stderr) > call.max_stderr:
        problems.append(f"stderr is {len(r.stderr)} characters long (not quoted and truncated)")
    if PY_WARNING.search(r.stderr):
        problems.append("a Python warning leaked to stderr")
    msg = r.stderr.strip()
    for s in call.msg_contains:             # a tuple entry: any of its alternatives
        alts = s if isinstance(s, tuple) else (s,)
        if not any(x in msg for x in alts):
            problems.append(f"the message does not name {' or '.join(map(repr, alts))}")
    for s in call.msg_excludes:
        if s in msg:
            problems.append(f"the message contains {s!r} (a temporary file instead of the user's path)")
    return problems


def _report(c: Case, r: Result, problems: list[str]) -> None:
    """With $MINEFINDER_HOSTILE_REPORT set, append one JSON line per case (for the diagnosis)."""
    path = os.environ.get("MINEFINDER_HOSTILE_REPORT")
    if not path:
        return
    lines = r.stderr.strip().splitlines()
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps({"id": f"{c.cls}-{c.name}", "cls": c.cls, "ok": not problems, "problems": problems,
                             "rc": r.rc, "timed_out": r.timed_out, "last_stderr": lines[-1][:400] if lines else "",
                             "seconds": round(r.seconds, 2), "maxrss_mib": r.maxrss >> 20,
                             "args": [_short(a) for a in r.args]}) + "\n")


@pytest.mark.parametrize("c", _params())
def test_hostile(c: Case, tmp_path, assets, request):
    fx = {name: request.getfixturevalue(name) for name in c.needs}
    d = tmp_path / "work"
    d.mkdir()
    call = c.setup(d, assets, fx)
    before = tree(d)
    stop = threading.Event()
    drains = [threading.Thread(target=_drain, args=(d / p, stop), daemon=True) for p in call.drain]
    for th in drains:
        th.start()
    try:
        r = run_cli(call.args, d, timeout=call.timeout) if c.subprocess else run_inproc(call.args, d)
    finally:
        stop.set()
        for th in drains:
            th.join(timeout=5)
    after = tree(d)
    problems = []
    if r.timed_out:
        problems.append(f"no answer within {call.timeout:g} s (hangs or runs unbounded)")
    elif r.rc == 2:
        if call.expect == "ok":
            problems.append("exit 2, expected success")
        problems += _one_line_error(r, call)
        problems += tree_diff(before, after)
        if r.maxrss > call.rss_limit:
            problems.append(f"refusal needed {r.maxrss / 2**30:.2f} GiB (peak RSS) before refusing")
    elif r.rc == 0:
        if call.expect == "error":
            problems.append("exit 0, expected a one-line error (exit 2)")
        if "Traceback" in r.stderr:
            problems.append("a traceback on stderr")
        if PY_WARNING.search(r.stderr):
            problems.append("a Python warning leaked to stderr")
        problems += tree_diff(before, after, allowed=call.allow)
        if call.expect == "error_or_warning":
            try:
                warnings = json.loads(r.stdout, parse_constant=_strict).get("warnings")
            except ValueError as exc:
                warnings = None
                problems.append(f"stdout is not strict JSON ({exc})")
            if not warnings:
                problems.append("exit 0 with a confident answer: no 'warnings' in estimate --json")
        if call.check_ok is not None and not problems:
            try:
                call.check_ok(d, r)
            except AssertionError as exc:
                problems.append(f"wrong result: {exc}")
            except ValueError as exc:
                problems.append(f"unreadable result: {exc}")
    else:
        problems.append(f"exit code {r.rc}")
        problems += [p for p in _one_line_error(r, call) if p == "a traceback"]
        problems += tree_diff(before, after)
    _report(c, r, problems)
    assert not problems, f"{c.cls} {c.name}: " + "; ".join(problems) + "\n" + r.describe()


def test_case_count():
    """The issue asks for at least 100 cases, over every class."""
    by = {}
    for c in CASES:
        by[c.cls] = by.get(c.cls, 0) + 1
    assert len(CASES) >= 100 and set(by) == {"c1", "c2", "c3", "c4", "c5"}, by


# ==========================================================================================================
# concurrency, kill -9 and --resume
# ==========================================================================================================
CONC_SPEC = """\
[calibration]
vi = [0.02, 0.05, 0.1]
depths = "20:180:8"
mass_ratios = [{masses}]

[scene.chain]
grains = 200
"""


def _spec_file(d: Path, name: str, masses: str) -> Path:
    p = d / name
    p.write_text(CONC_SPEC.format(masses=masses))
    return p


def _points(parts: Path) -> int:
    try:
        return len([p for p in parts.iterdir() if p.suffix == ".npz" and not p.name.startswith(".")])
    except OSError:
        return 0


def _wait(proc, timeout):
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate()
        return None, err.decode("utf-8", "replace")
    return proc.returncode, err.decode("utf-8", "replace")


def _arrays(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        out = {k: z[k] for k in z.files if k not in ("meta", "fits")}
        meta = json.loads(str(z["meta"][()]))
    out["_grids"] = json.dumps(meta.get("grids"), sort_keys=True)
    return out


def _same_table(a: Path, b: Path) -> bool:
    x, y = _arrays(a), _arrays(b)
    return set(x) == set(y) and all(np.array_equal(x[k], y[k], equal_nan=True) if isinstance(x[k], np.ndarray)
                                    else x[k] == y[k] for k in x)


def test_concurrent_calibrate_same_out(tmp_path):
    """Two `calibrate` runs with different specs on one --out: never both exit 0; the second is refused
    naming the first run's process (a live run is "running", not "interrupted")."""
    a, b = _spec_file(tmp_path, "a.toml", "0.5, 2.0"), _spec_file(tmp_path, "b.toml", "0.5, 3.0")
    out = tmp_path / "t.npz"
    parts = tmp_path / "t.npz.parts"
    pa = start_cli(cal("--spec", a, "--out", out), tmp_path)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and pa.poll() is None and not parts.exists():
        time.sleep(0.005)
    pb = start_cli(cal("--spec", b, "--out", out), tmp_path)
    rb, eb = _wait(pb, 120)
    ra, ea = _wait(pa, 120)
    assert not (ra == 0 and rb == 0), "both runs exited 0 with different specs on one --out"
    assert ra == 0, f"the first run failed: rc={ra} {ea[-500:]}"
    assert rb == 2, f"the second run: rc={rb} {eb[-500:]}"
    lines = eb.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in eb, eb[-1000:]
    assert str(pa.pid) in lines[0], f"the refusal does not name the running process {pa.pid}: {lines[0]}"
    assert "interrupted" not in lines[0], f"a live run is called interrupted: {lines[0]}"
    with np.load(out) as z:
        assert json.loads(str(z["meta"][()]))["grids"]["mass_ratio"] == [0.5, 2.0]
    assert not parts.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_concurrent_resume_of_a_live_run_is_refused(tmp_path):
    """`--resume` of the same spec while the first run is still working must be refused, not join in."""
    a = _spec_file(tmp_path, "a.toml", "0.5, 2.0")
    out = tmp_path / "t.npz"
    parts = tmp_path / "t.npz.parts"
    pa = start_cli(cal("--spec", a, "--out", out), tmp_path)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and pa.poll() is None and _points(parts) < 5:
        time.sleep(0.005)
    pb = start_cli(cal("--spec", a, "--out", out, "--resume"), tmp_path)
    rb, eb = _wait(pb, 120)
    ra, ea = _wait(pa, 120)
    assert ra == 0, f"the first run: rc={ra} {ea[-500:]}"
    assert rb == 2, f"a --resume of a live run was not refused: rc={rb} {eb[-500:]}"
    assert str(pa.pid) in eb, f"the refusal does not name the running process {pa.pid}: {eb.strip()}"


SLOW_SPEC = """\
[calibration]
vi = [0.1]
depths = [20, 40]
mass_ratios = [0.5]
solver = { method = "srkn4", dt = 2e-5 }

[scene.chain]
grains = 200
"""


@pytest.mark.slow
def test_kill9_then_resume_with_two_specs(tmp_path):
    """The race of the issue, then kill -9 and --resume with each spec.

    A (a slow spec: ~1.4 s per run) starts; B (another, fast spec) starts on the same --out while A has made its
    checkpoint directory but not yet finished its first run. Both are killed with SIGKILL mid-sweep. Then
    `--resume` with B and with A: each resume must either refuse (exit 2, one line) or produce exactly the table of
    an uninterrupted run of its own spec — never load the other spec's checkpoints."""
    a = tmp_path / "a.toml"
    a.write_text(SLOW_SPEC)
    b = _spec_file(tmp_path, "b.toml", "0.5, 2.0, 3.0, 4.0")
    out = tmp_path / "t.npz"
    parts = tmp_path / "t.npz.parts"
    for offset in (0.5, 0.2, 0.9):
        shutil.rmtree(parts, ignore_errors=True)
        if out.exists():
            out.unlink()
        t0 = time.monotonic()
        pa = start_cli(cal("--spec", a, "--out", out), tmp_path)
        time.sleep(offset)
        pb = start_cli(cal("--spec", b, "--out", out), tmp_path)
        while time.monotonic() - t0 < 60 and pa.poll() is None and pb.poll() is None and (
                time.monotonic() - t0 < 4.0 or _points(parts) < 3):
            time.sleep(0.005)
        both_alive = pa.poll() is None and pb.poll() is None
        for p in (pa, pb):
            with _suppress():
                os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
        if both_alive:                 # both were writing into one directory when they were killed
            break
    straight = {}
    for name, spec in (("a", a), ("b", b)):
        r = run_cli(cal("--spec", spec, "--out", tmp_path / f"straight-{name}.npz"), tmp_path, timeout=120)
        assert r.rc == 0, r.describe()
        straight[name] = tmp_path / f"straight-{name}.npz"
    outcomes = []
    for name, spec in (("b", b), ("a", a)):
        if out.exists():
            out.unlink()
        r = run_cli(cal("--spec", spec, "--out", out, "--resume"), tmp_path, timeout=120)
        if r.rc == 2:
            lines = r.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in r.stderr, r.describe()
            outcomes.append(f"{name}: refused ({lines[0]})")
            continue
        assert r.rc == 0, r.describe()
        assert _same_table(out, straight[name]), (
            f"--resume with spec {name} exited 0 but its table differs from an uninterrupted run of spec {name}: "
            f"checkpoints of the other spec were loaded ({outcomes})")
        outcomes.append(f"{name}: resumed, identical")


# ==========================================================================================================
# property test: generated scene TOML documents
# ==========================================================================================================
from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402  (the test extra has hypothesis)
from hypothesis import strategies as st  # noqa: E402

SCHEMA = {
    "chain": ["grains", "diameter", "mass", "contact_coefficient", "exponent", "gravity", "bottom", "top_load",
              "damping", "wall_contact_coefficient", "material", "wall_material"],
    "impurity": ["depth", "count", "mass", "contact_coefficient", "host_contact_coefficient", "material", "diameter"],
    "impulse": ["velocity"],
    "sensor": ["grains", "sample_interval", "duration"],
    "solver": ["method", "dt"],
}
PLAUSIBLE = {
    "grains": st.integers(1, 300), "diameter": st.floats(1, 200), "mass": st.floats(0.1, 5),
    "contact_coefficient": st.floats(100, 10000), "exponent": st.sampled_from([2.0, 2.5, 3.0, 3.5, 4.0]),
    "gravity": st.sampled_from([0.0, 1.0, 0.5]), "bottom": st.sampled_from(["wall", "free"]),
    "top_load": st.sampled_from([0.0, 1.0, 10.0]), "damping": st.sampled_from([0.0, 0.1, 1.0]),
    "wall_contact_coefficient": st.floats(100, 10000), "material": st.sampled_from(["steel", "ptfe", "glass"]),
    "wall_material": st.sampled_from(["steel", "brass"]), "depth": st.integers(1, 300), "count": st.integers(1, 10),
    "host_contact_coefficient": st.floats(100, 10000), "velocity": st.floats(0.001, 0.5),
    "sample_interval": st.sampled_from([0.002, 0.01, 0.05]), "duration": st.sampled_from(["auto", 1.0, 5.0, 20.0]),
    "method": st.sampled_from(["auto", "verlet", "gear3", "srkn4", "gear", "bogus"]),
    "dt": st.sampled_from(["auto", 0.001, 0.005, 0.05]),
}
EXTREME_FLOAT = st.sampled_from([0.0, -0.0, -1.0, 1e308, -1e308, 5e-324, 2.2250738585072014e-308, 1e-300,
                                 math.inf, -math.inf, math.nan, 1e16, 1e-12])
EXTREME_INT = st.sampled_from([0, -1, 2 ** 63, -(2 ** 63), 10 ** 400, 10 ** 9, 10 ** 12])
WEIRD_TEXT = st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=20)
LEAF = st.one_of(EXTREME_FLOAT, EXTREME_INT, WEIRD_TEXT, st.booleans(), st.floats(allow_nan=True),
                 st.integers(-10 ** 30, 10 ** 30))
ANY_VALUE = st.recursive(LEAF, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.sampled_from(["a", "b", "grains", "x"]),
                                                                       inner, max_size=3)), max_leaves=8)


@st.composite
def scene_docs(draw):
    """A runnable small scene, then 0-4 mutations: a schema key set to a plausible, extreme or arbitrary value,
    a section dropped or replaced, an unknown key or section, deep nesting."""
    doc = {"chain": {"grains": draw(st.integers(1, 200))},
           "impulse": {"velocity": draw(st.sampled_from([0.01, 0.1, 0.3]))},
           "sensor": {"grains": [1], "sample_interval": 0.002, "duration": draw(st.sampled_from(["auto", 2.0]))}}
    if draw(st.booleans()):
        g = doc["chain"]["grains"]
        doc["impurity"] = [{"depth": max(1, g // 2), "count": 1 if g < 4 else 2, "mass": 0.5}]
    for _ in range(draw(st.integers(0, 4))):
        what = draw(st.integers(0, 19))
        section = draw(st.sampled_from(sorted(SCHEMA)))
        if what < 14:
            key = draw(st.sampled_from(SCHEMA[section]))
            kind = draw(st.integers(0, 9))
            value = (draw(PLAUSIBLE[key]) if kind < 3 and key in PLAUSIBLE else
                     draw(st.one_of(EXTREME_FLOAT, EXTREME_INT)) if kind < 8 else draw(ANY_VALUE))
            if section == "impurity":
                doc.setdefault("impurity", [{"depth": 1, "count": 1, "mass": 0.5}])[0][key] = value
            else:
                doc.setdefault(section, {})[key] = value
        elif what == 14:
            doc.pop(section, None)
        elif what == 15:
            doc[section] = draw(ANY_VALUE)
        elif what == 16:
            doc.setdefault("chain", {})[draw(WEIRD_TEXT.filter(bool))] = draw(LEAF)
        elif what == 17:
            doc[draw(st.sampled_from(["units", "extra", "Chain", "impurities"]))] = draw(ANY_VALUE)
        elif what == 18:
            doc["units"] = draw(st.sampled_from(["program", "si", "SI", ""]))
        else:
            depth = draw(st.sampled_from([10, 1000, 50_000]))
            doc.setdefault("chain", {})["grains"] = _Nested(depth)
    return doc


class _Nested:
    """A value written as ``[[[...]]]`` ``depth`` deep."""

    def __init__(self, depth):
        self.depth = depth

    def __repr__(self):
        return f"<[ x {self.depth}>"


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _toml_str(k)


def _toml_str(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_val(v) -> str:
    if isinstance(v, _Nested):
        return "[" * v.depth + "]" * v.depth
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_val(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_val(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(doc: dict) -> str:
    lines = []
    for k, v in doc.items():
        if not isinstance(v, (dict, list)) or (isinstance(v, list) and not all(isinstance(x, dict) for x in v)) \
                or not v:
            lines.append(f"{_toml_key(k)} = {_toml_val(v)}")
    for k, v in doc.items():
        if isinstance(v, dict) and v:
            lines.append(f"[{_toml_key(k)}]")
            lines += [f"{_toml_key(kk)} = {_toml_val(x)}" for kk, x in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for item in v:
                lines.append(f"[[{_toml_key(k)}]]")
                lines += [f"{_toml_key(kk)} = {_toml_val(x)}" for kk, x in item.items()]
    return "\n".join(lines) + "\n"


@settings(max_examples=int(os.environ.get("MINEFINDER_HYPOTHESIS_EXAMPLES", "12")), deadline=None,
          derandomize=os.environ.get("MINEFINDER_HYPOTHESIS_RANDOM") is None, database=None,
          phases=[Phase.explicit, Phase.generate], report_multiple_bugs=False,
          suppress_health_check=list(HealthCheck))
@given(doc=scene_docs())
def test_generated_scenes_run_or_fail_in_one_line(doc):
    """Any scene document: `simulate` exits 0 (and wrote its CSV), or exits 2 with one line and leaves nothing,
    within 20 s and 4 GB of address space (12 documents by default; ``-m slow`` runs 60 more)."""
    _check_generated_scene(doc)


@pytest.mark.slow
@settings(max_examples=60, deadline=None, derandomize=False, database=None, phases=[Phase.generate],
          report_multiple_bugs=False, suppress_health_check=list(HealthCheck))
@given(doc=scene_docs())
def test_generated_scenes_run_or_fail_in_one_line_more(doc):
    """The property test above on 60 random (not derandomized) documents."""
    _check_generated_scene(doc)


def _check_generated_scene(doc):
    text = to_toml(doc)
    with tempfile.TemporaryDirectory() as d:
        Path(d, "g.toml").write_text(text, encoding="utf-8")
        before = tree(Path(d))
        r = run_cli(sim("g.toml", "out.csv"), d, timeout=20)
        after = tree(Path(d))
        where = f"\n--- scene ---\n{text[:2000]}\n--- result ---\n{r.describe()}"
        assert not r.timed_out, "no answer within 20 s" + where
        assert r.rc in (0, 2), f"exit code {r.rc}" + where
        assert "Traceback" not in r.stderr, "traceback" + where
        if r.rc == 2:
            lines = r.stderr.splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: ") and len(lines[0]) < 2000, "not one line" + where
            assert not tree_diff(before, after), f"left behind: {tree_diff(before, after)}" + where
        else:
            assert Path(d, "out.csv").is_file(), "exit 0 without the CSV" + where
            assert tree_diff(before, after, allowed=("out.csv",)) == [], where
