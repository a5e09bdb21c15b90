"""Tests of the one chain travel time (minefinder.physics.equilibrium)."""

import numpy as np
import pytest

from minefinder.physics.equilibrium import chain_travel_time, contact_loads, contact_stiffness, travel_time


def test_travel_time_across_uniform_and_light_grains():
    m = np.ones(300)
    lighter = chain_travel_time(m, 0.5, 2.5, 1.0, 0.0)
    mean = chain_travel_time(m, 0.5, 2.5, 1.0, 0.0, pair_mass="mean")
    assert lighter[0] == 0.0 and np.all(np.diff(lighter) > 0)
    assert np.allclose(lighter, mean, rtol=1e-13, atol=0)          # one mass: the two rules agree
    k = contact_stiffness(contact_loads(m, 1.0, 0.0), 2.5 * 0.5, 1.5)
    assert np.array_equal(lighter, travel_time(k, m))
    m[100:105] = 0.2                                                 # light grains: the lower bound is faster
    lo, est = chain_travel_time(m, 0.5, 2.5, 1.0), chain_travel_time(m, 0.5, 2.5, 1.0, pair_mass="mean")
    assert np.all(lo[101:] < est[101:]) and np.allclose(lo[:100], est[:100], rtol=1e-13, atol=0)


def test_travel_time_speed_factor_and_unknown_pair_mass():
    k, m = np.full(10, 4.0), np.ones(10)
    assert travel_time(k, m, 2.0)[-1] == pytest.approx(9 * 0.25)
    assert travel_time(k, m, 2.0, pair_mass="mean")[-1] == pytest.approx(9 * 0.25)
    with pytest.raises(ValueError, match="pair_mass"):
        travel_time(k, m, pair_mass="heavier")
