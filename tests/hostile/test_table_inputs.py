"""Hostile calibration tables: arrays that expand to gigabytes (c2), metadata and fits of the wrong type or
missing (c3), NaN/inf/truncated arrays and grids that contradict the chain or the arrays (c4)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from tests.hostile.harness import Case, Call, check_case, params, registrar
from tests.hostile.inputs import base, est, table_with

CASES: list[Case] = []
case = registrar(CASES)


def _bomb_case(which, command):
    def setup(d, a, fx):
        base(d, a)
        os.symlink(fx["bombs"][which], d / "bomb.npz")
        args = est("sig.csv", table="bomb.npz") if command == "estimate" else ["table", "show", "bomb.npz"]
        return Call(args, msg_contains=("bomb.npz",), timeout=30)
    return setup


for _which in ("template", "pristine_v"):
    for _cmd in ("estimate", "table-show"):
        case("c2", f"table-expands-{_which}-{_cmd}", _bomb_case(_which, _cmd), needs=("bombs",),
             slow=(_which, _cmd) == ("template", "estimate"))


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


@pytest.mark.parametrize("c", params(CASES))
def test_hostile(c: Case, tmp_path, assets, request):
    check_case(c, tmp_path, assets, request)
