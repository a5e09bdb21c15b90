"""Hostile ``estimate`` flags: false-alarm rates, noise levels, impulse velocities and echo features out of range
(c3); units and exponents that contradict the record's file or the table (c4)."""

from __future__ import annotations

import json

import pytest

from tests.hostile.harness import Case, Call, check_case, params, registrar, strict_constant
from tests.hostile.inputs import base, est

CASES: list[Case] = []
case = registrar(CASES)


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
    out = json.loads(r.stdout, parse_constant=strict_constant)
    assert out.get("depth") is None, f"a depth ({out.get('depth')}) from features no calibrated echo can have"


for _name, _flags in FEATURE_FLAGS.items():
    # an arrival far beyond the wall echo may be answered without a depth (exit 0, "depth": null)
    case("c3", f"estimate-features-{_name}",
         (lambda flags, name: lambda d, a, fx: (base(d, a), Call(["estimate", "--vi", "0.1", "--table", "t.npz",
                                                                  "--json", *flags],
                                                                 expect="error_or_ok" if name == "tr-1e300" else "error",
                                                                 check_ok=_no_depth))[1])(_flags, _name),
         slow=_name not in ("vr--1e308", "tr-1e300"))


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


@pytest.mark.parametrize("c", params(CASES))
def test_hostile(c: Case, tmp_path, assets, request):
    check_case(c, tmp_path, assets, request)
