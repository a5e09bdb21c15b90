"""Input files that are not regular files or cannot be read: FIFOs nobody writes, ``/dev/zero``, character
devices, sparse files of 2 GiB (c2), and files whose read fails with EIO (c5: the message names the path)."""

from __future__ import annotations

import os

import pytest

from tests.hostile.harness import Case, Call, check_case, params, registrar
from tests.hostile.inputs import SPARSE_SIZE, base, cal, est, make_mknod, sim

CASES: list[Case] = []
case = registrar(CASES)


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


@pytest.mark.parametrize("c", params(CASES))
def test_hostile(c: Case, tmp_path, assets, request):
    check_case(c, tmp_path, assets, request)
