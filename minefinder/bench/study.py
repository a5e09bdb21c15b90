"""What accuracy costs: the study behind ``minefinder bench accuracy-cost``, section by section.

Every measurement is a function returning plain rows (dicts with the columns of
:data:`~minefinder.bench.runs.COLUMNS`), so the CLI, the committed results under ``benchmarks/`` and the tests
all run the same code. Sections:

* ``forward`` — every integrator over time steps from its stability limit down by factors of 2 on the paper's
  chain with an impurity: echo-waveform error, arrival-time error, worst energy error, compute seconds, and the
  measured order of convergence, once where the contacts stay closed and once where the top contacts open;
* ``shortcuts`` — active window and light cone on and off: grain-steps, seconds, and the signal's difference
  from the full chain;
* ``scaling`` — compute against chain length N and against impurity depth, with and without shortcuts;
* ``drift`` — the energy drift of Gear's predictor-corrector over a long run, beside Verlet and srkn4;
* ``kernel`` — nanoseconds per grain force evaluation against a sqrt-throughput loop measured in the same run;
* ``downstream`` — depth error of ``estimate`` on fresh synthetic cases with tables calibrated by cheaper
  solver settings or on sparser grids, against the calibration's seconds
  (:func:`~minefinder.bench.downstream.downstream_rows`), and the cheapest setting within
  :data:`~minefinder.bench.downstream.DOWNSTREAM_TOLERANCE` grain of the best table.

The sections are measured in :mod:`~minefinder.bench.forward` and :mod:`~minefinder.bench.downstream` (one
measurement: :mod:`~minefinder.bench.runs`, whose docstring defines the errors and costs), judged in
:mod:`~minefinder.bench.frontier` and written by :mod:`~minefinder.bench.report`.
"""

from __future__ import annotations

import time

from .downstream import downstream_rows, downstream_summary
from .forward import candidate_rows, drift_rows, forward_rows, kernel_rows, scaling_rows, shortcut_rows
from .frontier import (TARGET_ECHO_ERROR, auto_envelope, choose_method, cost_at_error, envelope_constants,
                       recommend_default)
from .runs import METHODS, References, log_message, machine_info, warm_up

#: Step fractions of the stability limit at which the automatic step's accuracy envelope is measured
#: (:func:`run_envelope`; the ``full`` profile's candidates): the default's neighbourhood and up to 0.9, for
#: users who ask for less accuracy (``[solver] echo_tolerance``).
ENVELOPE_FRACTIONS = (0.1, 0.125, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)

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
        candidate_fractions=ENVELOPE_FRACTIONS,
        shortcut_cases=((1000, 500), (10000, 1000)), scaling_grains=(1000, 3000, 10000),
        scaling_depth_grains=10000, scaling_depths=(200, 500, 1000, 2000), scaling_errors=True,
        drift_steps=2_000_000, drift_dts=(5e-4, 1e-3, 2e-3), kernel_grains=1000, kernel_duration=20.0,
        kernel_repeats=5,
    ),
}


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
    log_message(log, "warming up the kernels")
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


def run_envelope(profile_name: str = "full", log=None) -> dict:
    """Measure the automatic step's accuracy envelope: srkn4 at :data:`ENVELOPE_FRACTIONS` of its stability
    limit over the profile's candidate impulses and depths (the accuracy-cost study's candidate section alone).

    This is what :data:`minefinder.forward.solver.AUTO_ENVELOPE` ships (``full`` profile: the paper's N = 1000
    chain, vᵢ 0.01–0.3 with contacts closed and 0.5–1 with contacts opening, impurity at 200, 500, 900; each
    case against its own srkn4 reference at dt = 1.25e-4).

    Returns
    -------
    dict
        ``rows`` (candidate rows), ``envelope`` (:func:`~minefinder.bench.frontier.auto_envelope`),
        ``constants`` (:func:`~minefinder.bench.frontier.envelope_constants`), ``profile``, ``seconds``.
    """
    profile = dict(PROFILES[profile_name], candidate_fractions=ENVELOPE_FRACTIONS)
    t0 = time.perf_counter()
    log_message(log, "warming up the kernels")
    warm_up()
    rows = candidate_rows(profile, References(profile["ref_dt"], log), "srkn4", log)
    env = auto_envelope(rows)
    return {"rows": rows, "envelope": env, "constants": envelope_constants(env), "profile": profile_name,
            "seconds": time.perf_counter() - t0}


def format_envelope(result: dict) -> str:
    """:func:`run_envelope`'s result as text: a table per regime and the constants as a Python literal."""
    out = [f"# srkn4 accuracy envelope ({result['profile']} profile, {result['seconds']:.0f} s)"]
    for regime, rows in result["envelope"].items():
        out.append(f"## {regime}: fraction, worst echo error / vi, envelope (worst up to it), monotone, "
                   "failed, worst case (vi, depth)")
        out += [f"{r['fraction']:6g}  {r['worst']:.3e}  {r['envelope']:.3e}  {r['monotone']!s:5}  {r['failed']}  "
                f"{r['worst_case']}" for r in rows]
    lines = ",\n".join(f"    {k!r}: ({', '.join(f'({f:g}, {e:.2g})' for f, e in v)})"
                        for k, v in result["constants"].items())
    out.append("AUTO_ENVELOPE = {\n" + lines + ",\n}")
    return "\n".join(out)


def must_show(summary: dict) -> dict:
    """What the run must show, from its rows: srkn4 against Verlet at the target, Gear's drift, the shortcuts."""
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
