"""Hostile velocity records: a signal scaled by 1e±300 (c3); records that contradict the table's contract --
shifted, flipped, scaled, reversed, constant, another impulse velocity (c4: refused, or answered with a
warning)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.hostile.harness import Case, Call, check_case, params, registrar
from tests.hostile.inputs import base, est, write_signal_csv

CASES: list[Case] = []
case = registrar(CASES)


def _scaled_signal(factor):
    def setup(d, a, fx):
        base(d, a)
        t, v = fx["signal_arrays"]
        write_signal_csv(d / "scaled.csv", t, v * factor)
        return Call(est("scaled.csv"), expect="error_or_warning")
    return setup


case("c3", "estimate-signal-scaled-1e300", _scaled_signal(1e300), needs=("signal_arrays",))
case("c3", "estimate-signal-scaled-1e-300", _scaled_signal(1e-300), needs=("signal_arrays",))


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


@pytest.mark.parametrize("c", params(CASES))
def test_hostile(c: Case, tmp_path, assets, request):
    check_case(c, tmp_path, assets, request)
