"""One measurement of the accuracy-cost study: an echo run, its errors against a reference, and its cost.

Definitions (program units, velocity positive upward):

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
import resource
import subprocess
import time
from dataclasses import dataclass

import numpy as np

from ..scene.schema import INTEGRATORS as METHODS  # the integrators compared: all the solver has
from ..scene.schema import Scene, paper_scene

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
        from ..echo.features import first_echo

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


def new_row(**kw) -> dict:
    """A CSV row: every column of :data:`COLUMNS` empty, then ``kw``."""
    row = {c: "" for c in COLUMNS}
    row.update(kw)
    return row


def echo_window_end(result) -> float:
    """End of the interpretable record: just before the wall's echo reaches the top (inf without a wall).

    Same window as :func:`minefinder.echo.first_echo`. After the wall's echo the top contacts are hit
    again, open and re-close hard, and the signal there depends erratically on the step (it differs between
    converged references by orders of magnitude more than before it); nothing downstream uses it.
    """
    from ..echo.features import search_end

    return search_end(math.inf, _bottom_onset(result))


def _bottom_onset(result) -> float | None:
    """Predicted onset of the wall's echo in ``result`` (None for a free bottom)."""
    from ..echo.features import predicted_bottom_onset

    if result.scene.chain.bottom != "wall":
        return None
    return predicted_bottom_onset(result.model.round_trip_time())


def compare_runs(run: EchoRun, ref: EchoRun, vi: float) -> dict:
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


def run_cost(run: EchoRun) -> dict:
    """Seconds, grain-steps, force evaluations and nanoseconds per each of ``run``'s signal run."""
    r = run.result
    return {"seconds": run.seconds, "grain_steps": r.grain_steps, "force_evaluations": r.force_evaluations,
            "ns_per_grain_step": 1e9 * run.seconds / max(r.grain_steps, 1),
            "ns_per_force_eval": 1e9 * run.seconds / max(r.force_evaluations, 1)}


# -- references -----------------------------------------------------------------------------------------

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
            log_message(self.log, f"reference: srkn4 dt = {self.dt_ref:g}, v_i = {scene.impulse.velocity:g}, "
                           f"impurity at {scene.impurities[0].depth}")
            self._cache[key] = reference(scene, self.dt_ref)
        return self._cache[key]


def reference(scene: Scene, dt_ref: float) -> tuple[EchoRun, float]:
    """Converged reference echo (srkn4 at ``dt_ref``) and its own error, estimated against ``2·dt_ref``."""
    ref = echo_run(scene, "srkn4", dt_ref)
    coarse = echo_run(scene, "srkn4", 2.0 * dt_ref)
    floor = compare_runs(coarse, ref, scene.impulse.velocity)["echo_error"]
    return ref, floor


# -- the sqrt floor of the kernel speed ------------------------------------------------------------------

def sqrt_floor_ns(n: int = 1000, repeats: int = 5, sweeps: int = 20000) -> float:
    """Nanoseconds per element of a vectorised exact-sqrt loop over ``n`` doubles (best of ``repeats``)."""
    from ._kernels import sqrt_sweeps as f

    x = np.random.default_rng(0).random(n) + 1.0
    out = np.zeros(n)
    f(x, out, 1)
    best = min(cpu_timed(f, x, out, sweeps)[0] for _ in range(repeats))
    return 1e9 * best / (n * sweeps)


def log_message(log, message):
    """Pass ``message`` to the progress callback ``log`` (if any)."""
    if log is not None:
        log(message)


# -- whole processes ------------------------------------------------------------------------------------------

def process_seconds(cmd, env=None):
    """``(wall seconds, CPU seconds of the child (user + system), completed process)`` of one process.

    Raises
    ------
    RuntimeError
        The process failed (the end of its standard error in the message).
    """
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise RuntimeError(f"{cmd} failed: {p.stderr[-500:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), p


def best_process(cmd, repeats, env=None):
    """The fastest (by CPU) of ``repeats`` runs of ``cmd``: ``(wall, cpu, completed process)``."""
    return min((process_seconds(cmd, env) for _ in range(repeats)), key=lambda x: x[1])
