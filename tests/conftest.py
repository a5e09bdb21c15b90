"""Shared fixtures: small scenes and cached simulations (numba compiles once per session, then hits its cache)."""

import numpy as np
import pytest

from minefinder.scene import Impurity, paper_scene
from minefinder.forward import pristine_twin, simulate


@pytest.fixture(scope="session")
def paper_hertz_peaks():
    """Leading peaks of the paper's pristine Hertz chain, vᵢ = 0.1 (the Fig. 1b quantity)."""
    sc = paper_scene(depth=None, velocity=0.1).with_(sensor={"duration": 14.0})
    return simulate(sc, leading_peaks=True)


def echo_of(scene, **kw):
    """(result, echo) with the echo = signal minus the pristine twin's signal."""
    res = simulate(scene, **kw)
    twin = pristine_twin(res)
    return res, res.v - twin.v[: res.v.size]


def small_scene(grains=200, depth=100, velocity=0.01, **kw):
    sc = paper_scene(depth=None, velocity=velocity).with_(chain={"grains": grains}, **kw)
    if depth:
        sc = sc.with_(impurities=[Impurity(depth=depth, count=5, mass=0.5)])
    return sc


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


#: A small scene file for command-line tests: 300 grains, an impurity run at 120, a second sensor at grain 60.
CLI_SCENE = """
[chain]
grains = 300
[[impurity]]
depth = 120
count = 5
mass = 0.5
[impulse]
velocity = 0.05
[sensor]
grains = [1, 60]
duration = "auto"
"""
