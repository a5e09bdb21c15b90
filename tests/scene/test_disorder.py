"""Disordered chains: per-grain masses and per-contact coefficients drawn in the scene, simulated as any other."""

import numpy as np
import pytest

from minefinder.base.errors import SceneError
from minefinder.forward.model import ChainModel
from minefinder.forward.simulate import simulate
from minefinder.scene import Chain, Scene, paper_scene


def test_zero_spread_is_bit_identical_to_an_ordered_chain():
    a = paper_scene(depth=300, velocity=0.1).with_(sensor={"duration": 3.0})
    b = a.with_(chain={"mass_spread": 0.0, "diameter_spread": 0.0, "seed": 7, "distribution": "normal"})
    assert np.array_equal(a.masses(), b.masses())
    assert np.array_equal(a.contact_coefficients(), b.contact_coefficients())
    assert np.array_equal(simulate(a).v, simulate(b).v)
    assert "mass_spread" not in a.to_toml()


def test_mass_follows_diameter_cubed_and_coefficients_follow_sqrt_reff():
    sc = Scene(chain=Chain(grains=50, diameter_spread=0.04, seed=3))
    sm = Scene(chain=Chain(grains=50, mass_spread=0.0, seed=3))
    m, a = sc.masses(), sc.contact_coefficients()
    d = np.cbrt(m / sm.masses())                         # diameters, from masses ∝ D³
    r = d / 2
    reff = r[:-1] * r[1:] / (r[:-1] + r[1:])
    np.testing.assert_allclose(a[:-1], 5657.0 * np.sqrt(reff / 0.25), rtol=1e-12)
    np.testing.assert_allclose(a[-1], 5657.0 * np.sqrt(r[-1] / 0.5), rtol=1e-12)
    assert 0.96 <= d.min() < d.max() <= 1.04


def test_impurities_keep_their_own_mass_and_seed_reproduces():
    sc = paper_scene(depth=20, velocity=0.1, grains=100, mass_spread=0.1, seed=5)
    m = sc.masses()
    assert np.all(m[19:24] == 0.5)
    assert np.all(np.abs(m[:19] - 1) <= 0.1) and np.std(m[30:]) > 0.03
    np.testing.assert_array_equal(m, paper_scene(depth=20, velocity=0.1, grains=100, mass_spread=0.1,
                                                 seed=5).masses())
    assert not np.array_equal(m, paper_scene(depth=20, velocity=0.1, grains=100, mass_spread=0.1,
                                             seed=6).masses())


def test_normal_distribution_is_truncated_at_two_sigma():
    m = Scene(chain=Chain(grains=5000, mass_spread=0.2, distribution="normal", seed=1)).masses()
    assert np.all(np.abs(m - 1) <= 0.4 + 1e-12)
    assert abs(np.std(m) - 0.2 * 0.88) < 0.01           # std of a ±2σ-truncated normal: 0.880σ


@pytest.mark.parametrize("key, value", [("mass_spread", -0.01), ("mass_spread", 0.5), ("diameter_spread", 0.7),
                                        ("seed", -1), ("seed", 1.5), ("distribution", "lognormal")])
def test_bad_disorder_is_a_scene_error(key, value):
    with pytest.raises(SceneError, match=f"chain.{key}"):
        Chain(**{key: value})


def test_toml_round_trip_keeps_the_disorder():
    sc = paper_scene(depth=300, velocity=0.1, mass_spread=0.03, diameter_spread=0.02, seed=9,
                     distribution="normal")
    back = Scene.from_toml_string(sc.to_toml())
    assert back.chain == sc.chain
    np.testing.assert_array_equal(back.masses(), sc.masses())


def test_disordered_chain_shortcuts_exact_and_energy_conserved():
    sc = paper_scene(depth=150, velocity=0.1, grains=400, mass_spread=0.05, diameter_spread=0.03, seed=2)
    sc = sc.with_(sensor={"duration": 12.0})
    fast = simulate(sc)
    full = simulate(sc, active_window=False, light_cone=False)
    assert np.array_equal(fast.v, full.v)
    snap = simulate(sc.with_(sensor={"duration": 6.0}), snapshots=1.0)
    model = ChainModel.from_scene(sc)
    e = [model.energy(u, v) for u, v in zip(snap.snapshot_u, snap.snapshot_v)]
    assert abs(e[-1] - e[0]) / e[0] < 1e-6
