"""The forward model: integrate a scene and record what its sensors see.

:func:`simulate` validates, allocates and hands plain arrays to the numba kernel in
:mod:`minefinder._kernels`; it integrates only what the scene calls for:

* **active window** — grains the disturbance has not reached are exactly at rest (the kernel integrates
  displacements from equilibrium, so their force is exactly zero) and are skipped: bit-identical signals;
* **light cone** — when only sensors above depth D are recorded up to time T, grains whose signals cannot
  reach a sensor by T (bounded by a time of flight with a 25 % faster speed, impulse load included, and a
  margin of 24 grains) are frozen; the surface signal agrees with the full chain to round-off;
* ``duration = "auto"`` stops once the deepest impurity's echo (or the wall's) has been recorded.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import _kernels as K
from .. import equilibrium as eq
from ..errors import SceneError
from ..scene import Scene

#: Stability limit ``ω_max·dt`` of each integrator on a harmonic oscillator (see tests/test_integrators.py).
STABILITY_LIMIT = {"verlet": 2.0, "gear3": 1.41, "srkn4": 5.03}
#: ``dt = "auto"`` uses this fraction of the stability limit, chosen from the accuracy-cost frontier
#: (benchmarks/results): srkn4 at 0.3 keeps the echo error below 5e-6·vᵢ while no contact opens; verlet at
#: 0.02 matches the classic dt = 2e-4 of a reference run; gear3 at 0.1 is the paper's dt ~ 1e-3.
AUTO_SAFETY = {"verlet": 0.02, "gear3": 0.1, "srkn4": 0.3}
#: Where the impulse opens contacts at the top (its peak force over the static load on the top contact
#: above this ratio), the Hertz force is only C¹ there and srkn4's order drops: use this safety instead.
AUTO_SAFETY_OPENING = {"verlet": 0.02, "gear3": 0.1, "srkn4": 0.15}
OPENING_FORCE_RATIO = 15.0
#: ``dt = "auto"`` also resolves the impulse's first collision: ω_imp·dt <= this, with ω_imp the frequency
#: of the top contact under its static load plus the impulse's peak force (binds for light top grains).
IMPULSE_RESOLUTION = 0.5
AUTO_METHOD = "srkn4"
_METHOD_CODE = {"verlet": K.METHOD_VERLET, "gear3": K.METHOD_GEAR, "srkn4": K.METHOD_SRKN}
_EXPONENT_MODES = {1.5: 0, 2.0: 1, 2.5: 2, 3.0: 3, 1.0: 4}

#: Width of the at-rest guard band and growth step of the active window (grains).
WINDOW_GUARD = 16
WINDOW_CHUNK = 64
#: Light-cone safety: signal speeds up to this factor above the loaded sound speed, plus a grain margin.
CONE_SPEED_FACTOR = 1.25
CONE_MARGIN_GRAINS = 24
#: ``duration = "auto"``: linear round-trip time times this factor, plus a tail for the echo, in units of the
#: chain's characteristic time τ = √(L/g) (72.5 τ is 3 time units on the paper's chain).
AUTO_DURATION_FACTOR = 1.02
AUTO_DURATION_TAIL = 72.5


@dataclass(frozen=True)
class ChainModel:
    """Arrays of a scene's chain in the kernel's layout (0-based, program units)."""

    masses: np.ndarray          # (N,)
    force_coefficient: np.ndarray  # (N,) c = n·a per contact (0 for a free bottom's last contact)
    loads: np.ndarray           # (N,) static contact loads
    overlaps: np.ndarray        # (N,) static overlaps δ0
    static_force: np.ndarray    # (N,) F(δ0) by the kernel's own expression
    stiffness: np.ndarray       # (N,) linear stiffness at the static load
    mode: int
    p: float

    @classmethod
    def from_scene(cls, scene: Scene) -> "ChainModel":
        ch = scene.chain
        n = ch.exponent
        p = n - 1.0
        masses = scene.masses()
        coef = n * scene.contact_coefficients()
        loads = eq.contact_loads(masses, ch.gravity, ch.top_load)
        overlaps = eq.static_overlaps(loads, coef, p)
        stiffness = eq.contact_stiffness(loads, coef, p)
        if ch.bottom == "free":
            coef[-1] = 0.0
            overlaps[-1] = 0.0
        mode = _EXPONENT_MODES.get(p, 5)
        static_force = K.static_forces(overlaps, coef, mode, p)
        return cls(masses, coef, loads, overlaps, static_force, stiffness, mode, p)

    def max_frequency(self, scene: Scene) -> float:
        """Bound on the highest frequency, with the impulse's dynamic force added to every contact."""
        ch = scene.chain
        a = scene.contact_coefficients()
        f_imp = eq.impulse_force(scene.impulse.velocity, ch.mass, float(a.max()), ch.exponent)
        k = eq.contact_stiffness(self.loads + f_imp, ch.exponent * a, self.p)
        return eq.max_frequency(k, self.masses, bottom_wall=ch.bottom == "wall")

    def travel_time(self) -> np.ndarray:
        """Linear time of flight from grain 1 to each grain at the static load, shape (N,)."""
        return eq.travel_time(self.stiffness, self.masses)

    def round_trip_time(self) -> float:
        """Linear time of flight from grain 1 to the last grain and back."""
        return 2.0 * float(self.travel_time()[-1])


def resolve_solver(scene: Scene, model: ChainModel | None = None) -> tuple[str, float, float]:
    """Method name, time step and stability-limit step of a scene (``auto`` resolved).

    Raises :class:`SceneError` if an explicit ``dt`` exceeds the method's stability limit.
    """
    model = model or ChainModel.from_scene(scene)
    method = AUTO_METHOD if scene.solver.method == "auto" else scene.solver.method
    omega = model.max_frequency(scene)
    dt_limit = STABILITY_LIMIT[method] / omega
    if scene.solver.dt == "auto":
        dt = (AUTO_SAFETY_OPENING if contacts_open(scene, model) else AUTO_SAFETY)[method] * dt_limit
        if method == "srkn4":
            dt = min(dt, IMPULSE_RESOLUTION / impulse_frequency(scene, model))
        ds = scene.sensor.sample_interval
        # Below the sample interval, make it commensurate so samples fall on step ends; above it, samples
        # are interpolated (cubic Hermite, 4th order) and rounding the step down would only cost time.
        if dt < ds:
            dt = ds / math.ceil(ds / dt)
    else:
        dt = float(scene.solver.dt)
        if dt > dt_limit:
            raise SceneError(f"solver.dt = {dt:g} exceeds the stability limit {dt_limit:.4g} of method "
                             f"{method} for this scene")
    return method, dt, dt_limit


def contacts_open(scene: Scene, model: ChainModel) -> bool:
    """Whether the impulse is strong enough to open the top contacts (force ratio above the threshold).

    The measured threshold lies between 12.3 (no contact opened) and 22.8 (the top contact opened).
    """
    ch = scene.chain
    f_imp = eq.impulse_force(scene.impulse.velocity, float(model.masses[0]), float(scene.contact_coefficients()[0]),
                             ch.exponent)
    static = float(model.loads[0])
    return static <= 0 or f_imp / static > OPENING_FORCE_RATIO


def impulse_frequency(scene: Scene, model: ChainModel) -> float:
    """Angular frequency of the top contact under its static load plus the impulse's peak force."""
    ch = scene.chain
    a0 = float(scene.contact_coefficients()[0])
    f = float(model.loads[0]) + eq.impulse_force(scene.impulse.velocity, float(model.masses[0]), a0, ch.exponent)
    k = float(eq.contact_stiffness(np.array([f]), ch.exponent * a0, model.p)[0])
    inv_m = 1.0 / model.masses[0] + (1.0 / model.masses[1] if ch.grains > 1 else 0.0)
    return math.sqrt(k * inv_m)


def resolve_duration(scene: Scene, model: ChainModel | None = None) -> float:
    """The recording duration; ``"auto"``: until the deepest impurity's (or the wall's) echo is in."""
    if scene.sensor.duration != "auto":
        return float(scene.sensor.duration)
    model = model or ChainModel.from_scene(scene)
    tt = model.travel_time()
    tail = AUTO_DURATION_TAIL * characteristic_time(scene)
    wall = 2.0 * tt[-1] * AUTO_DURATION_FACTOR + tail
    if not scene.impurities:
        return float(wall) if scene.chain.bottom == "wall" else float(2.0 * tt[-1] + tail)
    deepest = max(imp.depth for imp in scene.impurities)
    echo = 2.0 * tt[deepest - 1] * AUTO_DURATION_FACTOR + tail
    return float(min(echo, wall))


def characteristic_time(scene: Scene) -> float:
    """τ = √(m·L/F) with L = (F/(n·a))^(1/(n-1)) and F = m·g (or the top load without gravity)."""
    ch = scene.chain
    force = ch.mass * ch.gravity if ch.gravity > 0 else ch.top_load
    length = (force / (ch.exponent * ch.contact_coefficient)) ** (1.0 / (ch.exponent - 1.0))
    return math.sqrt(ch.mass * length / force)


@dataclass
class SimulationResult:
    """What a simulation recorded.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Sample times (program time units), ``t[j] = j * sample_interval``.
    traces : ndarray, shape (M, S)
        Velocities (positive upward) of the sensor grains at ``t``.
    sensors : tuple of int
        1-based sensor grains, in the column order of ``traces``.
    leading_peak, leading_peak_time : ndarray, shape (N,) or None
        Per grain, the first-pass leading peak of the downward velocity (positive) and its time;
        NaN where the pulse never arrived (only with ``leading_peaks=True``).
    snapshot_times : ndarray, shape (K,) or None
    snapshot_u, snapshot_v : ndarray, shape (K, N) or None
        Displacements and velocities of all grains at ``snapshot_times``.
    method, dt : str, float
    n_steps, grain_steps, force_evaluations : int
        Steps, grain-steps (grains integrated, summed over steps) and grain force evaluations.
    max_window : int
        Deepest grain ever integrated.
    wall_time : float
        Seconds spent in the kernel.
    """

    scene: Scene
    t: np.ndarray
    traces: np.ndarray
    sensors: tuple
    method: str
    dt: float
    n_steps: int
    grain_steps: int
    force_evaluations: int
    max_window: int
    wall_time: float
    leading_peak: np.ndarray | None = None
    leading_peak_time: np.ndarray | None = None
    snapshot_times: np.ndarray | None = None
    snapshot_u: np.ndarray | None = None
    snapshot_v: np.ndarray | None = None
    model: ChainModel | None = field(default=None, repr=False)

    @property
    def v(self) -> np.ndarray:
        """Top-grain velocity (grain 1), shape (M,)."""
        return self.trace(1)

    def trace(self, grain: int) -> np.ndarray:
        """Velocity of 1-based ``grain`` (must be a sensor), shape (M,)."""
        try:
            return self.traces[:, self.sensors.index(grain)]
        except ValueError:
            raise SceneError(f"grain {grain} was not recorded (sensors: {list(self.sensors)})") from None

    def energy(self) -> np.ndarray:
        """Total energy above the static state at each snapshot, shape (K,); needs snapshots."""
        if self.snapshot_u is None:
            raise SceneError("energy needs snapshots: simulate(..., snapshots=interval)")
        return np.array([chain_energy(self.scene, self.model, u, v)
                         for u, v in zip(self.snapshot_u, self.snapshot_v)])


def chain_energy(scene: Scene, model: ChainModel, u: np.ndarray, v: np.ndarray) -> float:
    """Kinetic + contact + gravitational (+ top-load) energy relative to the static state.

    The potential terms are summed per contact as ``V(δ0+e) - V(δ0) - F0·e`` (the linear terms are the work
    of gravity and top load, by the static balance), evaluated with a series for small strains so the
    energy of a 1e-8 impulse is not lost to cancellation.
    """
    ch = scene.chain
    n = ch.exponent
    a = scene.contact_coefficients()
    u = np.asarray(u, dtype=float)[: ch.grains]
    below = np.concatenate((u[1:], [0.0]))
    e = below - u                       # overlap change of each contact
    d0 = model.overlaps
    active = model.force_coefficient > 0
    pot = np.zeros_like(e)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(d0 > 0, e / np.where(d0 > 0, d0, 1.0), 0.0)
    small = (np.abs(x) < 1e-2) & (d0 > 0) & active
    # Σ_{m>=2} C(n, m) x^m, C(n, m) = n (n-1) ... (n-m+1) / m!
    coef = n * (n - 1.0) / 2.0
    series = np.zeros_like(x)
    xm = x * x
    for m in range(2, 10):
        series += coef * xm
        coef *= (n - m) / (m + 1.0)
        xm = xm * x
    pot[small] = a[small] * d0[small] ** n * series[small]
    big = ~small & active
    d = np.maximum(d0[big] + e[big], 0.0)
    pot[big] = a[big] * (d**n - d0[big] ** n) - model.static_force[big] * e[big]
    kin = 0.5 * model.masses * np.asarray(v, dtype=float)[: ch.grains] ** 2
    return float(kin.sum() + pot.sum())


def simulate(scene: Scene, *, leading_peaks: bool = False, snapshots: float | None = None,
             active_window: bool = True, light_cone: bool = True,
             progress: Callable[[int, int], None] | None = None) -> SimulationResult:
    """Integrate ``scene`` from static equilibrium with grain 1 moving down at the impulse velocity.

    Parameters
    ----------
    scene : Scene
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
    model = ChainModel.from_scene(scene)
    method, dt, _ = resolve_solver(scene, model)
    duration = resolve_duration(scene, model)
    ch = scene.chain
    n = ch.grains
    n_steps = max(1, math.ceil(duration / dt - 1e-9))
    ds = scene.sensor.sample_interval
    n_samples = int(math.floor(duration / ds + 1e-9)) + 1

    u = np.zeros(n + 1)
    v = np.zeros(n + 1)
    v[0] = -scene.impulse.velocity
    g2 = np.zeros(n + 1)
    g3 = np.zeros(n + 1)
    invm = 1.0 / model.masses
    df = np.zeros(n)
    if method == "gear3":
        # Gear carries the third derivative: start it at its true value (the impulse strains the top
        # contact at rate v_i), or the start-up error lowers the method's order.
        k_top = model.stiffness[0]
        jerk0 = k_top * scene.impulse.velocity * invm[0]
        g3[0] = dt**3 / 6.0 * jerk0
        if n > 1:
            g3[1] = -dt**3 / 6.0 * jerk0 * model.masses[0] * invm[1]
    gamma = ch.damping
    if gamma > 0:   # the dashpot sees the impulse at t = 0
        df[0] = gamma * (v[1] - v[0])

    sensors = np.array([g - 1 for g in scene.sensor.grains], dtype=np.int64)
    traces = np.zeros((n_samples, sensors.size))
    traces[0] = v[sensors]
    sens_prev = np.zeros((2, sensors.size))

    use_cone = light_cone and not leading_peaks and snapshots is None and np.all(model.stiffness[:-1] > 0)
    cone_time = np.zeros(n)
    if use_cone:
        a = scene.contact_coefficients()
        f_imp = eq.impulse_force(scene.impulse.velocity, ch.mass, float(a.max()), ch.exponent)
        k_fast = eq.contact_stiffness(model.loads + f_imp, ch.exponent * a, model.p)
        tt = eq.travel_time(k_fast, model.masses, speed_factor=CONE_SPEED_FACTOR)
        deepest_sensor = int(sensors.max())
        shifted = np.concatenate((np.zeros(CONE_MARGIN_GRAINS), tt))[:n]
        cone_time = np.maximum(shifted - tt[deepest_sensor], 0.0)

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
    peak_v[0] = scene.impulse.velocity
    peak_aux = np.zeros((3, n))
    peak_aux[:, 0] = np.nan          # grain 1's peak is the impulse itself, at t = 0: nothing to refine

    istate = np.zeros(K.IS_LEN, dtype=np.int64)
    istate[K.IS_WFRONT] = min(WINDOW_CHUNK, n) if active_window else n
    istate[K.IS_WCONE] = n
    istate[K.IS_NEXT_SAMPLE] = 1
    istate[K.IS_NEXT_SNAP] = 1 if snapshots is not None else 0
    code = _METHOD_CODE[method]

    args = (u, v, g2, g3, df, invm, model.overlaps, model.force_coefficient, model.static_force, model.mode,
            model.p, gamma, dt, n_steps)
    tail = (n, WINDOW_GUARD, WINDOW_CHUNK, cone_time, duration if use_cone else np.inf, sensors, ds, traces,
            sens_prev, snap_stride, snaps_u, snaps_v, leading_peaks, peak_v, peak_t, peak_locked, peak_aux, istate)
    max_window = 0
    t_start = time.perf_counter()
    chunk = n_steps if not progress else max(1, n_steps // 200)
    while istate[K.IS_STEP] < n_steps:
        K.advance(code, *args, chunk, *tail)
        max_window = max(max_window, int(min(istate[K.IS_WFRONT], n)))
        if progress:
            progress(int(istate[K.IS_STEP]), n_steps)
    wall = time.perf_counter() - t_start
    if not np.all(np.isfinite(traces)):
        raise SceneError(f"the simulation diverged (non-finite velocities) with method {method}, dt = {dt:g}")

    result = SimulationResult(
        scene=scene, t=np.arange(n_samples) * ds, traces=traces, sensors=tuple(scene.sensor.grains),
        method=method, dt=dt, n_steps=n_steps, grain_steps=int(istate[K.IS_GRAIN_STEPS]),
        force_evaluations=int(istate[K.IS_GRAIN_STEPS]) * int(K.EVALS_PER_STEP[code]),
        max_window=max_window, wall_time=wall, model=model)
    if leading_peaks:
        peak_v, peak_t = _refine_peaks(peak_v, peak_t, peak_aux, dt)
        reached = peak_v > 0
        result.leading_peak = np.where(reached, peak_v, np.nan)
        result.leading_peak_time = np.where(reached, peak_t, np.nan)
    if snapshots is not None:
        k_done = int(istate[K.IS_NEXT_SNAP])
        result.snapshot_times = np.arange(k_done) * snap_stride * dt
        result.snapshot_u = snaps_u[:k_done]
        result.snapshot_v = snaps_v[:k_done]
    return result


def _refine_peaks(peak_v, peak_t, aux, dt):
    """Sub-step leading peaks: a parabola through the step-end samples before, at and after each maximum."""
    pre, post = aux[1], aux[2]
    den = pre - 2.0 * peak_v + post
    ok = np.isfinite(pre) & np.isfinite(post) & (den < 0)
    off = np.zeros_like(peak_v)
    off[ok] = np.clip(0.5 * (pre[ok] - post[ok]) / den[ok], -1.0, 1.0)
    value = np.where(ok, peak_v - 0.25 * (pre - post) * off, peak_v)
    return value, np.where(ok, peak_t + off * dt, peak_t)


def pristine_twin(result: SimulationResult, *, progress: Callable[[int, int], None] | None = None
                  ) -> SimulationResult:
    """Simulate ``result``'s scene without impurities, with the same method, step and duration.

    The difference of the two surface signals is the echo; using the same step makes it exact to the
    integrator's error *difference*, far below either run's own error.
    """
    sc = result.scene
    duration = resolve_duration(sc, result.model)
    twin = sc.pristine().with_(solver={"method": result.method, "dt": result.dt},
                               sensor={"duration": duration})
    return simulate(twin, progress=progress)
