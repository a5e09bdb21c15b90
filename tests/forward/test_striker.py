"""The striker source: momentum and energy handed to the chain, convergence in dt, trains and rebounds, SI.

The striker is two extra kernel bodies above grain 1 (:mod:`minefinder.forward.striker`): a fixed anchor that
applies the striker's weight and the striker itself, touching grain 1 at t = 0.
"""

import numpy as np
import pytest
from scipy.signal import find_peaks

from minefinder.base.errors import SceneError
from minefinder.forward import simulate
from minefinder.scene import Scene


def striker_scene(mass=2.0, speed=0.1, *, grains=60, duration=1.5, sample_interval=0.004, method="auto",
                  dt="auto", sensors=(1, 30), **chain):
    return Scene.from_dict({
        "chain": {"grains": grains, **chain},
        "impulse": {"striker_mass": mass, "striker_speed": speed},
        "sensor": {"grains": list(sensors), "duration": duration, "sample_interval": sample_interval,
                   "record_striker": True},
        "solver": {"method": method, "dt": dt}})


def total_momentum(result):
    m_s = result.model.striker.mass
    return m_s * result.snapshot_striker[:, 1] + result.snapshot_v @ result.model.masses


def wall_force_change(result):
    """The wall contact's force change on the last grain at each snapshot (upward positive)."""
    model = result.model
    overlap = np.maximum(model.overlaps[-1] - result.snapshot_u[:, -1], 0.0)
    return model.force_coefficient[-1] * overlap**model.p - model.static_force[-1]


@pytest.mark.parametrize("method, rtol", [("verlet", 1e-9), ("srkn4", 1e-4)])
def test_momentum_change_is_the_impulse_of_weight_and_wall(method, rtol):
    """Σ m·v of striker and chain changes by -m_s·g·t plus the wall's impulse; the pulse reflects off the wall
    within the window. Verlet's kicks sit at step ends, so the trapezoid of the external force over step-end
    snapshots is its exact momentum change; srkn4 kicks in between (agreement to the trapezoid's error, 6e-5)."""
    dt = 4e-4 if method == "verlet" else 1e-3
    r = simulate(striker_scene(mass=2.0, grains=30, duration=2.5, method=method, dt=dt), snapshots=dt)
    t = r.snapshot_times
    wall = wall_force_change(r)
    assert np.abs(wall).max() > 0.5             # the wave has reached the wall and is being reflected
    weight = r.model.striker.weight
    external = -weight + wall
    impulse = np.concatenate(([0.0], np.cumsum(0.5 * (external[1:] + external[:-1]) * np.diff(t))))
    p = total_momentum(r)
    scale = r.model.striker.mass * 0.1
    assert np.abs((p - p[0]) - impulse).max() < rtol * scale + 1e-12
    # without the weight the balance fails by m_s·g·t: the weight is really applied
    assert np.abs((p - p[0]) - (impulse + weight * t)).max() > 0.1 * scale


def test_energy_is_conserved_to_the_integrators_order():
    """An elastic chain and its striker conserve kinetic + contact + gravitational energy; the error of srkn4
    shrinks at its order with a striker (2.5: the contact starts at zero overlap, where the Hertz force ∝ δ^1.5
    makes the motion's fourth derivative singular), Verlet's at 2."""
    drift = {}
    for method, dts in (("verlet", (2e-4, 1e-4)), ("srkn4", (2e-3, 1e-3))):
        for dt in dts:
            e = simulate(striker_scene(method=method, dt=dt), snapshots=0.004).energy()
            assert e[0] == pytest.approx(0.5 * 2.0 * 0.1**2)
            drift[method, dt] = np.abs(e - e[0]).max() / e[0]
    assert drift["srkn4", 1e-3] < 1e-7 and drift["verlet", 1e-4] < 2e-6
    assert np.log2(drift["verlet", 2e-4] / drift["verlet", 1e-4]) == pytest.approx(2.0, abs=0.2)
    assert np.log2(drift["srkn4", 2e-3] / drift["srkn4", 1e-3]) > 2.2


def test_convergence_order_in_dt():
    """Grain 1's record converges at second order with Verlet and at about 2.5 with srkn4 (see above)."""
    ref = simulate(striker_scene(method="srkn4", dt=1e-4)).trace(1)
    orders = {}
    for method, dts in (("verlet", (2e-4, 1e-4, 5e-5)), ("srkn4", (4e-3, 2e-3, 1e-3))):
        err = [np.abs(simulate(striker_scene(method=method, dt=dt)).trace(1) - ref).max() for dt in dts]
        orders[method] = np.log2(np.array(err[:-1]) / err[1:])
    assert np.all(np.abs(orders["verlet"] - 2.0) < 0.15), orders
    assert np.all(orders["srkn4"] > 2.3), orders


def test_grain_indices_keep_their_meaning():
    """``trace(1)`` is grain 1, at rest at t = 0; the striker's record starts at its speed; snapshots hold the
    grains only."""
    r = simulate(striker_scene(grains=40, duration=0.2), snapshots=0.05, leading_peaks=True)
    assert r.trace(1)[0] == 0.0 and r.striker_v[0] == -0.1
    assert r.traces.shape == (r.t.size, 2) and r.striker_v.shape == r.t.shape
    assert r.snapshot_u.shape[1] == 40 and r.snapshot_striker.shape == (r.snapshot_times.size, 2)
    assert r.leading_peak.shape == (40,) and r.leading_peak[0] > 0.05     # grain 1's first pass, not the striker
    kick_like = simulate(Scene.from_dict({"chain": {"grains": 40}, "sensor": {"duration": 0.2}}))
    assert kick_like.striker_v is None


def _trains(mass):
    r = simulate(striker_scene(mass=mass, grains=250, duration=3.0, sensors=(1, 100)))
    down = -r.trace(100)
    peaks, _ = find_peaks(down, height=0.8 * down.max(), prominence=0.05 * down.max())
    return r, len(peaks)


def test_heavy_striker_sends_a_train_and_light_one_rebounds():
    """A striker of 8 grain masses sends a train of solitary waves of nearly equal height; one of 1 sends one
    leading wave (its tail decays below 80 %); a striker of 0.25 bounces back up off grain 1."""
    heavy, n_heavy = _trains(8.0)
    _, n_equal = _trains(1.0)
    assert n_heavy >= 4 and n_equal == 1
    assert heavy.striker_v.max() < 0             # the heavy striker keeps pushing down
    light = simulate(striker_scene(mass=0.25, grains=60, duration=0.5))
    assert light.striker_v.max() > 0.3 * 0.1     # moving up after the collision


def test_si_scene_converts_the_striker():
    """A striker scene in SI units simulates the same physics as its program-unit twin."""
    prog = striker_scene(mass=2.0, grains=40, duration=0.6, sensors=(1, 20))
    si = prog.converted("si")
    units = si.unit_system()
    assert si.impulse.striker_mass * 1.0 == pytest.approx(units.from_si(prog.unit_system().to_si(2.0, "mass"),
                                                                            "mass"))
    assert Scene.from_toml_string(si.to_toml()).impulse == si.impulse
    a = simulate(prog)
    b = simulate(si)
    v_scale = si.impulse.striker_speed / prog.impulse.striker_speed
    assert b.t.size == a.t.size
    assert np.abs(b.trace(20) / v_scale - a.trace(20)).max() < 1e-6 * 0.1
    assert np.abs(b.striker_v / v_scale - a.striker_v).max() < 1e-6 * 0.1


def test_too_weak_striker_names_its_speed():
    with pytest.raises(SceneError, match="impulse.striker_speed"):
        simulate(striker_scene(speed=1e-13, grains=20, duration=0.1, sensors=(1,)))


def test_kick_scene_runs_none_of_the_striker_or_instrument_code(monkeypatch):
    """A scene without the new keys never reaches the striker's column or the instrument: its kernel gets the
    model's own arrays and its record is the kernel's array (the path of the code before them)."""
    import sys

    def refuse(*args, **kwargs):
        raise AssertionError("a kick scene with an ideal sensor reached striker or instrument code")

    sim_module = sys.modules[simulate.__module__]
    sensor_module = sys.modules["minefinder.forward.sensor"]
    monkeypatch.setattr(sim_module, "kernel_arrays", refuse)
    for name in ("butterworth", "delayed"):
        monkeypatch.setattr(sensor_module, name, refuse)
    r = simulate(Scene.from_dict({"chain": {"grains": 50}, "sensor": {"grains": [1, 10], "duration": 0.5}}),
                 snapshots=0.1, leading_peaks=True)
    assert r.model.striker is None and r.striker_v is None and r.snapshot_striker is None
    assert r.trace(1)[0] == -0.1 and r.snapshot_u.shape[1] == 50 and r.leading_peak[0] == 0.1


def test_echo_tolerance_is_refused_with_a_striker():
    """The echo-error envelope was measured for the kick; a striker scene says so instead of borrowing it."""
    s = striker_scene(grains=20, duration=0.1, sensors=(1,)).with_(solver={"echo_tolerance": 1e-4})
    with pytest.raises(SceneError, match="echo_tolerance was validated for the kick only"):
        simulate(s)


def test_shortcuts_stay_exact_with_a_striker():
    """The active window and the light cone skip only grains at rest or out of reach, with the two extra bodies
    on top as without them: the record of the full chain."""
    s = Scene.from_dict({"chain": {"grains": 300}, "impurity": [{"depth": 80, "count": 5, "mass": 0.5}],
                         "impulse": {"striker_mass": 2.0, "striker_speed": 0.1},
                         "sensor": {"grains": [1, 20], "duration": "auto", "record_striker": True}})
    fast, full = simulate(s), simulate(s, active_window=False, light_cone=False)
    assert fast.grain_steps < 0.6 * full.grain_steps
    assert np.abs(fast.traces - full.traces).max() <= 1e-12 * 0.1      # the light cone: to round-off
    assert np.abs(fast.striker_v - full.striker_v).max() <= 1e-12 * 0.1
