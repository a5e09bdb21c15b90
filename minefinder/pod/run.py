""":func:`run`: a Monte-Carlo detection study of the full estimate, on calibration's backends, resumable."""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import math

from ..base.atomic import atomic_write_text
from ..base.errors import EstimateError
from ..base.validate import number, positive_int
from ..calibrate import sweep
from ..inversion.runcache import limited_threads
from ..survey.folder import SurveyFolder, finite
from .study import CELL_COLUMNS, TRIAL_COLUMNS, PodResult, summarise
from .trials import run_trial, trial_key

#: Trials of one study at most (each is a simulation and a full estimate).
MAX_TRIALS = 100_000


def run(scene, *, noise: float, depths, mass_ratios, trials: int, out, false_alarm: float = 1e-3,
        pristine_trials: int | None = None, roc_depth: int | None = None, seed: int = 0, count: int = 5,
        estimate_options: dict | None = None,
        backend: str = "serial", scheduler: str | None = None, n_jobs: int = 1, progress=None,
        draw: bool = True) -> PodResult:
    """Probability of detection and depth error of :func:`~minefinder.inversion.estimate_record` on simulated
    records, at a stated false-alarm probability.

    Every cell (depth, mass ratio) gets ``trials`` records of ``scene`` with an object of ``count`` grains there,
    plus white noise of σ ``noise`` (seeded); the pristine cell gets ``trials`` records without an object, whose
    detections measure the false-alarm rate the estimate states. A detection at a cell is a hit when an echo lies
    within :data:`~minefinder.pod.trials.HIT_TOLERANCE` grains of the truth.

    Parameters
    ----------
    scene : minefinder.scene.Scene or path
        The medium, impulse, sensor and solver (its impurities are replaced); records are estimated in it.
    noise : float
        Noise σ (the scene's velocity units), > 0.
    depths : sequence of int
        Depths (grain index of the object's top).
    mass_ratios : sequence of float
        Object mass / grain mass, > 0 and != 1.
    trials : int
        Records per cell.
    pristine_trials : int, optional
        Pristine records (default ``trials``): the false-alarm rate of a small probability needs many.
    out : path
        Output folder: ``pod.csv``, ``trials.csv``, ``pod.json``, ``pod.png``, ``roc.png`` and ``records/`` (one
        file per finished trial, so a killed study resumes and more trials add to the earlier ones).
    false_alarm : float
        The estimate's false-alarm probability per record.
    roc_depth : int, optional
        Depth of the ROC (default: the first depth).
    seed : int
        Seed of the noise.
    estimate_options : dict, optional
        ``vi`` (default: the scene's impulse), ``noise`` (the σ the estimate is told; default: estimated from
        each record) and ``table``.
    backend, scheduler, n_jobs, progress
        As for :func:`minefinder.survey.run`.

    Returns
    -------
    PodResult
    """
    from ..scene.schema import Scene

    sweep.validate_backend(backend, n_jobs, scheduler)
    threads = sweep.threads_per_worker(backend, n_jobs, scheduler)
    if not isinstance(scene, Scene):
        scene = Scene.from_toml(scene)
    noise = number(noise, "noise", error=EstimateError, minimum=0.0, strict_min=True, maximum=1e100,
                   parameter="noise")
    false_alarm = number(false_alarm, "false_alarm", error=EstimateError, minimum=1e-12, maximum=1.0,
                         strict_max=True, parameter="false_alarm")
    trials = positive_int(trials, "trials", error=EstimateError, parameter="trials")
    pristine_trials = trials if pristine_trials is None else positive_int(
        pristine_trials, "pristine_trials", error=EstimateError, parameter="pristine_trials")
    depths = [positive_int(d, "depth", error=EstimateError, parameter="depths") for d in depths]
    masses = [number(m, "mass ratio", error=EstimateError, minimum=0.0, strict_min=True, maximum=1e6,
                     parameter="mass_ratios") for m in mass_ratios]
    if not depths or not masses or any(m == 1.0 for m in masses):
        raise EstimateError("give at least one depth and one mass ratio (not 1: no object)", parameter="mass_ratios")
    bad = [d for d in depths if d > scene.chain.grains - count + 1]
    if bad:
        raise EstimateError(f"depth {bad[0]} leaves no room for {count} object grains in a chain of "
                            f"{scene.chain.grains}", parameter="depths")
    n = len(depths) * len(masses) * trials + pristine_trials
    if n > MAX_TRIALS:
        raise EstimateError(f"{n} trials exceed the limit of {MAX_TRIALS}", parameter="trials")
    roc_depth = depths[0] if roc_depth is None else int(roc_depth)
    if roc_depth not in depths:
        raise EstimateError(f"roc_depth {roc_depth} is not one of the depths", parameter="roc_depth")
    opts = {"false_alarm": false_alarm, "vi": scene.impulse.velocity}
    opts.update({k: v for k, v in (estimate_options or {}).items() if v is not None})
    unknown = set(opts) - {"false_alarm", "vi", "noise", "table"}
    if unknown:
        raise EstimateError(f"unknown estimate option(s) {', '.join(sorted(unknown))}", parameter="estimate_options")
    scene_toml = scene.with_(impurities=[]).to_toml()
    from .. import __version__

    study = hashlib.sha256(json.dumps({"scene": scene_toml, "noise": repr(noise), "seed": int(seed), "count": count,
                                       "options": {k: str(v) for k, v in sorted(opts.items())},
                                       "minefinder": __version__}).encode()).hexdigest()
    cells = [(d, m) for d in depths for m in masses] + [(None, None)]
    plan = [(d, m, k, trial_key(study, d, m, k)) for d, m in cells
            for k in range(pristine_trials if d is None else trials)]
    client_cm = sweep.dask_client(scheduler, n_jobs) if backend == "dask" else contextlib.nullcontext()
    with client_cm as client:
        folder = SurveyFolder(out, study, records=len(plan), kind="pod")
        try:
            return _study(plan, folder, scene_toml, seed, noise, count, opts, depths, masses, roc_depth, backend,
                          n_jobs, threads, client, progress, draw)
        finally:
            folder.release()


def _study(plan, folder, scene_toml, seed, noise, count, opts, depths, masses, roc_depth, backend, n_jobs, threads,
           client, progress, draw) -> PodResult:
    done: dict[str, dict] = {}
    todo = []
    for d, m, k, key in plan:
        found = folder.load(key)
        if found is not None:
            done[key] = found["trial"]
        else:
            todo.append(sweep.Task(key, _trial_task, (scene_toml, d, m, k, seed, noise, count, opts, threads)))
    report = sweep.SweepReport(len(plan), len(done), progress)
    if todo and backend != "serial":
        sweep.warm_kernels()
    fresh = 0
    try:
        for key, result in sweep.run_tasks(todo, backend=backend, n_jobs=n_jobs, client=client):
            folder.save(key, {"key": key, "trial": result})
            done[key] = finite(result)
            fresh += 1
            report.advance(fresh)
    finally:
        trials = [done[key] for *_, key in plan if key in done]
        result = summarise(trials, depths, masses, false_alarm=opts["false_alarm"], roc_depth=roc_depth, fresh=fresh,
                           missing=len(plan) - len(trials))
        _write(folder.path, result)
    if draw:
        from .figure import write_figures

        write_figures(result, folder.path)
    return result


def _trial_task(scene_toml, depth, mass, trial, seed, noise, count, opts, threads):
    # as many simulations at once as this worker's share of the cores (sweep.threads_per_worker)
    with limited_threads(threads):
        return run_trial(scene_toml, depth, mass, trial, seed=seed, noise=noise, count=count, options=opts)


def _csv(rows, columns) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if r.get(k) is None or (isinstance(r.get(k), float) and math.isnan(r[k])) else r[k]
                    for k in columns})
    return buf.getvalue()


def _write(folder, result: PodResult) -> None:
    atomic_write_text(folder / "pod.csv", _csv(result.cells, CELL_COLUMNS))
    atomic_write_text(folder / "trials.csv", _csv(result.trials, TRIAL_COLUMNS))
    summary = {"false_alarm": result.false_alarm, "cells": result.cells, "roc_depth": result.roc_depth,
               "roc": result.roc, "minimum_detectable": {str(k): v for k, v in result.minimum_detectable.items()},
               "missing": result.missing}
    atomic_write_text(folder / "pod.json", json.dumps(finite(summary), indent=1, allow_nan=False) + "\n")
