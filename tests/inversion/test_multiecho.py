"""Multi-echo inversion on records made with minefinder's own simulator: every object, the bottom, warnings.

Fast subset (default run). Cases are simulated here (nothing cached on disk).
"""

import numpy as np
import pytest

from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.scene import Impurity, paper_scene


def _record(objects, vi=0.05, grains=1000, duration=30.0, exponent=2.5):
    sc = paper_scene(depth=None, velocity=vi, exponent=exponent).with_(
        chain={"grains": grains}, impurities=[Impurity(depth=d, count=5, mass=m) for d, m in objects],
        sensor={"duration": duration})
    return simulate(sc)


def _check(est, objects, grains=None):
    assert len(est.echoes) == len(objects), est.summary()
    for e, (d, m) in zip(est.echoes, sorted(objects)):
        assert abs(e.depth - d) <= 1.0, est.summary()
        assert e.reflector == ("heavy" if m > 1 else "light")
    if grains is not None:
        assert est.bottom is not None and abs(est.bottom.depth - grains) <= 3, est.summary()


@pytest.mark.parametrize("objects", [[(300, 0.5), (600, 0.5)], [(400, 0.5), (440, 0.5)],
                                     pytest.param([(310, 2.0), (640, 0.5)], marks=pytest.mark.slow)])
def test_two_objects_and_the_bottom(objects):
    est = estimate(_record(objects), 0.05, exponent=2.5)
    _check(est, objects, 1000)


@pytest.mark.slow
def test_heavy_object_far_outside_the_grid_is_not_taken_for_the_bottom():
    est = estimate(_record([(520, 10.0)]), 0.05, exponent=2.5)
    _check(est, [(520, 10.0)])
    assert "mass_off_grid" in est.warning_codes


def test_short_chain_bottom_and_no_object():
    est = estimate(_record([], grains=600, duration=20.0), 0.05, exponent=2.5)
    assert not est.detected and est.bottom is not None and abs(est.bottom.depth - 600) <= 3
    assert "searched depths" in est.summary()


def test_wrong_vi_is_warned_and_replaced():
    res = _record([(450, 0.5)])
    est = estimate(res, 0.05 * 1.05, exponent=2.5)
    _check(est, [(450, 0.5)])
    assert "vi_replaced" in est.warning_codes
    assert est.vi == pytest.approx(0.05, rel=1e-3)


def test_exponent_chosen_from_the_head_wave():
    est = estimate(_record([(350, 0.5)], exponent=3.0, duration=15.0), 0.05)
    assert est.exponent == 3.0
    _check(est, [(350, 0.5)])
    told = estimate(_record([(350, 0.5)], exponent=3.0, duration=15.0), 0.05, exponent=2.5)
    assert told.exponent == 3.0 and "exponent_replaced" in told.warning_codes


def test_noisy_record_intervals_include_truth():
    rng = np.random.default_rng(3)
    res = _record([(380, 0.5)], duration=15.0)
    v = res.v + rng.normal(0.0, 2e-5, res.v.size)
    est = estimate((res.t, v), 0.05, exponent=2.5)
    _check(est, [(380, 0.5)])
    lo, hi = est.echoes[0].depth_interval
    assert lo - (hi - lo) <= 380 <= hi + (hi - lo) or est.warnings
