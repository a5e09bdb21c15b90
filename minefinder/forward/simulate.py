"""Simulate a scene: integrate its chain and record what its sensors see.

:func:`simulate` builds the :class:`~minefinder.forward.model.ChainModel`, resolves the solver
(:mod:`minefinder.forward.solver`), allocates and hands plain arrays to the numba kernel in
:mod:`minefinder.forward._kernels` (imported on the first call, so importing this module loads no numba).
It integrates only what the scene calls for:

* **active window** — grains the disturbance has not reached are exactly at rest (the kernel integrates
  displacements from equilibrium, so their force is exactly zero) and are skipped: bit-identical signals;
* **light cone** — when only sensors above depth D are recorded up to time T, grains whose signals cannot
  reach a sensor by T (bounded by a time of flight with a 25 % faster speed, impulse load included, and a
  margin of 24 grains) are frozen; the surface signal agrees with the full chain to round-off;
* ``duration = "auto"`` stops once the deepest impurity's echo (or the wall's) has been recorded.

A striker scene integrates two more bodies above grain 1 (:mod:`minefinder.forward.striker`); the record then
passes through the scene's instrument (:mod:`minefinder.forward.sensor`; an ideal one leaves it untouched).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from ..physics import equilibrium as eq
from ..base.errors import SceneError
from ..base.peaks import parabolic_vertex
from ..scene.schema import Scene
from . import _codes as C
from . import budget
from .result import SimulationResult
from .sensor import apply_sensor
from .striker import STRIKER_BODIES, kernel_arrays
from .solver import check_resolvable, regime_warnings, resolve_duration, resolve_solver

#: Width of the at-rest guard band and growth step of the active window (grains).
WINDOW_GUARD = 16
WINDOW_CHUNK = 64
#: Light-cone safety: signal speeds up to this factor above the loaded sound speed, plus a grain margin.
CONE_SPEED_FACTOR = 1.25
CONE_MARGIN_GRAINS = 24


def simulate(scene: Scene, *, leading_peaks: bool = False, snapshots: float | None = None,
             active_window: bool = True, light_cone: bool = True,
             progress: Callable[[int, int], None] | None = None) -> SimulationResult:
    """Integrate ``scene`` from static equilibrium with grain 1 moving down at the impulse velocity (or a striker
    arriving on grain 1), and pass the record through the scene's sensor.

    Parameters
    ----------
    scene : Scene
        A :class:`~minefinder.scene.Scene`; a path is refused (:class:`SceneError`, ``parameter="scene"``):
        read it with :meth:`Scene.from_toml`.
    leading_peaks : bool
        Record each grain's first-pass leading peak (the paper's Fig. 1b); disables the light cone.
    snapshots : float, optional
        Store all grains every ``snapshots`` time units (rounded to whole steps); disables the light cone.
    active_window, light_cone : bool
        The exact shortcuts (on by default); switch off to integrate the full chain for comparison.
    progress : callable or None
        ``progress(steps_done, steps_total)``, called about 200 times during the run (None: never).

    Returns
    -------
    SimulationResult
    """
    if not isinstance(scene, Scene):
        what = f"{type(scene).__name__} {scene!r}"[:200] if isinstance(scene, str) else type(scene).__name__
        raise SceneError(f"scene must be a Scene, got {what}; read a scene file with Scene.from_toml(path)",
                         parameter="scene")
    from . import _kernels as K

    # memory and work from the scene before anything is allocated; the check builds the model it needs
    model = budget.check(scene, snapshots=snapshots).model
    check_resolvable(model)
    method, dt, dt_limit = resolve_solver(scene, model)
    duration = resolve_duration(scene, model)
    striker = model.striker
    top = 0 if striker is None else STRIKER_BODIES     # kernel index of grain 1
    n = model.grains + top
    n_steps = max(1, math.ceil(duration / dt - 1e-9))
    ds = scene.sensor.sample_interval
    n_samples = int(math.floor(duration / ds + 1e-9)) + 1

    u = np.zeros(n + 1)
    v = np.zeros(n + 1)
    g2 = np.zeros(n + 1)
    g3 = np.zeros(n + 1)
    df = np.zeros(n)
    if striker is None:
        v[0] = -model.impulse_velocity
        invm, d0, coef, f0 = 1.0 / model.masses, model.overlaps, model.force_coefficient, model.static_force
    else:
        v[1] = -striker.speed
        invm, d0, coef, f0 = kernel_arrays(model)
        df[0] = striker.weight            # the anchor's contact: the striker's weight, exactly, at every position
        # Gear starts from the true second derivative (the striker's weight); the third is 0 (zero overlap).
        g2[1] = -0.5 * dt * dt * striker.weight * invm[1]
    if method == "gear3" and striker is None:
        # Gear carries the third derivative: start it at its true value (the impulse strains the top
        # contact at rate v_i), or the start-up error lowers the method's order.
        k_top = model.stiffness[0]
        jerk0 = k_top * model.impulse_velocity * invm[0]
        g3[0] = dt**3 / 6.0 * jerk0
        if n > 1:
            g3[1] = -dt**3 / 6.0 * jerk0 * model.masses[0] * invm[1]
    gamma = float(scene.chain.damping)   # the kernel splits the damping off: df holds conservative forces

    record_striker = striker is not None and scene.sensor.record_striker
    sensors = np.array([1] * record_striker + [g - 1 + top for g in scene.sensor.grains], dtype=np.int64)
    traces = np.zeros((n_samples, sensors.size))
    traces[0] = v[sensors]
    sens_prev = np.zeros((2, sensors.size))

    use_cone = light_cone and not leading_peaks and snapshots is None and np.all(model.stiffness[:-1] > 0)
    cone_time = np.zeros(n)
    if use_cone:
        tt = eq.travel_time(model.dynamic_stiffness(), model.masses, speed_factor=CONE_SPEED_FACTOR)
        deepest_sensor = int(sensors.max()) - top
        shifted = np.concatenate((np.zeros(CONE_MARGIN_GRAINS), tt))[:model.grains]
        # the bodies above grain 1 are never frozen (the window shrinks from the bottom)
        cone_time = np.concatenate((np.zeros(top), np.maximum(shifted - tt[deepest_sensor], 0.0)))

    snap_stride = 0
    snaps_u = np.zeros((0, n))
    snaps_v = np.zeros((0, n))
    if snapshots is not None:
        snap_stride = max(1, int(round(snapshots / dt)))
        k_snaps = n_steps // snap_stride
        snaps_u = np.zeros((k_snaps + 1, n))
        snaps_v = np.zeros((k_snaps + 1, n))
        snaps_v[0] = v[:n]

    peak_v = np.zeros(n)
    peak_t = np.zeros(n)
    peak_locked = np.zeros(n, dtype=bool)
    peak_aux = np.zeros((3, n))
    if striker is None:
        peak_v[0] = model.impulse_velocity
        peak_aux[:, 0] = np.nan          # grain 1's peak is the impulse itself, at t = 0: nothing to refine
    else:
        peak_locked[:top] = True         # the anchor and the striker are no grains: grain 1's peak locks first

    istate = np.zeros(C.IS_LEN, dtype=np.int64)
    istate[C.IS_WFRONT] = min(WINDOW_CHUNK, n) if active_window else n
    istate[C.IS_WCONE] = n
    istate[C.IS_NEXT_SAMPLE] = 1
    istate[C.IS_NEXT_SNAP] = 1 if snapshots is not None else 0
    code = C.METHOD_CODE[method]

    # Exactly the types of the kernel's one signature (_kernels.ADVANCE_SIGNATURE): no second specialisation.
    args = (int(code), u, v, g2, g3, df, _f64(invm), _f64(d0), _f64(coef), _f64(f0), int(model.mode),
            float(model.p), gamma, int(C.DAMPING_LAW_CODE[scene.chain.damping_law]), float(dt), int(n_steps))
    tail = (int(n), WINDOW_GUARD, WINDOW_CHUNK, _f64(cone_time), float(duration) if use_cone else math.inf,
            sensors, float(ds), traces, sens_prev, int(snap_stride), snaps_u, snaps_v, bool(leading_peaks), peak_v,
            peak_t, peak_locked, peak_aux, istate)
    compile_seconds = K.prepare()
    max_window = 0
    t_start = time.perf_counter()
    chunk = n_steps if not progress else max(1, n_steps // 200)
    while istate[C.IS_STEP] < n_steps:
        K.advance(*args, int(chunk), *tail)
        max_window = max(max_window, int(min(istate[C.IS_WFRONT], n)))
        if progress:
            progress(int(istate[C.IS_STEP]), n_steps)
    wall = time.perf_counter() - t_start
    if not np.all(np.isfinite(traces)):
        raise SceneError(f"the simulation diverged (non-finite velocities) with method {method}, dt = {dt:g}")

    striker_v = None
    if record_striker:
        striker_v, traces = traces[:, 0].copy(), np.ascontiguousarray(traces[:, 1:])
    result = SimulationResult(
        scene=scene, t=np.arange(n_samples) * ds, traces=apply_sensor(traces, scene.sensor),
        sensors=tuple(scene.sensor.grains),
        method=method, dt=dt, n_steps=n_steps, grain_steps=int(istate[C.IS_GRAIN_STEPS]),
        force_evaluations=int(istate[C.IS_GRAIN_STEPS]) * int(C.EVALS_PER_STEP[code]),
        max_window=max_window, wall_time=wall, model=model, compile_seconds=compile_seconds,
        warnings=regime_warnings(scene, model, method), dt_limit=dt_limit, striker_v=striker_v)
    if leading_peaks:
        peak_v, peak_t = _refine_peaks(peak_v[top:], peak_t[top:], peak_aux[:, top:], dt)
        reached = peak_v > 0
        result.leading_peak = np.where(reached, peak_v, np.nan)
        result.leading_peak_time = np.where(reached, peak_t, np.nan)
    if snapshots is not None:
        k_done = int(istate[C.IS_NEXT_SNAP])
        result.snapshot_times = np.arange(k_done) * snap_stride * dt
        result.snapshot_u = snaps_u[:k_done, top:]
        result.snapshot_v = snaps_v[:k_done, top:]
        if striker is not None:
            result.snapshot_striker = np.stack((snaps_u[:k_done, 1], snaps_v[:k_done, 1]), axis=1)
    return result


def _f64(a: np.ndarray) -> np.ndarray:
    """``a`` as a writeable C-contiguous float64 array (the kernel's signature), copied only if it is not."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    return a if a.flags.writeable else a.copy()


def kernels_ready() -> bool | None:
    """Whether the next :func:`simulate` in this process finds its kernel compiled (in memory or in numba's
    disk cache) — False: the first call compiles it (about 10 s, once per environment); None: unknown.

    Imports numba (a simulation needs it anyway) but loads and compiles nothing.
    """
    from . import _kernels as K

    return K.cache_is_warm()


def _refine_peaks(peak_v, peak_t, aux, dt):
    """Sub-step leading peaks: a parabola through the step-end samples before, at and after each maximum."""
    off, value = parabolic_vertex(aux[1], peak_v, aux[2], maxima_only=True)
    return value, peak_t + off * dt


def pristine_twin(result: SimulationResult, *, until: float | None = None, surface_only: bool = False,
                  progress: Callable[[int, int], None] | None = None) -> SimulationResult:
    """Simulate ``result``'s scene without impurities, with the same method, step and duration.

    The difference of the two surface signals is the echo; using the same step makes it exact to the
    integrator's error *difference*, far below either run's own error.

    Parameters
    ----------
    result : SimulationResult
    until : float, optional
        Stop at this time instead (time units; e.g. the end of the echo search window): the light cone then
        integrates only the grains that can still reach the surface by then.
    surface_only : bool
        Record grain 1 only (the echo's sensor), not ``result``'s other sensors, so deep sensors do not
        widen the light cone.
    progress : callable or None
        As for :func:`simulate`.
    """
    sc = result.scene
    duration = resolve_duration(sc, result.model)
    if until is not None:
        duration = min(duration, float(until))
    sensor = {"duration": duration}
    if surface_only:
        sensor["grains"] = (1,)
    twin = sc.pristine().with_(solver={"method": result.method, "dt": result.dt}, sensor=sensor)
    return simulate(twin, progress=progress)
