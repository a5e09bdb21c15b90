"""Numerics of the forward simulator: orders, stability limits, shortcuts, hard cases."""

import numpy as np
import pytest

from minefinder.forward import _kernels as K
from minefinder.base.errors import SceneError
from minefinder.scene import Impurity, paper_scene
from minefinder.echo import echo_features
from minefinder.forward import STABILITY_LIMIT, resolve_solver, simulate

from tests.conftest import echo_of, small_scene


def _order(method, dts, scene):
    ref = simulate(scene.with_(solver={"method": "srkn4", "dt": dts[-1] / 4}))
    errs = [np.abs(simulate(scene.with_(solver={"method": method, "dt": dt})).traces - ref.traces).max()
            for dt in dts]
    return np.polyfit(np.log(dts), np.log(errs), 1)[0], errs


# A smooth case: weak impulse, no contact ever opens.
SMOOTH = small_scene(grains=200, depth=100, velocity=0.01).with_(
    sensor={"duration": 4.0, "sample_interval": 0.008, "grains": [1, 2, 50]})


@pytest.mark.parametrize("method,dts,order", [
    ("verlet", [2e-3, 1e-3, 5e-4], 2.0),
    ("gear3", [5e-4, 2.5e-4, 1.25e-4], 3.0),
    ("srkn4", [8e-3, 4e-3, 2e-3], 4.0),
])
def test_convergence_order(method, dts, order):
    slope, _ = _order(method, dts, SMOOTH)
    assert abs(slope - order) < 0.15, slope


def _harmonic_propagator(method, h):
    """One step of each integrator on x'' = -x, as a matrix on its state vector."""
    if method == "verlet":
        kick = np.array([[1, 0], [-h / 2, 1]])
        return kick @ np.array([[1, h], [0, 1]]) @ kick
    if method == "srkn4":
        m = np.eye(2)
        for i in range(7):
            m = np.array([[1, 0], [-K.SRKN_KICKS[i] * h, 1]]) @ m
            if i < 6:
                m = np.array([[1, K.SRKN_DRIFTS[i] * h], [0, 1]]) @ m
        return m
    pascal = np.array([[1, 1, 1, 1], [0, 1, 2, 3], [0, 0, 1, 3], [0, 0, 0, 1]], float)
    row = -(h * h / 2) * pascal[0] - pascal[2]
    return pascal + np.outer(K.GEAR_C, row)


@pytest.mark.parametrize("method", ["verlet", "gear3", "srkn4"])
def test_stability_limits_are_those_of_the_methods(method):
    lim = STABILITY_LIMIT[method]
    radius = lambda h: np.max(np.abs(np.linalg.eigvals(_harmonic_propagator(method, h))))  # noqa: E731
    assert radius(0.99 * lim) <= 1 + 1e-9
    assert radius(1.03 * lim) > 1 + 1e-6


def test_srkn_coefficients_satisfy_order_conditions():
    b, a = K.SRKN_KICKS, K.SRKN_DRIFTS
    assert b.sum() == pytest.approx(1.0, abs=1e-15)
    assert a.sum() == pytest.approx(1.0, abs=1e-15)
    assert np.allclose(b, b[::-1]) and np.allclose(a, a[::-1])   # symmetric: even order


def test_dt_beyond_stability_limit_is_rejected():
    sc = paper_scene(depth=500)
    _, _, limit = resolve_solver(sc.with_(solver={"method": "verlet"}))
    with pytest.raises(SceneError, match="solver.dt"):
        resolve_solver(sc.with_(solver={"method": "verlet", "dt": 1.01 * limit}))
    with pytest.raises(SceneError, match="solver.dt"):
        simulate(sc.with_(solver={"method": "verlet", "dt": 1.01 * limit}))


def test_srkn_stable_near_its_limit_on_the_chain():
    sc = paper_scene(depth=500, velocity=0.05).with_(sensor={"duration": 20.0})
    _, _, limit = resolve_solver(sc.with_(solver={"method": "srkn4"}))
    res = simulate(sc.with_(solver={"method": "srkn4", "dt": 0.9 * limit}))
    assert np.all(np.isfinite(res.v)) and np.max(np.abs(res.v)) <= 0.05 * 1.0001


# -- shortcuts ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", ["verlet", "gear3", "srkn4"])
def test_active_window_is_bit_identical(method):
    sc = paper_scene(depth=300, velocity=0.1).with_(
        sensor={"duration": 12.0, "grains": [1, 150, 302]},
        solver={"method": method, "dt": {"verlet": 1e-3, "gear3": 1e-3, "srkn4": 4e-3}[method]})
    full = simulate(sc, active_window=False, light_cone=False)
    win = simulate(sc, active_window=True, light_cone=False)
    assert np.array_equal(full.traces, win.traces)
    assert win.grain_steps < 0.8 * full.grain_steps


@pytest.mark.parametrize("vi", [0.01, 0.1, 1.0])
def test_light_cone_matches_full_chain(vi):
    sc = paper_scene(depth=400, velocity=vi).with_(chain={"grains": 2000})   # duration auto: echo only
    full = simulate(sc, active_window=False, light_cone=False)
    fast = simulate(sc)
    assert np.max(np.abs(full.v - fast.v)) <= 1e-12 * vi
    assert fast.grain_steps * 4 < full.grain_steps


def test_light_cone_respects_deep_sensors():
    sc = paper_scene(depth=400, velocity=0.05).with_(chain={"grains": 1500},
                                                     sensor={"grains": [1, 390], "duration": 14.0})
    full = simulate(sc, active_window=False, light_cone=False)
    fast = simulate(sc)
    assert np.max(np.abs(full.traces - fast.traces)) <= 1e-12 * 0.05


def test_auto_duration_records_the_echo_and_stops_soon_after():
    sc = paper_scene(depth=600, velocity=0.05)
    res, echo = echo_of(sc)
    f = echo_features(res.t, echo)
    assert f is not None and f.polarity == -1
    assert res.t[-1] - f.peak_time < 4.0
    assert res.t[-1] < 2.0 * res.model.travel_time()[-1]   # well before the wall echo


def test_no_impurity_auto_duration_includes_wall_echo():
    res = simulate(paper_scene(depth=None, velocity=0.05))
    assert res.t[-1] > 2.0 * res.model.travel_time()[-1]


# -- hard cases ---------------------------------------------------------------------------------------

def test_weak_impulses_scale_exactly():
    """Displacements from equilibrium keep a 1e-8 impulse's echo: echo/vᵢ equal for 1e-6 and 1e-8."""
    out = {}
    for vi in (1e-6, 1e-8):
        res, echo = echo_of(paper_scene(depth=300, velocity=vi))
        out[vi] = echo / vi
    scale = np.max(np.abs(out[1e-6]))
    assert scale > 1e-3
    assert np.max(np.abs(out[1e-6] - out[1e-8])) <= 1e-3 * scale


@pytest.mark.parametrize("vi", [1e-8, 1e-4, 0.3, 1.0])
def test_impulse_range_stays_finite_and_converges(vi):
    sc = paper_scene(depth=200, velocity=vi).with_(chain={"grains": 400}, sensor={"duration": 9.0})
    a = simulate(sc)
    b = simulate(sc.with_(solver={"method": "srkn4", "dt": a.dt / 2}))
    assert np.all(np.isfinite(a.v))
    assert np.max(np.abs(a.v - b.v)) <= 1e-3 * vi


@pytest.mark.parametrize("case", [
    dict(exponent=4.0),
    dict(mass=0.05),
    dict(mass=20.0),
    dict(depth=1),
    dict(depth=396),   # touches the wall: grains 396..400 of 400
])
def test_hard_scenes_are_stable_and_converged(case):
    exponent = case.get("exponent", 2.5)
    imp = Impurity(depth=case.get("depth", 150), count=5, mass=case.get("mass", 0.5))
    vi = 0.1
    sc = paper_scene(depth=None, velocity=vi, exponent=exponent).with_(
        chain={"grains": 400}, impurities=[imp], sensor={"duration": 14.0})
    a = simulate(sc, snapshots=0.5)
    b = simulate(sc.with_(solver={"method": "srkn4", "dt": a.dt / 2}))
    assert np.all(np.isfinite(a.v))
    assert np.max(np.abs(a.v - b.v)) <= 1e-4 * vi
    e0 = 0.5 * sc.masses()[0] * vi**2   # the impulse's energy (grain 1 may be an impurity)
    assert np.max(np.abs(a.energy() - e0)) <= 1e-5 * e0


def test_contacts_opening_at_the_top():
    """A strong impulse makes the top grains separate (force exactly zero); still stable and converged."""
    vi = 1.0
    sc = paper_scene(depth=None, velocity=vi).with_(chain={"grains": 300},
                                                     sensor={"duration": 6.0, "grains": [1, 2, 3]})
    a = simulate(sc, snapshots=0.01, light_cone=False)
    gap = a.model.overlaps[0] + a.snapshot_u[:, 1] - a.snapshot_u[:, 0]
    assert gap.min() < 0          # the top contact did open
    b = simulate(sc.with_(solver={"method": "srkn4", "dt": a.dt / 2}))
    assert np.max(np.abs(a.v - b.v)) <= 1e-3 * vi
    e = a.energy()
    assert np.max(np.abs(e - 0.5 * vi**2)) <= 1e-4 * 0.5 * vi**2


@pytest.mark.parametrize("grains", [1, 10, 10_000])
def test_chain_lengths(grains):
    depth = min(5, grains) if grains < 100 else 1000
    imps = [Impurity(depth=depth, count=1, mass=0.5)] if grains > 1 else []
    sc = paper_scene(depth=None, velocity=0.05).with_(chain={"grains": grains}, impurities=imps,
                                                       sensor={"duration": "auto"})
    res = simulate(sc)
    assert np.all(np.isfinite(res.v))
    if grains == 10_000:
        assert res.max_window < 2000   # the light cone kept the deep chain out


# -- the contact dashpot --------------------------------------------------------------------------------

DAMPED = SMOOTH.with_(chain={"damping": 5.0})


@pytest.mark.parametrize("method,dts", [("verlet", [2e-3, 1e-3, 5e-4]), ("srkn4", [8e-3, 4e-3, 2e-3]),
                                        ("gear3", [2e-3, 1e-3, 5e-4])])
def test_damped_chain_converges_at_second_order(method, dts):
    """The dashpot is split off (Strang) and solved by the implicit midpoint rule: 2nd order in dt (a dashpot
    evaluated with the velocity of another stage is 1st order: γ_eff ≈ γ·(1 + 7.4·dt))."""
    slope, errs = _order(method, dts, DAMPED)
    assert slope > 1.85, (slope, errs)


@pytest.mark.parametrize("gamma", [150.0, 200.0, 1000.0])
def test_large_damping_never_adds_energy(gamma):
    sc = paper_scene(depth=300, velocity=0.05).with_(chain={"grains": 400, "damping": gamma},
                                                     sensor={"duration": 4.0})
    method, dt, _ = resolve_solver(sc)
    m_min = float(sc.masses().min())
    assert dt * 4.0 * gamma / m_min <= 1.0 + 1e-12           # the automatic step resolves the dashpot
    e0 = 0.5 * 0.05**2
    undamped_dt = resolve_solver(sc.with_(chain={"damping": 0.0}))[1]
    for step in (dt, undamped_dt):                            # ... and a step 10-100x too large stays stable
        e = simulate(sc.with_(solver={"method": method, "dt": step}), snapshots=0.05).energy()
        assert np.all(np.diff(e) <= 1e-12 * e0) and e[0] <= e0 * (1 + 1e-12)


def test_undamped_runs_have_no_dashpot_pass():
    """damping = 0 runs the conservative kernel only (bit-identical to a scene that never mentions it)."""
    sc = paper_scene(depth=100, velocity=0.05).with_(chain={"grains": 200}, sensor={"duration": 3.0})
    a = simulate(sc)
    b = simulate(sc.with_(chain={"damping": 0.0}))
    assert np.array_equal(a.traces, b.traces) and a.warnings == []


# -- tiny impulses and odd regimes ------------------------------------------------------------------------

def test_impulse_too_weak_for_double_precision_is_refused():
    with pytest.raises(SceneError, match="too weak.*scale the signal"):
        simulate(paper_scene(depth=300, velocity=1e-11))
    simulate(paper_scene(depth=300, velocity=2e-10).with_(chain={"grains": 400}, sensor={"duration": 1.0}))


@pytest.mark.parametrize("case,needle", [
    (dict(grains=1, impurities=[]), "single grain"),
    (dict(exponent=2.0, velocity=3.0), "validated up to"),
    (dict(gravity=0.0, top_load=1e-3), "validated up to"),
    (dict(damping=1.0), "second order"),
])
def test_scenes_outside_the_validated_regime_carry_a_warning(case, needle):
    sc = paper_scene(depth=None, velocity=case.get("velocity", 0.05), exponent=case.get("exponent", 2.5))
    chain = {k: case[k] for k in ("grains", "gravity", "top_load", "damping") if k in case}
    sc = sc.with_(chain={"grains": 50, **chain}, sensor={"duration": 0.5})
    res = simulate(sc)
    assert any(needle in w for w in res.warnings), res.warnings
    assert simulate(sc.with_(solver={"method": "srkn4", "dt": res.dt})).warnings == []   # explicit step: no claim


def test_ordinary_scenes_carry_no_warning():
    for vi in (0.01, 0.3, 1.0):
        assert simulate(paper_scene(depth=100, velocity=vi).with_(chain={"grains": 200},
                                                                   sensor={"duration": 1.0})).warnings == []


# -- one kernel, one signature ------------------------------------------------------------------------------

@pytest.mark.parametrize("mode,p", list(enumerate([1.5, 2.0, 2.5, 3.0, 1.0])) + [(5, 1.7), (5, 2.9)])
def test_static_forces_are_bit_identical_to_the_kernels(mode, p, rng):
    """The model computes F(δ0) in NumPy (no numba at model time); the kernel must see exactly zero force."""
    from minefinder.forward.model import static_forces

    d0 = 10 ** rng.uniform(-12, 0, 5000)
    c = 10 ** rng.uniform(0, 5, 5000)
    f0 = static_forces(d0, c, mode, p)
    df = np.empty_like(d0)
    K.force_change(np.zeros(d0.size + 1), d0, c, f0, mode, p, d0.size, df)
    assert np.all(df == 0.0)


def test_every_scene_uses_the_one_kernel_signature():
    base = small_scene(grains=60, depth=20, velocity=0.05).with_(sensor={"duration": 0.3, "grains": [1, 30]})
    simulate(base, leading_peaks=True)
    simulate(base.with_(chain={"damping": 2}, solver={"method": "gear3", "dt": 1e-3}), snapshots=0.1)
    simulate(base.with_(chain={"exponent": 2.7}, solver={"method": "verlet", "dt": 1e-3}), active_window=False)
    assert len(K.advance.signatures) == 1
    assert K.advance.signatures[0] == K.ADVANCE_SIGNATURE.args
    assert K.cache_is_warm() is True


@pytest.mark.slow   # 10 s idle: a compile from an empty cache in a fresh process
def test_threads_preparing_the_kernel_at_once_compile_it_once(tmp_path):
    """The estimate's worker threads simulate at once; in a fresh process with an empty cache the second used
    to find compilation disabled by the first (``RuntimeError``). Run in a child with a cache of its own."""
    import os
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent("""
        import threading
        from minefinder.forward import _kernels as K
        errors, go = [], threading.Barrier(2)
        def prepare():
            go.wait()
            try:
                K.prepare()
            except Exception as e:
                errors.append(repr(e))
        threads = [threading.Thread(target=prepare) for _ in range(2)]
        [t.start() for t in threads]
        [t.join() for t in threads]
        assert not errors, errors
        assert len(K.advance.signatures) == 1
        print("ok")
    """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]
