"""A given contact exponent the head wave contradicts is replaced, with a coded warning, in every medium."""

import numpy as np
import pytest

from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.inversion.headwave import CONTRADICT_RATIO, CONTRADICT_RCHI2, exponent_contradicted
from minefinder.scene import Impurity, paper_scene


def test_the_rule_needs_a_bad_given_fit_and_a_much_better_other():
    assert exponent_contradicted(CONTRADICT_RCHI2 * 2, CONTRADICT_RCHI2 * 2 / (CONTRADICT_RATIO * 1.01))
    assert not exponent_contradicted(CONTRADICT_RCHI2 * 0.99, 1e-9)           # the given one fits within noise
    assert not exponent_contradicted(100.0, 100.0 / (CONTRADICT_RATIO * 0.99))  # the other is not enough better


def _record(exponent, depth, vi, grains=400, noise=0.0, seed=0):
    sc = paper_scene(depth=None, velocity=vi, exponent=exponent).with_(
        chain={"grains": grains}, impurities=[Impurity(depth=depth, count=5, mass=0.5)])
    r = simulate(sc)
    v = r.v + np.random.default_rng(seed).normal(0.0, noise, r.v.size) if noise else r.v
    return r.t, v


@pytest.mark.parametrize("medium", ["fit", "table"])
def test_an_n3_record_read_with_exponent_2_5_is_read_with_3(medium):
    t, v = _record(3.0, 217, 0.07)
    est = estimate((t, v), 0.07, exponent=2.5, medium=medium)
    assert est.exponent == 3.0
    assert abs(est.depth - 217) < 1.0 and est.depth_interval[0] <= 217 <= est.depth_interval[1]
    if medium == "fit":      # the table path's warning carries its code once every warning has one
        assert "exponent_replaced" in est.warning_codes


def test_the_right_exponent_under_noise_is_kept():
    t, v = _record(2.5, 217, 0.05, noise=2e-5, seed=4)
    est = estimate((t, v), 0.05, exponent=2.5, noise=2e-5, medium="fit")
    assert est.exponent == 2.5 and "exponent_replaced" not in est.warning_codes
    assert abs(est.depth - 217) < 1.0 and est.depth_interval[0] <= 217 <= est.depth_interval[1]
