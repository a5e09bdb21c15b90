"""The viscoelastic contact law (Kuwabara & Kono 1987; Brilliantov et al. 1996): ``F = c·δ**p + η·√δ·dδ/dt >= 0``.

Checked: second-order convergence of every integrator, the energy lost against the work of the damping force,
the coefficient of restitution of two spheres against the Kuwabara–Kono expansion (Schwager & Pöschel 1998),
no attraction where the clamp acts, the automatic step's echo error, the η → loss calibration on the paper's
chain, units, and that the dashpot and elastic paths are untouched.
"""

import math

import numpy as np
import pytest

from minefinder.base.errors import SceneError
from minefinder.forward import ChainModel, pristine_twin, simulate
from minefinder.scene import Chain, Impulse, Scene, Sensor, Solver, paper_scene

from tests.conftest import small_scene

SMOOTH = small_scene(grains=200, depth=100, velocity=0.01).with_(
    sensor={"duration": 4.0, "sample_interval": 0.008, "grains": [1, 2, 50]})
VISCO = SMOOTH.with_(chain={"damping": 20.0, "damping_law": "viscoelastic"})   # 22 % loss by grain 50


def _order(method, dts, scene):
    ref = simulate(scene.with_(solver={"method": "srkn4", "dt": dts[-1] / 4}))
    errs = [np.abs(simulate(scene.with_(solver={"method": method, "dt": dt})).traces - ref.traces).max()
            for dt in dts]
    return np.polyfit(np.log(dts), np.log(errs), 1)[0], errs


@pytest.mark.parametrize("method,dts", [pytest.param("verlet", [2e-3, 1e-3, 5e-4], marks=pytest.mark.slow),
                                        ("srkn4", [8e-3, 4e-3, 2e-3]),
                                        pytest.param("gear3", [2e-3, 1e-3, 5e-4], marks=pytest.mark.slow)])
def test_viscoelastic_chain_converges_at_second_order(method, dts):
    """Strang-split like the dashpot, with η·√δ at the frozen positions of each damping half step: order 2
    (measured 2.00, 2.05, 2.08)."""
    slope, errs = _order(method, dts, VISCO)
    assert 1.9 < slope < 2.3, (slope, errs)


def _damping_work(result, eta):
    """∫ Σ_k g_k·(dδ_k/dt)² dt over the run (trapezoid over every step), g_k = η·√δ_k clamped as the kernel."""
    m = result.model
    u = np.pad(result.snapshot_u, ((0, 0), (0, 1)))
    v = np.pad(result.snapshot_v, ((0, 0), (0, 1)))
    d = np.maximum(m.overlaps + u[:, 1:] - u[:, :-1], 0.0)
    rate = v[:, 1:] - v[:, :-1]
    g = eta * np.sqrt(d) * (m.force_coefficient > 0)
    elastic = m.force_coefficient * d**m.p
    clamp = (rate < 0) & (g * -rate > elastic)
    g = np.where(clamp, elastic / np.where(clamp, -rate, 1.0), g)
    return float(np.trapezoid((g * rate**2).sum(axis=1), result.snapshot_times))


def test_energy_lost_equals_the_work_of_the_damping_force():
    """E(0) - E(T) = ∫ η·√δ·(dδ/dt)² dt to second order in dt (74 % of the impulse's energy dissipated; measured
    relative mismatch 1.9e-5, 4.7e-6, 1.2e-6 at dt = 4e-3, 2e-3, 1e-3)."""
    eta = 30.0
    sc = paper_scene(depth=None, velocity=0.05).with_(chain={"grains": 60, "damping": eta,
                                                             "damping_law": "viscoelastic"}, sensor={"duration": 3.0})
    mismatch = []
    for dt in (2e-3, 1e-3):
        r = simulate(sc.with_(solver={"method": "srkn4", "dt": dt}), snapshots=dt)
        e = r.energy()
        work = _damping_work(r, eta)
        assert work > 0.5 * e[0]
        assert np.all(np.diff(e) <= 1e-12 * e[0])               # the damping never adds energy
        mismatch.append(abs(e[-1] - e[0] + work) / work)
    assert mismatch[1] < 2e-6 and 3.0 < mismatch[0] / mismatch[1] < 5.0, mismatch


C_HERTZ, MU = 2.5 * 5657.0, 0.5      # n·a of the default chain; reduced mass of two unit grains


def _restitution(v, eta, steps=4000):
    """Coefficient of restitution of two free unit spheres meeting at speed ``v`` (srkn4, collision/steps)."""
    tc = 3.2187 * (MU / C_HERTZ) ** 0.4 * v ** -0.2         # the elastic Hertz collision time
    sc = Scene(chain=Chain(grains=2, gravity=0.0, bottom="free", damping=eta, damping_law="viscoelastic"),
               impulse=Impulse(velocity=v), sensor=Sensor(grains=(1, 2), sample_interval=tc / 100, duration=3 * tc),
               solver=Solver(method="srkn4", dt=tc / steps))
    r = simulate(sc)
    return (r.traces[-1, 0] - r.traces[-1, 1]) / v, r


def test_restitution_follows_kuwabara_kono():
    """1 - e = C₁·(η/c)·(c/μ)^(2/5)·v^(1/5) - C₂·((η/c)·(c/μ)^(2/5)·v^(1/5))² + ... (Schwager & Pöschel 1998,
    PRE 57:650; C₁ = 1.15344 = (5/4)^(3/5)·(4/5)·B(3/5, 3/2) from the elastic trajectory, C₂ = 0.79826): e falls
    with the impact speed, and the prefactor and exponent of the expansion are reproduced."""
    c1, c2 = 1.15344, 0.79826
    speeds = np.array([1e-3, 1e-2, 1e-1])
    e = np.array([_restitution(v, 1.0)[0] for v in speeds])
    assert np.all(np.diff(e) < 0)                                   # decreasing with speed
    slope = np.polyfit(np.log(speeds), np.log(1 - e), 1)[0]
    assert slope == pytest.approx(0.2, abs=0.003)
    x = (1.0 / C_HERTZ) * (C_HERTZ / MU) ** 0.4 * speeds ** 0.2
    np.testing.assert_allclose(1 - e, c1 * x - c2 * x * x, rtol=2e-3)
    e_fast, _ = _restitution(1.0, 10.0)                             # 1 - e = 4.8 %: the second term matters
    x = (10.0 / C_HERTZ) * (C_HERTZ / MU) ** 0.4
    assert 1 - e_fast == pytest.approx(c1 * x - c2 * x * x, rel=3e-3)


def test_the_total_force_is_never_attractive():
    """A strongly damped collision (e = 0.15): the viscous force of the separating contact would exceed the
    elastic one, and is clamped: the relative velocity v₁ - v₂ (which the contact force alone changes, at
    F·(1/m₁ + 1/m₂) >= 0) never decreases."""
    e, r = _restitution(0.1, 1000.0)
    assert 0.1 < e < 0.2                        # unclamped: e = 0.034, and v₁ - v₂ falls by 1.2e-3·v at the end
    w = r.traces[:, 0] - r.traces[:, 1]
    # the damping and elastic kicks are split, so their sum is >= 0 to O(dt²) only (-8e-10·v at this step)
    assert np.all(np.diff(w) >= -1e-7 * 0.1), np.diff(w).min()


#: η (program units, mass/(time·√length)) for a loss of the leading peak by mid-chain (grain 500 of the paper's
#: chain, vᵢ = 0.1, against the elastic chain's leading peak there); measured by root-finding.
LOSS_BY_ETA = {0.3805: 0.02, 0.9897: 0.05, 2.094: 0.10, 4.709: 0.20, 8.109: 0.30}


@pytest.mark.parametrize("eta", [0.3805, 8.109])
def test_eta_gives_the_tabulated_mid_chain_loss(eta):
    base = paper_scene(depth=None, velocity=0.1)
    duration = 1.15 * float(ChainModel.from_scene(base).travel_time()[499])
    peaks = [simulate(base.with_(chain={"damping": g, "damping_law": "viscoelastic"}, sensor={"duration": duration}),
                      leading_peaks=True).leading_peak[499] for g in (0.0, eta)]
    assert 1 - peaks[1] / peaks[0] == pytest.approx(LOSS_BY_ETA[eta], abs=2e-3)


@pytest.mark.parametrize("depth,vi,eta", [(200, 0.3, 8.109), (500, 0.05, 0.3805)])
def test_automatic_step_keeps_the_echo_accurate(depth, vi, eta):
    """The echo at dt = "auto" against the echo at half that step: within 1e-4 of the echo's amplitude and
    1e-5·vᵢ (measured over depth 200/500, vᵢ 0.05–0.3, η up to 8.1: at most 9.6e-5 and 8.8e-6·vᵢ, as elastic)."""
    sc = paper_scene(depth=depth, velocity=vi).with_(chain={"damping": eta, "damping_law": "viscoelastic"})
    echoes = []
    for dt in (None, "half"):
        s = sc if dt is None else sc.with_(solver={"method": "srkn4", "dt": echoes[0][1] / 2})
        r = simulate(s)
        echoes.append((r.v - pristine_twin(r).v, r.dt))
    e1, e2 = echoes[0][0], echoes[1][0]
    err = np.abs(e1 - e2[:e1.size]).max()
    assert err < 1.2e-4 * np.abs(e2).max() and err < 1e-5 * vi, (err, np.abs(e2).max())


def test_dashpot_and_elastic_paths_are_untouched():
    """``damping_law = "dashpot"`` is the default; a viscoelastic law with η = 0 is the elastic chain, bit for bit."""
    sc = paper_scene(depth=100, velocity=0.05).with_(chain={"grains": 200}, sensor={"duration": 3.0})
    elastic = simulate(sc)
    assert np.array_equal(simulate(sc.with_(chain={"damping_law": "viscoelastic"})).traces, elastic.traces)
    damped = simulate(sc.with_(chain={"damping": 2.0}))
    assert np.array_equal(simulate(sc.with_(chain={"damping": 2.0, "damping_law": "dashpot"})).traces, damped.traces)
    visco = simulate(sc.with_(chain={"damping": 2.0, "damping_law": "viscoelastic"}))
    assert not np.array_equal(visco.traces, damped.traces)
    assert any("viscoelastic" in w for w in visco.warnings)


def test_damping_law_in_toml_and_units():
    sc = paper_scene(depth=100, velocity=0.05).with_(chain={"grains": 200, "damping": 3.0,
                                                            "damping_law": "viscoelastic"}, sensor={"duration": 2.0})
    assert Scene.from_toml_string(sc.to_toml()) == sc
    assert "damping_law" not in paper_scene().to_toml()          # the default leaves files as they were
    with pytest.raises(SceneError, match="chain.damping_law"):
        Chain(damping_law="kelvin")
    # η is mass/(time·√length): the SI scene and a similar chain are the same dynamics
    back = sc.converted("si").converted("program")
    assert back.chain.damping == pytest.approx(3.0, rel=1e-12)
    ref = simulate(sc.with_(solver={"method": "srkn4", "dt": 2e-3}))
    sim = sc.with_(solver={"method": "srkn4", "dt": 2e-3}).similar(mass=2.0, contact_coefficient=1000.0, gravity=3.0)
    scaled = simulate(sim)
    rv = scaled.scene.impulse.velocity / sc.impulse.velocity
    np.testing.assert_allclose(scaled.traces / rv, ref.traces, atol=1e-9 * sc.impulse.velocity)
    si = simulate(sc.with_(solver={"method": "srkn4", "dt": 2e-3}).converted("si"))
    rv = si.scene.impulse.velocity / sc.impulse.velocity
    np.testing.assert_allclose(si.traces / rv, ref.traces, atol=1e-9 * sc.impulse.velocity)


def test_the_automatic_step_resolves_the_viscous_rate():
    """dt = "auto" keeps 4·η·√δ_max·max(1/m)·dt <= 1, δ_max the overlap under static load plus impulse force."""
    from minefinder.forward import resolve_solver

    sc = paper_scene(depth=None, velocity=0.1).with_(chain={"grains": 300, "damping": 400.0,
                                                            "damping_law": "viscoelastic"})
    model = ChainModel.from_scene(sc)
    _, dt, _ = resolve_solver(sc, model)
    rate = 4 * 400.0 * math.sqrt(model.dynamic_overlap()) / float(model.masses.min())
    assert rate * dt <= 1 + 1e-12
    assert dt < resolve_solver(sc.with_(chain={"damping": 0.0}))[1]        # it binds here


@pytest.mark.parametrize("eta", [300.0, pytest.param(3000.0, marks=pytest.mark.slow)])
def test_heavy_viscous_damping_never_adds_energy(eta):
    """Stable at any η·√δ·dt/m: at the automatic step and at the undamped chain's (7× and 52× larger)."""
    from minefinder.forward import resolve_solver

    sc = paper_scene(depth=300, velocity=0.05).with_(chain={"grains": 400, "damping": eta,
                                                            "damping_law": "viscoelastic"}, sensor={"duration": 4.0})
    method, dt, _ = resolve_solver(sc)
    e0 = 0.5 * 0.05**2
    for step in (dt, resolve_solver(sc.with_(chain={"damping": 0.0}))[1]):
        e = simulate(sc.with_(solver={"method": method, "dt": step}), snapshots=0.05).energy()
        assert np.all(np.diff(e) <= 1e-12 * e0) and e[0] <= e0 * (1 + 1e-12)
