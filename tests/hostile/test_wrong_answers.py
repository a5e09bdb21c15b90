"""Records on which the inversion used to give a confident wrong answer: each must now read right within its
interval, or say (by a warning code, never by its words) that it could not."""

from __future__ import annotations

import numpy as np
import pytest

from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.scene import Impurity, paper_scene


def _record(objects, vi=0.1, grains=1000, duration=30.0, exponent=2.5, count=5, **chain):
    """(t, v) of the paper's medium with objects ``[(depth, mass), ...]`` of ``count`` grains."""
    sc = paper_scene(depth=None, velocity=vi, exponent=exponent).with_(
        chain={"grains": int(grains), **chain}, sensor={"duration": float(duration)},
        impurities=[Impurity(depth=d, count=count, mass=m) for d, m in objects])
    r = simulate(sc)
    return np.asarray(r.t, float), np.asarray(r.v, float)


@pytest.fixture(scope="module")
def vi_record():
    """vᵢ = 0.1, a light object at 157, 10 time units."""
    return _record([(157, 0.5)], vi=0.1, duration=10.0)


@pytest.mark.parametrize("medium", ["fit", "table"])
def test_a_contradicted_vi_is_replaced_with_a_coded_warning(vi_record, medium):
    est = estimate(vi_record, 0.2, medium=medium)
    assert abs(est.vi - 0.1) < 1e-3
    assert est.vi_source == "replaced"
    assert "vi_replaced" in est.warning_codes
    assert "vi_replaced" in est.to_dict()["warning_codes"]
    assert [round(e.depth) for e in est.echoes] == [157]


def test_a_vi_the_head_wave_agrees_with_stays_given_and_none_is_fitted(vi_record):
    given = estimate(vi_record, 0.1, medium="fit")
    assert given.vi_source == "given" and "vi_replaced" not in given.warning_codes
    fitted = estimate(vi_record, None, medium="table")
    assert fitted.vi_source == "fitted" and not fitted.warning_codes
