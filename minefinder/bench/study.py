"""What accuracy costs: measurements behind ``minefinder bench accuracy-cost``.

Every measurement is a function returning plain rows (dicts with the columns of :data:`COLUMNS`), so the CLI,
the committed results under ``benchmarks/`` and the tests all run the same code. Sections:

* ``forward`` — every integrator over time steps from its stability limit down by factors of 2 on the paper's
  chain with an impurity: echo-waveform error, arrival-time error, worst energy error, compute seconds, and the
  measured order of convergence, once where the contacts stay closed and once where the top contacts open;
* ``shortcuts`` — active window and light cone on and off: grain-steps, seconds, and the signal's difference
  from the full chain;
* ``scaling`` — compute against chain length N and against impurity depth, with and without shortcuts;
* ``drift`` — the energy drift of Gear's predictor-corrector over a long run, beside Verlet and srkn4;
* ``kernel`` — nanoseconds per grain force evaluation against a sqrt-throughput loop measured in the same run;
* ``downstream`` — depth error of ``estimate`` on fresh synthetic cases with tables calibrated by cheaper
  solver settings or on sparser grids, against the calibration's seconds (:func:`downstream_rows`), and the
  cheapest setting within :data:`DOWNSTREAM_TOLERANCE` grain of the best table (:func:`downstream_summary`).

Definitions used throughout (program units, velocity positive upward):

* **echo** — surface signal minus the signal of the same chain without impurities, integrated with the same
  method, step, duration and shortcuts. Both runs share most of the integrator's error, so the echo error is the
  error of what calibration and inversion actually use, not of the raw signal.
* **echo_error** — ``max_t |echo(t) - echo_ref(t)| / v_i`` over the record up to just before the wall's echo
  reaches the top (:func:`echo_window_end`; for the impurity at 500 in the paper's chain that is the whole
  record), ``echo_ref`` from srkn4 at a small step (its own error, estimated against twice its step, is the
  ``reference floor``). ``record_echo_error`` is the same over the whole record, wall echo included.
* **peak_error** — relative error of the echo's leading-peak velocity (what the depth tables are built on).
* **arrival_error** — ``|t_peak - t_peak,ref|`` of the echo's leading peak from
  :func:`minefinder.echo.first_echo` (sub-sample, parabolic); ``onset_error`` the same for the onset, which
  is quantised to the 0.002 sample interval and so mostly 0.
* **energy_error** — ``max_t |E(t) - E(0)| / (m_1 v_i^2 / 2)`` from full-chain snapshots every ~0.5 time units.
* **seconds** — CPU seconds of the thread running the signal's ``simulate`` call (setup included; best of
  several repeats, after a JIT warm-up; CPU rather than wall time because these machines are shared); an echo
  costs about twice that (its pristine twin). Machines are noisy, so every section also gives ``seconds_ratio``
  against a baseline measured in the same run (named in ``ratio_baseline``).
* **grain_steps** — grains integrated summed over steps; one srkn4 grain-step is 6 force evaluations.
"""

from __future__ import annotations

import math
import os
import platform
import time
from dataclasses import dataclass

import numpy as np

from ..scene import Scene, paper_scene

#: CSV columns, in order.
COLUMNS = (
    "section", "label", "method", "dt", "dt_fraction", "order", "grains", "depth", "velocity", "shortcuts",
    "duration", "impulse_load_ratio", "contacts_opened", "echo_error", "record_echo_error", "peak_error",
    "arrival_error",
    "onset_error", "energy_error", "drift_per_step",
    "drift_per_time", "seconds", "seconds_ratio", "ratio_baseline", "grain_steps", "grain_steps_ratio",
    "force_evaluations", "ns_per_grain_step", "ns_per_force_eval", "signal_diff", "frontier",
    "table_setting", "table_grid", "runs", "calibration_seconds", "depth_error_median", "depth_error_max",
    "depth_error_vs_best", "good", "note",
)

#: The echo error the issue asks srkn4 to reach (relative to the impulse velocity).
TARGET_ECHO_ERROR = 1e-5
#: The recommended default must meet the target by this factor in every tested regime.
RECOMMEND_MARGIN = 2.0
#: Step fractions of the stability limit a default may be rounded down to.
NICE_FRACTIONS = (0.05, 0.1, 0.125, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5)
METHODS = ("verlet", "gear3", "srkn4")

#: Sizes of a run. ``tiny`` is for the smoke test, ``quick`` must finish in < 2 min on 2 cores, ``full``
#: in < 30 min. ``halvings[v][method]`` is how many times the step is halved below the stability limit.
PROFILES = {
    "tiny": dict(
        grains=200, depth=60, velocities=(0.05, 1.0),
        halvings={0.05: {"verlet": 3, "gear3": 2, "srkn4": 2}, 1.0: {"verlet": 1, "gear3": 1, "srkn4": 1}},
        ref_dt=1e-3, repeats=1, energy_interval=0.5,
        candidate_velocities=(0.05, 1.0), candidate_depths=(60,), candidate_fractions=(0.15, 0.25),
        shortcut_cases=((2000, 300),), scaling_grains=(500, 2000), scaling_depth_grains=2000,
        scaling_depths=(100, 300), scaling_errors=False,
        drift_steps=20000, drift_dts=(1e-3,), kernel_grains=300, kernel_duration=2.0, kernel_repeats=1,
    ),
    "quick": dict(
        grains=1000, depth=500, velocities=(0.05, 1.0),
        halvings={0.05: {"verlet": 8, "gear3": 6, "srkn4": 5}, 1.0: {"verlet": 6, "gear3": 5, "srkn4": 5}},
        ref_dt=2.5e-4, repeats=2, energy_interval=0.5,
        candidate_velocities=(0.05, 0.3, 1.0), candidate_depths=(200, 500),
        candidate_fractions=(0.1, 0.125, 0.15, 0.2, 0.25, 0.3),
        shortcut_cases=((10000, 1000),), scaling_grains=(1000, 3000, 10000), scaling_depth_grains=10000,
        scaling_depths=(200, 500, 1000, 2000), scaling_errors=False,
        drift_steps=200_000, drift_dts=(1e-3, 2e-3), kernel_grains=1000, kernel_duration=10.0,
        kernel_repeats=3,
    ),
    "full": dict(
        grains=1000, depth=500, velocities=(0.05, 0.5, 1.0),
        halvings={0.05: {"verlet": 9, "gear3": 7, "srkn4": 6}, 0.5: {"verlet": 8, "gear3": 6, "srkn4": 6},
                  1.0: {"verlet": 8, "gear3": 6, "srkn4": 6}},
        ref_dt=1.25e-4, repeats=5, energy_interval=0.5,
        candidate_velocities=(0.01, 0.05, 0.1, 0.3, 0.5, 0.7, 1.0), candidate_depths=(200, 500, 900),
        candidate_fractions=(0.1, 0.125, 0.15, 0.2, 0.25, 0.3, 0.4),
        shortcut_cases=((1000, 500), (10000, 1000)), scaling_grains=(1000, 3000, 10000),
        scaling_depth_grains=10000, scaling_depths=(200, 500, 1000, 2000), scaling_errors=True,
        drift_steps=2_000_000, drift_dts=(5e-4, 1e-3, 2e-3), kernel_grains=1000, kernel_duration=20.0,
        kernel_repeats=5,
    ),
}

#: Impulses whose dynamic force exceeds the top contact's static load by more than this count as "strong": the
#: top grain rebounds and the first contacts open and re-close (none opened up to 12.3 = vᵢ 0.3 on the paper's
#: chain, the top one from 22.8 = vᵢ 0.5). There the error no longer falls smoothly with dt (it depends on where
#: in a step a contact re-closes), so the strong default is held to the target without the margin.
STRONG_IMPULSE_RATIO = 15.0


# -- machine and warm-up ------------------------------------------------------------------------------

def machine_info() -> dict:
    """CPU model, cores and library versions of this machine (for the results' README)."""
    import numba

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {
        "cpu": cpu, "logical_cores": os.cpu_count(), "usable_cores": usable,
        "python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__,
        "platform": platform.platform(),
    }


def warm_up() -> float:
    """Compile (or load from the disk cache) every kernel before anything is timed; returns the seconds."""
    from ..forward import simulate

    t0 = time.perf_counter()
    sc = paper_scene(depth=5, velocity=0.05, grains=20).with_(sensor={"duration": 0.5})
    for method in METHODS:
        simulate(sc.with_(solver={"method": method}))
        simulate(sc.with_(solver={"method": method}), snapshots=0.1, active_window=False, light_cone=False)
    sqrt_floor_ns(n=16, repeats=1, sweeps=2)
    return time.perf_counter() - t0


# -- one echo measurement --------------------------------------------------------------------------------

def cpu_timed(fn, *args, **kwargs):
    """``(seconds, fn(*args, **kwargs))`` with the seconds the CPU time of this thread.

    The numba kernels run in the calling thread, so this is their compute time; unlike wall-clock time it
    does not count the time-slices other processes take on a shared machine.
    """
    t0 = time.thread_time()
    out = fn(*args, **kwargs)
    return time.thread_time() - t0, out


@dataclass
class EchoRun:
    """A signal run and its pristine twin at the same solver setting."""

    result: object          # SimulationResult of the impurity scene (the fastest repeat)
    pristine: object        # SimulationResult of its twin
    echo: np.ndarray        # result.v - pristine.v
    seconds: float          # best CPU seconds of the signal run's simulate call

    @property
    def features(self) -> dict | None:
        from ..echo import first_echo

        return first_echo(self.result.t, self.result.v, self.pristine.v, bottom_onset=_bottom_onset(self.result))


def echo_run(scene: Scene, method: str = "auto", dt="auto", *, active_window=True, light_cone=True,
             repeats=1) -> EchoRun:
    """Simulate ``scene`` (best of ``repeats``) and its pristine twin with the same method, step and shortcuts.

    Parameters
    ----------
    scene : Scene
    method, dt : str, float or "auto"
    active_window, light_cone : bool
    repeats : int
        The signal run is repeated and the fastest kept (the signal itself is deterministic).

    Returns
    -------
    EchoRun
    """
    from ..forward import resolve_duration, simulate

    s = scene.with_(solver={"method": method, "dt": dt})
    best, best_s = None, math.inf
    for _ in range(max(1, repeats)):
        sec, r = cpu_timed(simulate, s, active_window=active_window, light_cone=light_cone)
        if sec < best_s:
            best, best_s = r, sec
    # The twin lacks the impurity, which changes "auto" step and duration: pin both to the signal's.
    twin = s.pristine().with_(solver={"method": best.method, "dt": best.dt},
                              sensor={"duration": float(resolve_duration(s, best.model))})
    p = simulate(twin, active_window=active_window, light_cone=light_cone)
    return EchoRun(result=best, pristine=p, echo=best.v - p.v, seconds=best_s)


def energy_error(scene: Scene, method: str, dt, interval: float = 0.5) -> float:
    """Worst ``|E(t) - E(0)|`` over the run relative to the impulse energy ``m_1 v_i^2 / 2``.

    Full chain, shortcuts off: the energy is a sum over every grain's state.
    """
    from ..forward import simulate

    r = simulate(scene.with_(solver={"method": method, "dt": dt}), snapshots=interval, active_window=False,
                 light_cone=False)
    e = r.energy()
    e_imp = 0.5 * scene.masses()[0] * scene.impulse.velocity ** 2
    return float(np.max(np.abs(e - e[0])) / e_imp)


def _row(**kw) -> dict:
    row = {c: "" for c in COLUMNS}
    row.update(kw)
    return row


def echo_window_end(result) -> float:
    """End of the interpretable record: just before the wall's echo reaches the top (inf without a wall).

    Same window as :func:`minefinder.echo.first_echo`. After the wall's echo the top contacts are hit
    again, open and re-close hard, and the signal there depends erratically on the step (it differs between
    converged references by orders of magnitude more than before it); nothing downstream uses it.
    """
    from ..echo import search_end

    return search_end(math.inf, _bottom_onset(result))


def _bottom_onset(result) -> float | None:
    """Predicted onset of the wall's echo in ``result`` (None for a free bottom)."""
    from ..echo import predicted_bottom_onset

    if result.scene.chain.bottom != "wall":
        return None
    return predicted_bottom_onset(result.model.round_trip_time())


def _compare(run: EchoRun, ref: EchoRun, vi: float) -> dict:
    """Echo, leading-peak and arrival errors of ``run`` against ``ref``."""
    m = min(run.echo.size, ref.echo.size)
    diff = np.abs(run.echo[:m] - ref.echo[:m]) / vi
    inside = ref.result.t[:m] <= echo_window_end(ref.result)
    out = {"echo_error": float(np.max(diff[inside])), "record_echo_error": float(np.max(diff))}
    f, fr = run.features, ref.features
    if f and fr:
        out["arrival_error"] = abs(f["peak_time"] - fr["peak_time"])
        out["onset_error"] = abs(f["onset_time"] - fr["onset_time"])
        out["peak_error"] = abs(f["peak_velocity"] - fr["peak_velocity"]) / abs(fr["peak_velocity"])
    else:
        out["arrival_error"] = out["onset_error"] = out["peak_error"] = math.nan
    return out


def _cost(run: EchoRun) -> dict:
    r = run.result
    return {"seconds": run.seconds, "grain_steps": r.grain_steps, "force_evaluations": r.force_evaluations,
            "ns_per_grain_step": 1e9 * run.seconds / max(r.grain_steps, 1),
            "ns_per_force_eval": 1e9 * run.seconds / max(r.force_evaluations, 1)}


# -- forward accuracy ---------------------------------------------------------------------------------

class References:
    """Converged reference echoes (srkn4 at a small step), computed once per scene and shared by sections."""

    def __init__(self, dt_ref: float, log=None):
        self.dt_ref = dt_ref
        self.log = log
        self._cache = {}

    def get(self, scene: Scene) -> tuple[EchoRun, float]:
        """The reference echo of ``scene`` and its own error (against twice its step, relative to v_i)."""
        key = scene.to_toml()
        if key not in self._cache:
            _log(self.log, f"reference: srkn4 dt = {self.dt_ref:g}, v_i = {scene.impulse.velocity:g}, "
                           f"impurity at {scene.impurities[0].depth}")
            self._cache[key] = reference(scene, self.dt_ref)
        return self._cache[key]


def reference(scene: Scene, dt_ref: float) -> tuple[EchoRun, float]:
    """Converged reference echo (srkn4 at ``dt_ref``) and its own error, estimated against ``2·dt_ref``."""
    ref = echo_run(scene, "srkn4", dt_ref)
    coarse = echo_run(scene, "srkn4", 2.0 * dt_ref)
    floor = _compare(coarse, ref, scene.impulse.velocity)["echo_error"]
    return ref, floor


def _measure(base: Scene, ref: EchoRun, method, dt, *, repeats, energy_interval=None, **row) -> dict:
    """One configuration's row: echo/arrival errors against ``ref``, cost, and (optionally) energy error."""
    vi = base.impulse.velocity
    row = _row(method=method, dt=dt, grains=base.chain.grains, depth=base.impurities[0].depth, velocity=vi,
               shortcuts="window+cone", **row)
    try:
        run = echo_run(base, method, dt, repeats=repeats)
        row.update(dt=run.result.dt, duration=float(run.result.t[-1]), **_compare(run, ref, vi), **_cost(run))
        if energy_interval:
            row["energy_error"] = energy_error(base, method, dt, energy_interval)
    except Exception as exc:   # divergence near the limit is a result, not a crash
        row.update(echo_error=math.inf, note=f"failed: {str(exc).splitlines()[0]}")
    return row


def forward_rows(profile: dict, refs: References, log=None) -> tuple[list[dict], dict]:
    """Every integrator from its stability limit down by factors of 2, for each impulse velocity.

    Returns
    -------
    rows : list of dict
    info : dict
        ``reference_floor[v]``, ``orders[(method, v)]`` (fitted slope and local slopes), ``contacts_open[v]``.
    """
    from ..forward import AUTO_METHOD, AUTO_SAFETY, resolve_solver

    rows, info = [], {"reference_floor": {}, "orders": {}, "contacts_open": {}}
    for vi in profile["velocities"]:
        base = paper_scene(depth=profile["depth"], velocity=vi, grains=profile["grains"])
        ref, floor = refs.get(base)
        info["reference_floor"][vi] = floor
        opened = info["contacts_open"][vi] = opened_contacts(base)
        common = dict(section="forward", impulse_load_ratio=impulse_load_ratio(base), contacts_opened=opened,
                      repeats=profile["repeats"], energy_interval=profile["energy_interval"])
        _, _, lim_auto = resolve_solver(base.with_(solver={"method": AUTO_METHOD}))
        auto_row = _measure(base, ref, "auto", "auto",
                            label=f"auto ({AUTO_METHOD} at {AUTO_SAFETY[AUTO_METHOD]:g})", **common)
        auto_row["dt_fraction"] = auto_row["dt"] / lim_auto
        rows.append(auto_row)
        for method in METHODS:
            _, _, lim = resolve_solver(base.with_(solver={"method": method}))
            n_halve = profile["halvings"][vi][method]
            _log(log, f"forward: v_i = {vi}: {method}, {n_halve + 1} steps from the stability limit {lim:.4g}")
            for j in range(n_halve + 1):
                # Just below the limit: the limit itself is a bound, and an explicit dt above it is refused.
                dt = lim * 0.999 / 2 ** j
                rows.append(_measure(base, ref, method, dt, label=f"{method} dt_lim/2^{j}",
                                     dt_fraction=dt / lim, **common))
        this_v = [r for r in rows if r["velocity"] == vi]
        for r in this_v:
            r["seconds_ratio"] = r["seconds"] / auto_row["seconds"] if r["seconds"] != "" else ""
            r["ratio_baseline"] = "auto"
        for method in METHODS:
            fit = convergence_order([r for r in this_v if r["method"] == method], floor)
            info["orders"][(method, vi)] = fit
            for r in this_v:
                if r["method"] == method:
                    r["order"] = fit["order"]
    mark_frontier(rows)
    return rows, info


def candidate_rows(profile: dict, refs: References, method: str = "srkn4", log=None) -> list[dict]:
    """``method`` at the candidate default fractions, over impulse velocities and impurity depths.

    Where contacts open hard the error is erratic in dt (it depends on where in a step a contact re-closes),
    so the default is chosen from this dense grid rather than interpolated along a halving sweep.
    """
    from ..forward import resolve_solver

    rows = []
    for depth in profile["candidate_depths"]:
        for vi in profile["candidate_velocities"]:
            base = paper_scene(depth=depth, velocity=vi, grains=profile["grains"])
            ref, floor = refs.get(base)
            _, _, lim = resolve_solver(base.with_(solver={"method": method}))
            ratio = impulse_load_ratio(base)
            _log(log, f"candidates: {method}, impurity at {depth}, v_i = {vi}")
            for f in profile["candidate_fractions"]:
                rows.append(_measure(base, ref, method, f * lim, repeats=1, section="candidates",
                                     label=f"{method} {f:g}×limit", dt_fraction=f,
                                     impulse_load_ratio=ratio, note=f"reference floor {floor:.2g}"))
    return rows


def opened_contacts(scene: Scene, interval: float = 0.004) -> int:
    """How many contacts open (overlap <= 0) at some snapshot during the scene's record.

    Opening happens at the top, right after the impulse and again when later waves return; snapshots every
    ``interval`` of a srkn4 run at dt = 1e-3 catch contacts that stay open for more than a few steps.
    """
    from ..forward import simulate

    r = simulate(scene.with_(solver={"method": "srkn4", "dt": 1e-3}), snapshots=interval)
    u = r.snapshot_u
    below = np.concatenate((u[:, 1:], np.zeros((u.shape[0], 1))), axis=1)
    overlap = r.model.overlaps + below - u
    return int(np.count_nonzero((overlap <= 0.0).any(axis=0)))


def impulse_load_ratio(scene: Scene) -> float:
    """The impulse's peak dynamic force over the static load of the top contact (how hard the top is hit)."""
    from .. import equilibrium as eq

    ch = scene.chain
    f_imp = eq.impulse_force(scene.impulse.velocity, ch.mass, ch.contact_coefficient, ch.exponent)
    f0 = ch.top_load + ch.gravity * scene.masses()[0]
    return float(f_imp / f0) if f0 > 0 else math.inf


def convergence_order(rows: list[dict], floor: float, *, ceiling: float = 1e-2,
                      floor_factor: float = 10.0) -> dict:
    """Slope of log(echo error) against log(dt) on the asymptotic part of one method's curve.

    Points count when their error lies between ``floor_factor ×`` the reference's own error (below, the
    reference limits what is measured) and ``ceiling`` (above, the step is not yet asymptotic). With fewer
    than two such points the two smallest steps above the floor are used (``asymptotic = False``).

    Returns
    -------
    dict
        ``order`` (least-squares slope; NaN without two usable points), ``points`` used, ``asymptotic`` and
        ``local`` slopes between successive halvings (largest step first).
    """
    pts = sorted(((r["dt"], r["echo_error"]) for r in rows
                  if isinstance(r["echo_error"], float) and math.isfinite(r["echo_error"])
                  and r["echo_error"] > 0), reverse=True)
    local = [math.log(e0 / e1) / math.log(d0 / d1) for (d0, e0), (d1, e1) in zip(pts, pts[1:])]
    above = [(d, e) for d, e in pts if e > floor_factor * floor]
    use = [(d, e) for d, e in above if e < ceiling]
    asymptotic = len(use) >= 2
    if not asymptotic:
        use = above[-2:]
    if len(use) < 2:
        return {"order": math.nan, "points": len(use), "asymptotic": False, "local": local}
    slope = float(np.polyfit(np.log([d for d, _ in use]), np.log([e for _, e in use]), 1)[0])
    return {"order": slope, "points": len(use), "asymptotic": asymptotic, "local": local}


def mark_frontier(rows: list[dict]) -> None:
    """Set ``frontier = 1`` on rows no other row of the same velocity beats in both seconds and echo error."""
    for vi in {r["velocity"] for r in rows}:
        cand = [r for r in rows if r["velocity"] == vi and r["seconds"] != ""
                and math.isfinite(r["echo_error"])]
        for r in cand:
            dominated = any(o is not r and o["seconds"] <= r["seconds"] and o["echo_error"] <= r["echo_error"]
                            and (o["seconds"] < r["seconds"] or o["echo_error"] < r["echo_error"]) for o in cand)
            r["frontier"] = 0 if dominated else 1


def cost_at_error(rows: list[dict], method: str, vi: float, target: float, order: float | None = None) -> dict:
    """Seconds ``method`` needs for an echo error of ``target`` (log-log interpolation of its measured curve).

    Outside the measured range the curve is extended from its nearest point with ``seconds ∝ error**(-1/order)``
    (cost ∝ 1/dt, error ∝ dt**order) and flagged ``extrapolated``.
    """
    pts = sorted((r["echo_error"], r["seconds"], r["dt"]) for r in rows
                 if r["method"] == method and r["velocity"] == vi and r["seconds"] != ""
                 and math.isfinite(r["echo_error"]) and r["echo_error"] > 0)
    for (e0, s0, d0), (e1, s1, d1) in zip(pts, pts[1:]):
        if e0 <= target <= e1:
            w = math.log(target / e0) / math.log(e1 / e0) if e1 > e0 else 0.0
            return {"seconds": math.exp(math.log(s0) + w * math.log(s1 / s0)),
                    "dt": math.exp(math.log(d0) + w * math.log(d1 / d0)), "extrapolated": False}
    if not pts or not order or not math.isfinite(order):
        return {"seconds": math.nan, "dt": math.nan, "extrapolated": True}
    e0, s0, d0 = pts[0] if target < pts[0][0] else pts[-1]
    return {"seconds": s0 * (e0 / target) ** (1.0 / order), "dt": d0 * (target / e0) ** (1.0 / order),
            "extrapolated": True}


def envelope_fraction(rows: list[dict], bound: float) -> tuple[float, float]:
    """Largest fraction whose echo error, and that of every smaller fraction measured, is <= ``bound``.

    Returns the fraction (NaN if even the smallest misses) and the worst error up to it.
    """
    pts = sorted((r["dt_fraction"], r["echo_error"]) for r in rows)
    best, worst = math.nan, 0.0
    for f, e in pts:
        if not e <= bound:
            break
        best, worst = f, max(worst, e)
    return best, worst


def choose_method(forward: list[dict], info: dict) -> dict:
    """The integrator reaching ``TARGET_ECHO_ERROR / RECOMMEND_MARGIN`` in the fewest seconds.

    Judged at the smallest tested impulse (contacts closed: the paper's regime, where every method shows its
    asymptotic order); the seconds at every tested impulse are returned too.
    """
    bound = TARGET_ECHO_ERROR / RECOMMEND_MARGIN
    vels = sorted({r["velocity"] for r in forward})
    costs = {m: {v: cost_at_error(forward, m, v, bound, info["orders"].get((m, v), {}).get("order"))
                 for v in vels} for m in METHODS}
    finite = [m for m in METHODS if math.isfinite(costs[m][vels[0]]["seconds"])]
    method = min(finite, key=lambda m: costs[m][vels[0]]["seconds"], default="srkn4")
    return {"method": method, "bound": bound, "cost_at_bound": costs, "judged_at": vels[0]}


def recommend_default(choice: dict, candidates: list[dict]) -> dict:
    """The default method and step fraction, chosen from the measured frontier.

    Rule:

    1. the method: :func:`choose_method` — the one reaching an echo error of
       ``TARGET_ECHO_ERROR / RECOMMEND_MARGIN`` (the issue's 1e-5·vᵢ with a margin of 2) in the fewest seconds;
    2. the step, for impulses up to ``STRONG_IMPULSE_RATIO`` (dynamic force over the top contact's static
       load): for each tested (impulse, depth) the largest candidate fraction of the stability limit at which
       the echo error — and that of every smaller candidate — stays within ``TARGET_ECHO_ERROR /
       RECOMMEND_MARGIN``; the default is the smallest of these;
    3. the same for the strong impulses, held to ``TARGET_ECHO_ERROR`` (no margin: there the error is erratic
       in dt and a margin is not bought reliably by a smaller step);
    4. both rounded down to a fraction in ``NICE_FRACTIONS``.
    """
    from ..forward import AUTO_METHOD, AUTO_SAFETY, AUTO_SAFETY_OPENING, OPENING_FORCE_RATIO

    bounds = {"normal": choice["bound"], "strong": TARGET_ECHO_ERROR}
    cases = []
    for key in sorted({(r["velocity"], r["depth"]) for r in candidates}):
        sub = [r for r in candidates if (r["velocity"], r["depth"]) == key]
        ratio = sub[0]["impulse_load_ratio"]
        regime = "strong" if ratio > STRONG_IMPULSE_RATIO else "normal"
        frac, worst = envelope_fraction(sub, bounds[regime])
        cases.append({"velocity": key[0], "depth": key[1], "impulse_load_ratio": ratio, "regime": regime,
                      "bound": bounds[regime], "fraction": frac, "worst": worst,
                      "errors": {r["dt_fraction"]: r["echo_error"] for r in sub},
                      "peak_errors": {r["dt_fraction"]: r["peak_error"] for r in sub}})

    def nice(regime):
        # A case no candidate satisfies counts as 0: the smallest nice fraction is returned, not skipped.
        lim = min((c["fraction"] if math.isfinite(c["fraction"]) else 0.0 for c in cases if c["regime"] == regime),
                  default=math.nan)
        if not math.isfinite(lim):
            return math.nan, lim
        return max((f for f in NICE_FRACTIONS if f <= lim + 1e-12), default=NICE_FRACTIONS[0]), lim

    f_normal, lim_normal = nice("normal")
    f_strong, lim_strong = nice("strong")
    method = choice["method"]
    current = AUTO_SAFETY[AUTO_METHOD]
    return {
        "method": method, "fraction": f_normal, "fraction_limit": lim_normal, "bound": bounds["normal"],
        "strong_fraction": f_strong, "strong_fraction_limit": lim_strong, "strong_bound": bounds["strong"],
        "strong_ratio": STRONG_IMPULSE_RATIO, "cases": cases, "cost_at_bound": choice["cost_at_bound"],
        "judged_at": choice["judged_at"],
        "current": {"method": AUTO_METHOD, "fraction": current, "strong_fraction": AUTO_SAFETY_OPENING[AUTO_METHOD],
                    "strong_ratio": OPENING_FORCE_RATIO},
        "speedup_vs_current": f_normal / current if method == AUTO_METHOD else math.nan,
    }


# -- shortcuts ------------------------------------------------------------------------------------------

SHORTCUT_COMBOS = (("none", False, False), ("window", True, False), ("cone", False, True),
                   ("window+cone", True, True))


def shortcut_rows(profile: dict, log=None) -> list[dict]:
    """Active window and light cone on/off on each ``(grains, depth)`` case (srkn4, default step)."""
    rows = []
    for grains, depth in profile["shortcut_cases"]:
        vi = 0.05
        sc = paper_scene(depth=depth, velocity=vi, grains=grains)
        runs = {}
        for name, window, cone in SHORTCUT_COMBOS:
            _log(log, f"shortcuts: N = {grains}, depth {depth}: {name}")
            runs[name] = echo_run(sc, active_window=window, light_cone=cone, repeats=profile["repeats"])
        full = runs["none"]
        for name, _, _ in SHORTCUT_COMBOS:
            run = runs[name]
            cost = _cost(run)
            rows.append(_row(
                section="shortcuts", label=f"N={grains} depth={depth} {name}", method=run.result.method,
                dt=run.result.dt, grains=grains, depth=depth, velocity=vi, shortcuts=name,
                duration=float(run.result.t[-1]), **cost,
                seconds_ratio=cost["seconds"] / full.seconds, ratio_baseline="none",
                grain_steps_ratio=cost["grain_steps"] / full.result.grain_steps,
                signal_diff=float(np.max(np.abs(run.result.v - full.result.v))),
                note=f"echo differs from the full chain's by {np.max(np.abs(run.echo - full.echo)):.3g}"))
    return rows


# -- scaling --------------------------------------------------------------------------------------------

def scaling_rows(profile: dict, log=None) -> list[dict]:
    """Compute against N (impurity at 500) and against depth (in the longest chain), shortcuts on and off.

    Shortcuts off is measured for the N series only: there it shows the cost that grows with N.
    """
    rows = []
    vi = 0.05
    depth_n = min(500, profile["scaling_grains"][0] // 2)
    for grains in profile["scaling_grains"]:
        sc = paper_scene(depth=depth_n, velocity=vi, grains=grains)
        for name, window, cone in (("window+cone", True, True), ("none", False, False)):
            _log(log, f"scaling: N = {grains}, depth {depth_n}: {name}")
            run = echo_run(sc, active_window=window, light_cone=cone, repeats=profile["repeats"])
            rows.append(_row(section="scaling", series=f"N {name}", label=f"N={grains} depth={depth_n} {name}",
                             method=run.result.method, dt=run.result.dt, grains=grains, depth=depth_n,
                             velocity=vi, shortcuts=name, duration=float(run.result.t[-1]), **_cost(run)))
    big = profile["scaling_depth_grains"]
    for depth in profile["scaling_depths"]:
        sc = paper_scene(depth=depth, velocity=vi, grains=big)
        _log(log, f"scaling: N = {big}, depth {depth}")
        run = echo_run(sc, repeats=profile["repeats"])
        row = _row(section="scaling", series="depth", label=f"N={big} depth={depth} window+cone",
                   method=run.result.method,
                   dt=run.result.dt, grains=big, depth=depth, velocity=vi, shortcuts="window+cone",
                   duration=float(run.result.t[-1]), **_cost(run))
        if profile["scaling_errors"]:
            # The default's echo error at depth: shows how the error grows with the record's length.
            ref = echo_run(sc, "srkn4", 5e-4)
            row.update(_compare(run, ref, vi))
            row["note"] = "echo_error against srkn4 dt = 5e-4"
        rows.append(row)
    # Ratios against the first configuration of each series, measured in the same run.
    for name in ("N window+cone", "N none", "depth"):
        series = [r for r in rows if r["series"] == name]
        for r in series:
            r["seconds_ratio"] = r["seconds"] / series[0]["seconds"]
            r["grain_steps_ratio"] = r["grain_steps"] / series[0]["grain_steps"]
            r["ratio_baseline"] = series[0]["label"]
    return rows


# -- Gear's energy drift ----------------------------------------------------------------------------------

def drift_rows(profile: dict, log=None) -> tuple[list[dict], dict]:
    """Energy over a long run (``drift_steps`` Gear steps at 1e-3), Gear at several steps beside Verlet and srkn4.

    The drift is the least-squares slope of ``(E(t) - E(0)) / E(0)`` against time; per step it is that
    times ``dt``. Returns the rows and the energy series (for the figure).
    """
    from ..forward import resolve_solver, simulate

    vi = 0.05
    t_end = profile["drift_steps"] * 1e-3
    base = paper_scene(depth=min(500, profile["grains"] // 2), velocity=vi, grains=profile["grains"])
    base = base.with_(sensor={"duration": t_end, "sample_interval": 0.05})
    _, dt_auto, _ = resolve_solver(base.with_(solver={"method": "srkn4"}))
    cases = [("gear3", dt) for dt in profile["drift_dts"]] + [("verlet", 1e-3), ("srkn4", dt_auto)]
    rows, series = [], {}
    interval = t_end / 200.0
    for method, dt in cases:
        _log(log, f"drift: {method} dt = {dt:.4g} to t = {t_end:g}")
        sec, r = cpu_timed(simulate, base.with_(solver={"method": method, "dt": dt}), snapshots=interval)
        e = r.energy()
        rel = (e - e[0]) / e[0]
        t = r.snapshot_times
        slope = float(np.polyfit(t, rel, 1)[0])
        series[f"{method} dt={dt:.3g}"] = (t, rel)
        rows.append(_row(section="drift", label=f"{method} dt={dt:.4g}", method=method, dt=dt,
                         grains=base.chain.grains, depth=base.impurities[0].depth, velocity=vi,
                         shortcuts="window", duration=t_end, energy_error=float(np.max(np.abs(rel))),
                         drift_per_time=slope, drift_per_step=slope * dt, seconds=sec,
                         grain_steps=r.grain_steps, force_evaluations=r.force_evaluations,
                         ns_per_grain_step=1e9 * sec / r.grain_steps,
                         ns_per_force_eval=1e9 * sec / r.force_evaluations,
                         note=f"{r.n_steps} steps; final energy change {rel[-1]:+.3e}"))
    return rows, series


# -- kernel speed -----------------------------------------------------------------------------------------

_SQRT_LOOP = None


def _sqrt_loop():
    global _SQRT_LOOP
    if _SQRT_LOOP is None:
        import numba

        @numba.njit(cache=True, nogil=True)
        def sqrt_sweeps(x, out, sweeps):
            # One exact sqrt per element per sweep: the least work a Hertz force pass does per contact.
            # Touching x[0] between sweeps keeps the compiler from hoisting the loop.
            n = x.shape[0]
            for _ in range(sweeps):
                for k in range(n):
                    out[k] = np.sqrt(x[k])
                x[0] += 1e-300
            return out

        _SQRT_LOOP = sqrt_sweeps
    return _SQRT_LOOP


def sqrt_floor_ns(n: int = 1000, repeats: int = 5, sweeps: int = 20000) -> float:
    """Nanoseconds per element of a vectorised exact-sqrt loop over ``n`` doubles (best of ``repeats``)."""
    f = _sqrt_loop()
    x = np.random.default_rng(0).random(n) + 1.0
    out = np.zeros(n)
    f(x, out, 1)
    best = min(cpu_timed(f, x, out, sweeps)[0] for _ in range(repeats))
    return 1e9 * best / (n * sweeps)


def kernel_rows(profile: dict, log=None) -> list[dict]:
    """Each integrator's full-chain ns per grain force evaluation against the sqrt floor of this run."""
    from ..forward import simulate

    _log(log, "kernel: sqrt floor and ns per force evaluation")
    grains = profile["kernel_grains"]
    floor = sqrt_floor_ns(n=grains, repeats=profile["kernel_repeats"])
    rows = [_row(section="kernel", label="sqrt floor", grains=grains, ns_per_force_eval=floor,
                 seconds_ratio=1.0, ratio_baseline="sqrt floor",
                 note="exact sqrt over the chain's length, vectorised, same run")]
    sc = paper_scene(depth=grains // 2, velocity=0.05, grains=grains).with_(
        sensor={"duration": profile["kernel_duration"]})
    for method in METHODS:
        runs = [cpu_timed(simulate, sc.with_(solver={"method": method}), active_window=False, light_cone=False)
                for _ in range(profile["kernel_repeats"])]
        sec, best = min(runs, key=lambda x: x[0])
        ns = 1e9 * sec / best.force_evaluations
        rows.append(_row(section="kernel", label=f"{method} full chain", method=method, dt=best.dt,
                         grains=grains, shortcuts="none", duration=profile["kernel_duration"],
                         seconds=sec, grain_steps=best.grain_steps, force_evaluations=best.force_evaluations,
                         ns_per_grain_step=1e9 * sec / best.grain_steps, ns_per_force_eval=ns,
                         seconds_ratio=ns / floor, ratio_baseline="sqrt floor (ns per evaluation)"))
    return rows


# -- downstream -------------------------------------------------------------------------------------------

#: A table setting is "good" when, on every synthetic case, its depth error exceeds the best table's by at most
#: this many grains (the issue's bar).
DOWNSTREAM_TOLERANCE = 0.1
#: Seed of the synthetic cases (fixed: every run and every table sees the same cases).
DOWNSTREAM_SEED = 515
#: Verlet and Gear make one force evaluation per step against srkn4's six; per grain-step they measured about
#: 5× and 2.7× cheaper (section ``kernel``: 1.17, 2.15 and 5.88 ns). At the automatic srkn4 step divided by
#: these they cost about as much as it.
COMPARABLE_COST_DIVISOR = {"verlet": 5.0, "gear3": 3.0}

#: Sizes of the downstream section per profile: the shipped spec's grids (calibration/paper-n2.5.toml)
#: restricted to what the profile affords; cases are drawn inside the grids.
DOWNSTREAM_PROFILES = {
    "tiny": dict(grains=300, vi=(0.01, 0.03, 0.1), depths=(20, 40, 80, 160), masses=(0.5,),
                 cases=3, case_depths=(25, 150), case_masses=(0.5,), repeats=1),
    "quick": dict(grains=1000, vi=(0.01, 0.03, 0.1), depths=(20, 29, 40, 55, 75, 102, 139, 190, 259, 354, 483),
                  masses=(0.5,), cases=16, case_depths=(25, 475), case_masses=(0.5,), repeats=2),
    "full": dict(grains=1000, vi=(0.005, 0.01, 0.02, 0.05, 0.1, 0.2),
                 depths=(20, 25, 29, 34, 40, 47, 55, 64, 75, 87, 102, 119, 139, 162, 190, 222, 259, 303, 354, 413,
                         483, 564, 659, 770, 900, 950),
                 masses=(0.25, 0.5, 0.75, 2.0), cases=32, case_depths=(25, 940),
                 case_masses=(0.3, 0.4, 0.5, 0.6, 0.7), repeats=1),
}


def _every_second(grid) -> tuple:
    """Every second value of ``grid``, its last value kept (the sparse grid spans the same range)."""
    out = list(grid[::2])
    if out[-1] != grid[-1]:
        out.append(grid[-1])
    return tuple(out)


def downstream_spec(size: dict, **changes):
    """The shipped spec of the paper's medium (n = 2.5) on the grids of ``size``, with ``changes`` applied."""
    from dataclasses import replace

    from ..calibrate import CalibrationSpec
    from ..tables import shipped_table_dir

    spec = CalibrationSpec.from_toml(shipped_table_dir() / "paper-n2.5.toml", vi=list(size["vi"]),
                                     depths=list(size["depths"]), mass_ratios=list(size["masses"]))
    base = spec.base_scene
    if base.chain.grains != size["grains"]:
        base = base.with_(chain={"grains": size["grains"]})
    # Fit range inside the grid (a tiny chain's grid ends above the shipped 900).
    fit_max = min(spec.fit_depth_max, float(max(changes.get("depths", size["depths"]))))
    return replace(spec, base_scene=base, method="srkn4", dt="auto", fit_depth_max=fit_max, **changes)


def stability_limit(spec) -> float:
    """Stability-limit step of ``spec.method`` for the stiffest run of the spec (as ``make_plan`` sizes it).

    The lightest impurity at the deepest depth at the largest vᵢ: the highest frequency of any run.
    """
    from ..scene import Impurity
    from ..forward import resolve_solver

    sc = spec.base_scene.with_(
        impulse={"velocity": spec.vi[-1]}, solver={"method": spec.method, "dt": "auto"},
        impurities=[Impurity(depth=spec.depths[-1], count=spec.count,
                             mass=min(spec.mass_ratios[0], 1.0) * spec.base_scene.chain.mass)])
    return resolve_solver(sc)[2]


def downstream_settings(size: dict) -> list[tuple[str, object]]:
    """``(name, spec)`` of every table setting compared, the reference (the "best") first."""
    from dataclasses import replace

    from ..calibrate import make_plan

    default = downstream_spec(size)
    dt0 = make_plan(default).dt
    ds = default.sample_interval
    lim = stability_limit(default)
    # The reference: 8× smaller than the automatic step, a divisor of the sample interval.
    dt_ref = ds / math.ceil(8.0 * ds / dt0 - 1e-9)
    out = [
        ("reference", replace(default, dt=dt_ref)),
        ("srkn4 auto", default),
        ("srkn4 0.5×limit", replace(default, dt=0.5 * lim)),
        ("srkn4 0.8×limit", replace(default, dt=0.8 * lim)),
    ]
    for method, div in COMPARABLE_COST_DIVISOR.items():
        out.append((f"{method} ≈ cost of auto", replace(default, method=method, dt=dt0 / div)))
    sparse_d, sparse_v = _every_second(default.depths), _every_second(default.vi)
    if sparse_d != default.depths:
        out.append(("depths every 2nd", downstream_spec(size, depths=sparse_d)))
    if sparse_v != default.vi:
        out.append(("vᵢ every 2nd", downstream_spec(size, vi=sparse_v)))
    return out


def downstream_cases(size: dict, log=None) -> list[dict]:
    """Fresh synthetic cases off the grids (fixed seed), each simulated once with a converged setting.

    Depths are integers in ``case_depths`` not on the depth grid, vᵢ strictly between two grid values
    (log-uniform in the middle half), masses drawn from ``case_masses``; noiseless. Every case is integrated
    by srkn4 at a quarter of its own automatic step, shortcuts on (they are exact).
    """
    from ..scene import Impurity, paper_scene
    from ..forward import resolve_solver, simulate

    rng = np.random.default_rng(DOWNSTREAM_SEED)
    grid_d = set(size["depths"])
    log_vi = np.log(np.array(size["vi"], dtype=float))
    lo, hi = size["case_depths"]
    cases = []
    for _ in range(size["cases"]):
        while True:
            d = int(rng.integers(lo, hi + 1))
            if d not in grid_d:
                break
        k = int(rng.integers(0, log_vi.size - 1))
        vi = float(np.exp(log_vi[k] + rng.uniform(0.25, 0.75) * (log_vi[k + 1] - log_vi[k])))
        m = float(rng.choice(size["case_masses"]))
        sc = paper_scene(depth=None, velocity=vi, grains=size["grains"]).with_(
            impurities=[Impurity(depth=d, count=5, mass=m)])
        _, dt_auto, _ = resolve_solver(sc)
        res = simulate(sc.with_(solver={"method": "srkn4", "dt": dt_auto / 4.0}))
        cases.append({"depth": d, "vi": vi, "mass": m, "t": res.t, "v": res.v.copy(), "dt": res.dt})
    _log(log, f"downstream: {len(cases)} synthetic cases (srkn4 at a quarter of the automatic step)")
    return cases


def depth_errors(table, cases: list[dict]) -> np.ndarray:
    """``estimate(...).depth - truth`` per case (grains); NaN where nothing was detected or no depth came out."""
    from ..inversion import estimate

    out = []
    for c in cases:
        est = estimate((c["t"], c["v"]), c["vi"], table=table)
        out.append(est.depth - c["depth"] if est.detected and est.depth is not None else math.nan)
    return np.array(out)


def _size(quick) -> tuple[str, dict]:
    if isinstance(quick, str):
        name = quick
    else:
        name = "quick" if quick else "full"
    return name, DOWNSTREAM_PROFILES[name]


def downstream_rows(quick=True, log=None) -> tuple[list[dict], str]:
    """Depth error of ``estimate`` with tables built by cheaper settings, against calibration seconds.

    For every setting of :func:`downstream_settings` a Hertz table of the paper's medium is calibrated into a
    temporary directory (serial backend, one job: the seconds are comparable; CPU seconds of this thread,
    best of ``repeats``), and ``estimate`` is run with it on the same fresh synthetic cases
    (:func:`downstream_cases`). The first setting, the reference, is the "best" every other is compared to.

    Parameters
    ----------
    quick : bool or {"tiny", "quick", "full"}
        ``True``/``False`` for the quick/full sizes (:data:`DOWNSTREAM_PROFILES`), or a profile name.
    log : callable, optional

    Returns
    -------
    rows : list of dict
        One per setting: the CSV columns plus ``case_errors`` (signed, per case) and ``case_depths``.
    note : str
        The result in one sentence (:func:`downstream_summary`).
    """
    import tempfile

    from ..calibrate import calibrate
    from ..calibrate.sweep import warm_kernels

    _, size = _size(quick)
    cases = downstream_cases(size, log)
    settings = downstream_settings(size)
    for method in {s.method for _, s in settings}:
        warm_kernels(settings[0][1].exponent, method)
    rows = []
    with tempfile.TemporaryDirectory(prefix="minefinder-bench-") as tmp:
        for i, (name, spec) in enumerate(settings):
            _log(log, f"downstream: calibrating '{name}' ({spec.method}, dt = {spec.dt if spec.dt == 'auto' else f'{spec.dt:.4g}'}, "
                      f"{spec.n_runs} runs)")
            best_sec, table = math.inf, None
            for r in range(max(1, size["repeats"])):
                sec, tab = cpu_timed(calibrate, spec, os.path.join(tmp, f"table-{i}-{r}.npz"), backend="serial",
                                     n_jobs=1, progress=False)
                if sec < best_sec:
                    best_sec, table = sec, tab
            err = depth_errors(table, cases)
            V, D, M = spec.grid_shape
            rows.append(_row(
                section="downstream", label=name, table_setting=name, method=spec.method, dt=table.dt,
                dt_fraction=table.dt / stability_limit(spec), grains=spec.base_scene.chain.grains,
                table_grid=f"{V} vᵢ × {D} depths × {M} mass{'es' if M > 1 else ''}", runs=spec.n_runs,
                echo_error=math.nan, arrival_error=math.nan, energy_error=math.nan,
                seconds=best_sec, calibration_seconds=best_sec,
                grain_steps=int(np.sum(table.grain_steps)), ns_per_grain_step=math.nan,
                case_errors=err, case_depths=np.array([c["depth"] for c in cases])))
    ref = rows[0]
    ref_est = ref["case_errors"]
    ref_ok = np.isfinite(ref_est)
    ref_abs = np.abs(ref_est)
    for r in rows:
        a = np.abs(r["case_errors"])
        missed = int(np.count_nonzero(~np.isfinite(a)))
        a_inf = np.where(np.isfinite(a), a, math.inf)
        r["depth_error_median"] = float(np.median(a_inf))
        r["depth_error_max"] = float(np.max(a_inf))
        # Worst excess over the best table's error on the same case: "within 0.1 grain of the best" (on the
        # cases the best table gives a depth for; a case it misses counts against nobody).
        r["depth_error_vs_best"] = float(np.max(a_inf[ref_ok] - ref_abs[ref_ok])) if ref_ok.any() else math.nan
        r["seconds_ratio"] = r["seconds"] / ref["seconds"]
        r["ratio_baseline"] = "reference table"
        r["good"] = int(missed == 0 and r["depth_error_vs_best"] <= DOWNSTREAM_TOLERANCE)
        shift = float(np.max(np.abs(r["case_errors"] - ref_est)[ref_ok])) if missed == 0 and ref_ok.any() \
            else math.inf
        r["note"] = (f"{len(cases)} cases, {missed} without a depth; max |depth - reference table's depth| "
                     f"{shift:.3g}; grain_steps: impurity runs only")
    return rows, downstream_summary(rows)["sentence"]


def _excess(x: float) -> str:
    """A worst excess over the best table's error, for prose (never worse than the best: say so)."""
    return f"{x:.2g} grain" if x > 0 else "0 grain (never worse than the best's)"


def downstream_summary(rows: list[dict], tolerance: float = DOWNSTREAM_TOLERANCE) -> dict:
    """The cheapest "good" setting: every case's depth error within ``tolerance`` grains of the best table's.

    ``rows`` are :func:`downstream_rows`'s, the reference (the best) first. Returns ``cheapest`` (its row),
    ``best`` (the reference row), ``speedup`` (reference seconds / cheapest's) and a one-line ``sentence``.
    """
    rows = [r for r in rows if r.get("section", "downstream") == "downstream"]
    if not rows:
        return {"cheapest": None, "best": None, "speedup": math.nan, "sentence": "no downstream rows"}
    best = rows[0]
    good = [r for r in rows if r["depth_error_vs_best"] <= tolerance and math.isfinite(r["depth_error_max"])]
    if not good:
        return {"cheapest": None, "best": best, "speedup": math.nan, "tolerance": tolerance, "good": [],
                "sentence": f"no setting keeps every case's depth error within {tolerance:g} grain of the best"}
    cheapest = min(good, key=lambda r: r["calibration_seconds"])
    speedup = best["calibration_seconds"] / cheapest["calibration_seconds"]
    auto = next((r for r in rows if r["table_setting"] == "srkn4 auto"), None)
    vs_auto = ""
    if auto is not None and cheapest is not auto:
        vs_auto = f"; {auto['calibration_seconds'] / cheapest['calibration_seconds']:.1f}× cheaper than srkn4 auto"
    sentence = (f"the cheapest good setting is {cheapest['table_setting']} ({cheapest['method']}, dt = "
                f"{cheapest['dt']:.3g}, {cheapest['table_grid']}): {speedup:.1f}× cheaper than the best "
                f"(the reference table: {cheapest['calibration_seconds']:.3g} s against "
                f"{best['calibration_seconds']:.3g} s{vs_auto}), depth error within "
                f"{_excess(cheapest['depth_error_vs_best'])} of it on every case (median "
                f"{cheapest['depth_error_median']:.3f}, max {cheapest['depth_error_max']:.3f} grains against "
                f"{best['depth_error_median']:.3f} and {best['depth_error_max']:.3f})")
    return {"cheapest": cheapest, "best": best, "speedup": speedup, "tolerance": tolerance,
            "good": [r["table_setting"] for r in good], "sentence": sentence}


# -- the whole run ----------------------------------------------------------------------------------------

def _log(log, message):
    if log is not None:
        log(message)


def run_accuracy_cost(profile_name: str = "quick", log=None) -> dict:
    """Run every section of the accuracy-cost benchmark.

    Parameters
    ----------
    profile_name : {"tiny", "quick", "full"}
    log : callable, optional
        Called with a progress message before each measurement.

    Returns
    -------
    dict
        ``rows`` (all CSV rows), ``info`` (orders, reference floors, contact opening), ``series`` (energy
        curves), ``recommendation``, ``must_show``, ``downstream_note`` and ``downstream``
        (:func:`downstream_summary`), ``machine``, ``seconds`` (elapsed).
    """
    profile = PROFILES[profile_name]
    t0 = time.perf_counter()
    _log(log, "warming up the kernels")
    warm = warm_up()
    refs = References(profile["ref_dt"], log)
    fwd, info = forward_rows(profile, refs, log)
    choice = choose_method(fwd, info)
    cand = candidate_rows(profile, refs, choice["method"], log)
    kern = kernel_rows(profile, log)
    short = shortcut_rows(profile, log)
    scal = scaling_rows(profile, log)
    drift, series = drift_rows(profile, log)
    down, down_note = downstream_rows(profile_name, log)
    rows = fwd + cand + short + scal + drift + kern + down
    rec = recommend_default(choice, cand)
    summary = {
        "profile": profile_name, "rows": rows, "info": info, "series": series, "recommendation": rec,
        "downstream_note": down_note, "downstream": downstream_summary(down), "machine": machine_info(),
        "warm_up_seconds": warm,
    }
    summary["must_show"] = must_show(summary)
    summary["seconds"] = time.perf_counter() - t0
    return summary


def must_show(summary: dict) -> dict:
    """The issue's three checks, from the rows of a run."""
    rows = summary["rows"]
    info = summary["info"]
    fwd = [r for r in rows if r["section"] == "forward"]
    v0 = min(r["velocity"] for r in fwd)
    out = {"velocity": v0}
    for m in METHODS:
        out[m] = cost_at_error(fwd, m, v0, TARGET_ECHO_ERROR, info["orders"][(m, v0)]["order"])
    out["verlet_over_srkn4"] = out["verlet"]["seconds"] / out["srkn4"]["seconds"]
    out["srkn4_reaches_target"] = any(r["method"] == "srkn4" and r["velocity"] == v0
                                      and r["echo_error"] <= TARGET_ECHO_ERROR for r in fwd)
    gear = [r for r in rows if r["section"] == "drift" and r["method"] == "gear3"]
    out["gear_drift"] = [{"dt": r["dt"], "duration": r["duration"], "drift_per_step": r["drift_per_step"],
                          "drift_per_time": r["drift_per_time"], "worst": r["energy_error"], "note": r["note"]}
                         for r in gear]
    sc = [r for r in rows if r["section"] == "shortcuts" and r["shortcuts"] == "window+cone"]
    big = max(sc, key=lambda r: r["grains"]) if sc else None
    if big:
        out["shortcuts"] = {"grains": big["grains"], "depth": big["depth"],
                            "grain_steps_reduction": 1.0 / big["grain_steps_ratio"],
                            "seconds_reduction": 1.0 / big["seconds_ratio"], "signal_diff": big["signal_diff"]}
    return out


# -- output -----------------------------------------------------------------------------------------------

def _fmt(v, digits=3) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        if v == 0:
            return "0"
        return f"{v:.{digits}g}"
    return str(v)


def write_csv(rows: list[dict], path) -> None:
    """One row per configuration, columns :data:`COLUMNS` (full precision), written atomically."""
    import csv

    from .._atomic import atomic_path

    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow({c: (_fmt(r[c], 10) if isinstance(r[c], (float, np.floating)) else r[c])
                            for c in COLUMNS})


def markdown_table(rows: list[dict], columns: list[tuple[str, str]]) -> str:
    """A markdown table of ``rows`` with ``(header, key)`` columns, numbers to 3 significant digits."""
    out = ["| " + " | ".join(h for h, _ in columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        out.append("| " + " | ".join(_fmt(r.get(k, "")) for _, k in columns) + " |")
    return "\n".join(out)


def write_figure(summary: dict, path) -> None:
    """The frontier, convergence, scaling and Gear's energy drift, and (with a downstream section) the depth
    error against the table's cost and per case (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .._atomic import atomic_path

    rows = summary["rows"]
    colors = {"verlet": "tab:blue", "gear3": "tab:orange", "srkn4": "tab:green", "auto": "black"}
    fwd = [r for r in rows if r["section"] == "forward" and r["seconds"] != "" and math.isfinite(r["echo_error"])]
    v0 = min(r["velocity"] for r in fwd)
    down = [r for r in rows if r["section"] == "downstream"]
    fig, axes = plt.subplots(3 if down else 2, 2, figsize=(12, 14.5 if down else 9.5))

    ax = axes[0, 0]
    this = [r for r in fwd if r["velocity"] == v0]
    for m in METHODS:
        pts = sorted((r["seconds"], r["echo_error"]) for r in this if r["method"] == m)
        ax.loglog(*zip(*pts), "o-", color=colors[m], label=m, ms=4)
    front = sorted((r["seconds"], r["echo_error"]) for r in this if r["frontier"] == 1)
    ax.loglog(*zip(*front), "-", color="grey", lw=7, alpha=0.3, label="frontier", zorder=0)
    auto = [r for r in this if r["method"] == "auto"]
    if auto:
        ax.loglog(auto[0]["seconds"], auto[0]["echo_error"], "*", color="black", ms=14,
                  label=f"current default ({auto[0]['label'].split('(')[1].rstrip(')')})")
    rec = summary["recommendation"]
    ax.axhline(TARGET_ECHO_ERROR, color="red", ls=":", lw=1, label=f"echo error {TARGET_ECHO_ERROR:g}")
    ax.set_xlabel("compute seconds (signal run, best of repeats)")
    ax.set_ylabel("echo error  max|echo - echo_ref| / v_i")
    ax.set_title(f"(a) accuracy vs cost: N = {this[0]['grains']}, impurity at {this[0]['depth']}, v_i = {v0:g}",
                 fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[0, 1]
    styles = ["-", "--", ":"]
    vels = sorted({r["velocity"] for r in fwd})
    for i, vi in enumerate(vels):
        for m in METHODS:
            pts = sorted((r["dt_fraction"], r["echo_error"]) for r in fwd if r["velocity"] == vi and r["method"] == m)
            order = summary["info"]["orders"][(m, vi)]["order"]
            ax.loglog(*zip(*pts), styles[i % 3], marker="o", ms=3, color=colors[m],
                      label=f"{m}, v_i = {vi:g} (order {order:.2f})")
    ax.axvline(rec["fraction"], color="black", ls="-.", lw=1,
               label=f"recommended {rec['method']} at {rec['fraction']:g}")
    ax.set_xlabel("dt / stability limit")
    ax.set_ylabel("echo error / v_i")
    ax.set_title("(b) convergence; dashed/dotted: top contacts open", fontsize=10)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[1, 0]
    scal = [r for r in rows if r["section"] == "scaling"]
    big = max(r["grains"] for r in scal)
    for name, mk, what in (("N window+cone", "o-", f"vs N, impurity at {scal[0]['depth']}, shortcuts on"),
                           ("N none", "s--", f"vs N, impurity at {scal[0]['depth']}, shortcuts off"),
                           ("depth", "^-", f"vs impurity depth, N = {big}, shortcuts on")):
        key = "depth" if name == "depth" else "grains"
        pts = sorted((r[key], r["seconds"]) for r in scal if r["series"] == name)
        ax.loglog(*zip(*pts), mk, label=what)
    ax.set_xlabel("N (grains)  or  impurity depth (grains)")
    ax.set_ylabel("compute seconds (srkn4 default step)")
    ax.set_title("(c) scaling: with shortcuts cost follows depth, not N", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[1, 1]
    gear_styles = iter(["--", "-", ":", "-."])
    for label, (t, rel) in summary["series"].items():
        m = label.split()[0]
        ax.plot(t, rel, color=colors.get(m, "grey"), lw=1.2 if m == "gear3" else 0.8,
                ls=next(gear_styles) if m == "gear3" else "-", label=label)
    ax.set_xlabel("time")
    ax.set_ylabel("(E(t) - E(0)) / E(0)")
    ax.set_yscale("symlog", linthresh=1e-11)
    ax.set_title("(d) energy over a long run: Gear drifts, Verlet/srkn4 bounded", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)

    if down:
        downstream_panels(axes[2, 0], axes[2, 1], down, summary.get("downstream") or {})

    fig.suptitle(f"minefinder bench accuracy-cost ({summary['profile']}) on {summary['machine']['cpu']}",
                 fontsize=11)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def downstream_panels(ax_cost, ax_cases, down: list[dict], ds: dict) -> None:
    """(e) depth error against calibration seconds per table setting; (f) each case's error against depth."""
    from matplotlib.ticker import NullFormatter

    floor = 1e-4     # errors are plotted on a log axis: an exact estimate would vanish
    cheapest = (ds.get("cheapest") or {}).get("table_setting")
    colors = [f"C{i % 10}" for i in range(len(down))]
    best = down[0]
    for r, color in zip(down, colors):
        sec = r["calibration_seconds"]
        med, mx = max(r["depth_error_median"], floor), max(r["depth_error_max"], floor)
        mark = "o" if r["good"] else "X"
        ax_cost.plot([sec, sec], [med, mx], "-", color=color, lw=1.2, alpha=0.7)
        ax_cost.plot(sec, med, mark, color=color, ms=7,
                     label=r["table_setting"] + ("" if r["good"] else " (not good)"))
        ax_cost.plot(sec, mx, "v", color=color, ms=6, mfc="none")
        if r["table_setting"] == cheapest:
            ax_cost.plot(sec, med, "*", color="black", ms=18, mfc="none", zorder=5)
    ax_cost.plot([], [], "v", color="grey", mfc="none", label="max over cases (filled: median)")
    ax_cost.plot([], [], "*", color="black", mfc="none", ms=12, label=f"cheapest good: {cheapest}")
    ax_cost.axhline(best["depth_error_max"] + DOWNSTREAM_TOLERANCE, color="grey", ls=":", lw=1,
                    label=f"reference's max + {DOWNSTREAM_TOLERANCE:g} grain")
    ax_cost.set_xscale("log")
    ax_cost.set_yscale("log")
    ax_cost.xaxis.set_minor_formatter(NullFormatter())
    ax_cost.set_xlabel("calibration CPU seconds (serial, 1 job)")
    ax_cost.set_ylabel("|estimated depth - truth| (grains)")
    ax_cost.set_title(f"(e) downstream: depth error of estimate vs table cost ({len(best['case_errors'])} cases;\n"
                      f"good = every case within {DOWNSTREAM_TOLERANCE:g} grain of the reference table's error)",
                      fontsize=10)
    ax_cost.legend(fontsize=7, loc="upper right", ncol=2)
    ax_cost.grid(True, which="both", alpha=0.3)

    for r, color in zip(down, colors):
        order = np.argsort(r["case_depths"])
        d = r["case_depths"][order]
        e = np.maximum(np.abs(r["case_errors"][order]), floor)
        if r is best:   # a wide halo underneath: cheaper tables that agree with it draw on top
            ax_cases.plot(d, e, "-", color=color, lw=5, alpha=0.35, label=r["table_setting"], zorder=1)
        else:
            ax_cases.plot(d, e, "-" if r["good"] else "--", marker=".", color=color, lw=0.9, ms=4,
                          label=r["table_setting"], zorder=2)
    ax_cases.set_xscale("log")
    ax_cases.set_yscale("log")
    ax_cases.xaxis.set_minor_formatter(NullFormatter())
    ax_cases.set_xlabel("true impurity depth (grains)")
    ax_cases.set_ylabel("|estimated depth - truth| (grains)")
    ax_cases.set_title("(f) each case (wide: the reference table; dashed: not good)", fontsize=10)
    ax_cases.legend(fontsize=7, ncol=2)
    ax_cases.grid(True, which="both", alpha=0.3)


def write_readme(summary: dict, path, *, csv_name="accuracy_cost.csv", png_name="accuracy_cost.png") -> None:
    """The results' README: machine, must-show figures, recommendation and one table per section."""
    from .._atomic import atomic_write_text

    atomic_write_text(path, readme_text(summary, csv_name=csv_name, png_name=png_name))


def readme_text(summary: dict, *, csv_name="accuracy_cost.csv", png_name="accuracy_cost.png") -> str:
    rows = summary["rows"]
    info = summary["info"]
    mach = summary["machine"]
    ms = summary["must_show"]
    rec = summary["recommendation"]
    sec = lambda s: [r for r in rows if r["section"] == s]   # noqa: E731
    L = [f"# What accuracy costs — `minefinder bench accuracy-cost` ({summary['profile']})", ""]
    L += [f"Machine: {mach['cpu']}, {mach['usable_cores']} usable of {mach['logical_cores']} logical cores; "
          f"Python {mach['python']}, numpy {mach['numpy']}, numba {mach['numba']} ({mach['platform']}). "
          f"Whole run {summary['seconds']:.0f} s (JIT warm-up {summary['warm_up_seconds']:.1f} s, excluded from "
          f"every timing).", "",
          f"Files: [`{csv_name}`]({csv_name}) (every configuration, full precision), "
          f"[`{png_name}`]({png_name}) (the figures below).", "", f"![accuracy-cost]({png_name})", ""]

    L += ["## Must show", ""]
    v0 = ms["velocity"]
    s4, vv, g3 = ms["srkn4"], ms["verlet"], ms["gear3"]
    ext = lambda c: " (extrapolated with the measured order)" if c["extrapolated"] else " (interpolated)"  # noqa
    L.append(f"- **srkn4 vs Verlet at echo error {TARGET_ECHO_ERROR:g}·vᵢ** (N = {sec('forward')[0]['grains']}, "
             f"impurity at {sec('forward')[0]['depth']}, vᵢ = {v0:g}): srkn4 needs {s4['seconds']:.3g} s "
             f"(dt ≈ {s4['dt']:.3g}){ext(s4)}, velocity Verlet {vv['seconds']:.3g} s (dt ≈ {vv['dt']:.3g})"
             f"{ext(vv)}: **{ms['verlet_over_srkn4']:.1f}× less compute** "
             f"({'meets' if ms['verlet_over_srkn4'] >= 10 else 'MISSES'} the ≥ 10× bar). Gear needs "
             f"{g3['seconds']:.3g} s{ext(g3)}.")
    for d in ms["gear_drift"]:
        L.append(f"- **Gear's energy drift** at dt = {d['dt']:g} over {d['duration']:g} time units "
                 f"({d['note']}): {d['drift_per_step']:+.3g} of E₀ per step = {d['drift_per_time']:+.3g} per "
                 f"time unit; worst |ΔE|/E₀ {d['worst']:.3g}.")
    if "shortcuts" in ms:
        s = ms["shortcuts"]
        L.append(f"- **Shortcuts** (active window + light cone) on N = {s['grains']}, impurity at {s['depth']}: "
                 f"**{s['grain_steps_reduction']:.1f}× fewer grain-steps** "
                 f"({'meets' if s['grain_steps_reduction'] >= 5 else 'MISSES'} the ≥ 5× bar), "
                 f"{s['seconds_reduction']:.1f}× fewer seconds, surface signal max |Δv| = {s['signal_diff']:.3g} "
                 f"against the full chain.")
    ds = summary.get("downstream") or {}
    if ds.get("cheapest") is not None:
        c, b = ds["cheapest"], ds["best"]
        L.append(f"- **Downstream** (depth error of `estimate` on {len(c['case_errors'])} fresh synthetic cases with "
                 f"cheaper tables): the cheapest setting keeping every case's depth error within "
                 f"{ds['tolerance']:g} grain of the best table's is **{c['table_setting']}**, "
                 f"**{ds['speedup']:.1f}× cheaper** to calibrate than the best ({c['calibration_seconds']:.3g} s "
                 f"against {b['calibration_seconds']:.3g} s), its error "
                 + (f"at most **{c['depth_error_vs_best']:.2g} grain** above the best's on any case"
                    if c["depth_error_vs_best"] > 0 else "**never above the best's** on any case")
                 + f" (median {c['depth_error_median']:.3f}, max {c['depth_error_max']:.3f} grains against "
                 f"{b['depth_error_median']:.3f} and {b['depth_error_max']:.3f}).")
    else:
        L.append(f"- **Downstream** (depth error of `estimate` with cheaper tables): {summary['downstream_note']}.")
    L.append("")

    L += ["## Recommended default", ""]
    costs = "; ".join(f"{m}: " + ", ".join(f"{c['seconds']:.3g} s{'*' if c['extrapolated'] else ''}"
                                            for c in rec["cost_at_bound"][m].values()) for m in METHODS)
    vels = ", ".join(f"{v:g}" for v in sorted({r["velocity"] for r in sec("forward")}))
    L += [f"**`{rec['method']}` at dt = {rec['fraction']:g} × its stability limit** for impulses whose dynamic "
          f"force is at most {rec['strong_ratio']:g} × the top contact's static load (`F_imp/F₀`; no contact "
          f"opens), **{rec['strong_fraction']:g} ×** for stronger ones. Current default: "
          f"`{rec['current']['method']}` at {rec['current']['fraction']:g}, "
          f"{rec['current']['strong_fraction']:g} above F_imp/F₀ = {rec['current']['strong_ratio']:g} "
          "(`minefinder.simulate.AUTO_SAFETY`, `AUTO_SAFETY_OPENING`; "
          f"{rec['speedup_vs_current']:.2f}× as many steps as recommended in the first regime).", "",
          f"Rule (`minefinder.bench.recommend_default`): the method reaching an echo error of "
          f"{rec['bound']:g}·vᵢ (the issue's {TARGET_ECHO_ERROR:g}·vᵢ with a margin of {RECOMMEND_MARGIN:g}) in "
          f"the fewest seconds at vᵢ = {rec['judged_at']:g} (contacts closed); then, for every tested impulse "
          f"and depth, the largest candidate fraction at which its echo error (and that of every smaller "
          f"candidate) stays within the bound — {rec['bound']:g}·vᵢ for ordinary impulses, "
          f"{rec['strong_bound']:g}·vᵢ for strong ones, where the error is erratic in dt (it depends on where in "
          f"a step a contact re-closes) and a margin is not bought reliably by a smaller step; the smallest over "
          f"each regime, rounded down to one of {', '.join(f'{f:g}' for f in NICE_FRACTIONS)}.", "",
          f"- seconds to reach {rec['bound']:g}·vᵢ (vᵢ = {vels}; * extrapolated with the measured order) — "
          f"{costs}", ""]
    crow = []
    for c in rec["cases"]:
        d = {"velocity": c["velocity"], "depth": c["depth"], "ratio": c["impulse_load_ratio"],
             "regime": c["regime"], "bound": c["bound"], "fraction": c["fraction"], "worst": c["worst"]}
        for f, e in c["errors"].items():
            d[f"e{f:g}"] = e
        crow.append(d)
    fr_cols = sorted({f for c in rec["cases"] for f in c["errors"]})
    L += [f"Echo error / vᵢ of {rec['method']} at candidate fractions of its stability limit (each against its "
          "own converged reference; `largest ok` is the envelope fraction meeting the bound):", "",
          markdown_table(crow, [("vᵢ", "velocity"), ("depth", "depth"), ("F_imp/F₀", "ratio"),
                                ("regime", "regime")]
                         + [(f"{f:g}", f"e{f:g}") for f in fr_cols]
                         + [("bound", "bound"), ("largest ok", "fraction"), ("worst up to it", "worst")]), "",
          "Leading-peak amplitude errors (`peak_error`, relative) and arrival-time errors of these rows are in "
          "the CSV (section `candidates`); they are far smaller than the waveform error.", ""]

    fwd = sec("forward")
    L += ["## Forward accuracy", "",
          "Every integrator from just below its stability limit (ω_max·dt = 2 Verlet, 1.41 Gear, 5.03 srkn4; "
          "ω_max bounds the stiffest contact, impulse included) down by factors of 2. Reference: srkn4 at "
          f"dt = {PROFILES[summary['profile']]['ref_dt']:g}; its own error (against twice its step) is the floor "
          "below. `× auto` is seconds relative to the current default measured in the same run.", ""]
    orows = []
    for (m, vi), fit in info["orders"].items():
        orows.append({"method": m, "velocity": vi, "opened": info["contacts_open"][vi], "order": fit["order"],
                      "asym": "yes" if fit.get("asymptotic") else "no (2 smallest steps)",
                      "local": ", ".join(f"{x:.2f}" for x in fit["local"]),
                      "floor": info["reference_floor"][vi]})
    L += ["### Measured order of convergence (echo error)", "",
          markdown_table(orows, [("method", "method"), ("vᵢ", "velocity"), ("contacts opened", "opened"),
                                 ("fitted order", "order"), ("asymptotic fit", "asym"),
                                 ("local slopes, successive halvings", "local"), ("reference floor", "floor")]),
          "", "`contacts opened`: contacts whose overlap reached zero at some snapshot (every 0.004) of the "
          "record. Where they open, the Hertz force is only C¹ at zero overlap and the observed order of the "
          "high-order methods drops.", ""]
    cols = [("method", "method"), ("dt", "dt"), ("dt/limit", "dt_fraction"), ("echo error", "echo_error"),
            ("arrival error", "arrival_error"), ("energy error", "energy_error"), ("seconds", "seconds"),
            ("× auto", "seconds_ratio"), ("grain-steps", "grain_steps"), ("ns/grain-step", "ns_per_grain_step"),
            ("frontier", "frontier"), ("note", "note")]
    for vi in sorted({r["velocity"] for r in fwd}):
        L += [f"### vᵢ = {vi:g}", "", markdown_table([r for r in fwd if r["velocity"] == vi], cols), ""]

    L += ["## Shortcuts", "", "Default solver, shortcuts switched one by one; ratios against the full chain "
          "(`none`) measured in the same run; Δsignal is max |v − v_full| of the surface signal.", "",
          markdown_table(sec("shortcuts"), [("case", "label"), ("dt", "dt"), ("duration", "duration"),
                                            ("grain-steps", "grain_steps"), ("÷ full", "grain_steps_ratio"),
                                            ("seconds", "seconds"), ("÷ full (s)", "seconds_ratio"),
                                            ("Δsignal", "signal_diff"), ("note", "note")]), ""]
    L += downstream_readme(summary)
    L += ["## Scaling", "", "Default solver. The N series has the impurity fixed; the depth series uses the "
          "longest chain. Ratios against the first row of each series, same run. The step shrinks slowly with N "
          "(dt follows the stiffest contact of the whole chain, at the bottom), which is the residual N "
          "dependence with shortcuts on.", "",
          markdown_table(sec("scaling"), [("case", "label"), ("dt", "dt"), ("duration", "duration"),
                                          ("grain-steps", "grain_steps"), ("× first", "grain_steps_ratio"),
                                          ("seconds", "seconds"), ("× first (s)", "seconds_ratio"),
                                          ("echo error", "echo_error"), ("note", "note")]), ""]
    L += ["## Energy drift over a long run", "", "Drift: least-squares slope of (E(t) − E₀)/E₀; per step = "
          "per time unit × dt.", "",
          markdown_table(sec("drift"), [("method", "method"), ("dt", "dt"), ("duration", "duration"),
                                        ("worst |ΔE|/E₀", "energy_error"), ("drift / step", "drift_per_step"),
                                        ("drift / time", "drift_per_time"), ("seconds", "seconds"),
                                        ("note", "note")]), ""]
    L += ["## Kernel speed", "", "Full chain, shortcuts off; `× floor` is ns per grain force evaluation over "
          "the ns per element of an exact-sqrt loop over as many doubles, measured in the same run.", "",
          markdown_table(sec("kernel"), [("kernel", "label"), ("grains", "grains"), ("dt", "dt"),
                                         ("ns / force evaluation", "ns_per_force_eval"),
                                         ("ns / grain-step", "ns_per_grain_step"), ("× floor", "seconds_ratio"),
                                         ("note", "note")]), ""]
    L += ["## Definitions", ""] + [
        "- **echo**: surface signal minus the pristine chain's, same method, step, duration and shortcuts.",
        "- **echo error**: max of |echo − echo_ref| / vᵢ over the record up to just before the wall's echo "
        "(the window `first_echo` searches; the whole record for the impurity at 500). After the wall's echo "
        "the top contacts re-open and the signal depends erratically on the step; the whole-record figure is "
        "the CSV's `record_echo_error`.",
        "- **peak error** (CSV): relative error of the echo's leading-peak velocity.",
        "- **arrival error**: |t_peak − t_peak,ref| of the echo's leading peak (`minefinder.echo.first_echo`, "
        "sub-sample); the onset error (CSV) is quantised to the 0.002 sample interval.",
        "- **energy error**: max over snapshots (every 0.5) of |E(t) − E(0)| / (½ m₁ vᵢ²), full chain.",
        "- **seconds**: CPU seconds of the thread running the signal's `simulate` call (setup included), best "
        "of repeats after a warm-up; CPU time, not wall time, because the machine is shared. An echo costs about "
        "twice that (its pristine twin).",
        "- **grain-steps**: grains integrated summed over steps (one srkn4 grain-step = 6 force evaluations).", ""]
    return "\n".join(L)


def downstream_readme(summary: dict) -> list[str]:
    """The README's downstream section: a table of the settings and the cheapest-good sentence."""
    rows = [r for r in summary["rows"] if r["section"] == "downstream"]
    if not rows:
        return ["## Downstream: depth error with cheaper tables", "", summary["downstream_note"] + ".", ""]
    ds = summary["downstream"]
    ref = rows[0]
    n_cases = len(ref["case_errors"])
    depths = ref["case_depths"]
    L = ["## Downstream: depth error with cheaper tables", "",
         f"Hertz tables of the paper's medium (N = {ref['grains']}; the shipped spec `calibration/paper-n2.5.toml` "
         f"on {ref['table_grid']}) calibrated with each setting into a temporary directory (serial backend, one "
         "job; `seconds` = CPU seconds of the whole `calibrate` call, best of repeats), then `estimate` on the "
         f"same {n_cases} fresh synthetic cases (seed {DOWNSTREAM_SEED}; depths {int(depths.min())}–"
         f"{int(depths.max())} off the depth grid, vᵢ between grid values, light impurities of 5 grains, "
         "noiseless), each simulated once by srkn4 at a quarter of its automatic step. Depth error: "
         "|estimate − truth| in grains; `vs best`: the worst excess over the reference (best) table's error on the "
         f"same case; `good`: within {DOWNSTREAM_TOLERANCE:g} grain on every case. `÷ best (s)`: seconds over the "
         "reference table's, same run. `dt/limit`: the step over the method's stability limit for the table's "
         "stiffest run (lightest impurity, deepest depth, largest vᵢ).", "",
         markdown_table(rows, [("setting", "table_setting"), ("method", "method"), ("dt", "dt"),
                               ("dt/limit", "dt_fraction"), ("grid", "table_grid"), ("runs", "runs"),
                               ("seconds", "calibration_seconds"), ("÷ best (s)", "seconds_ratio"),
                               ("median error", "depth_error_median"), ("max error", "depth_error_max"),
                               ("vs best", "depth_error_vs_best"), ("good", "good")]), ""]
    L += [f"**Result**: {ds['sentence']}.", ""]
    return L


def write_results(summary: dict, out_dir) -> dict:
    """Write ``accuracy_cost.csv``, ``accuracy_cost.png`` and ``README.md`` into ``out_dir``; return the paths."""
    from pathlib import Path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out / "accuracy_cost.csv", "png": out / "accuracy_cost.png", "readme": out / "README.md"}
    write_csv(summary["rows"], paths["csv"])
    write_figure(summary, paths["png"])
    write_readme(summary, paths["readme"])
    return paths
