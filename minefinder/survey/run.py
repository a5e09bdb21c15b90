""":func:`run`: a survey's records estimated once each, on one core, a process pool or a dask cluster, resumable.

The backends are calibration's (:mod:`minefinder.calibrate.sweep`): ``serial`` in this process, ``loky``
(joblib's process pool; the numba kernels are warmed here first, so workers load them from the disk cache
instead of compiling), ``threads`` and ``dask`` (a scheduler's address, or a local cluster). Each record is a
task carrying its path, content digest and options; results come back as they finish and are written here, one
file per record, the moment they arrive. Results never depend on the backend: an estimate is a deterministic
function of the record's bytes and options. Workers read the records at the paths given, so a remote dask
cluster needs them on a shared file system.
"""

from __future__ import annotations

import contextlib
import os
import time

from ..base.errors import EstimateError
from ..calibrate import sweep
from .folder import SurveyFolder
from .inputs import check_options, plan_records, read_manifest, read_positions, survey_identity
from .objects import DEPTH_TOLERANCE
from .result import SurveyResult, build_result, write_results
from .task import estimate_probe

#: The summary files are rewritten at most this often while a survey runs (and always when it stops); each
#: record's own file is written the moment it finishes.
SUMMARY_SECONDS = 5.0
#: ... and at most once per this many times the last rewrite took: the files grow with the survey, and
#: rewriting them must stay a small part of its work (here at most 2 %).
SUMMARY_SPACING = 50.0


def run(records, positions, out, *, estimate_options: dict | None = None, manifest=None, backend: str = "serial",
        scheduler: str | None = None, n_jobs: int = 1, threads_per_worker: int | None = None, progress=None,
        depth_tolerance: float = DEPTH_TOLERANCE, draw_map: bool = True) -> SurveyResult:
    """Estimate every record of a survey once and map what is buried.

    Parameters
    ----------
    records : sequence of path
        Record files: signal CSV/NPZ, WAV or oscilloscope CSV (read as ``minefinder estimate`` reads them).
        File names must be unique; the same bytes twice are refused.
    positions : path or dict
        A CSV with columns ``record``, ``x`` and optionally ``y`` (any one length unit), or a dict
        ``name → (x, y)``; a record is named by its path as given, its file name or its stem.
    out : path
        The output folder (made if missing): ``results.csv``, ``results.jsonl``, ``objects.csv``, ``map.png``,
        ``records/`` (one file per finished record) and ``survey.json`` (whose results they are).
    estimate_options : dict, optional
        Options of :func:`minefinder.inversion.estimate_record` as ``minefinder estimate`` names them: ``vi``,
        ``exponent``, ``table`` (path), ``noise``, ``units``, ``scene`` (path), ``medium`` ("fit" or "table";
        default "fit", "table" with a scene), ``false_alarm``, and the record-reading ``scale``, ``trigger``,
        ``time_column``, ``value_column``.
    manifest : path or dict, optional
        Per-record options (a CSV with a ``record`` column and one column per option; blank cells take the
        global value), overriding ``estimate_options``.
    backend, scheduler, n_jobs
        See :mod:`minefinder.calibrate.sweep`.
    threads_per_worker : int, optional
        Simulations each estimate runs at once (an estimate can run two of its trial simulations side by side).
        Default: the usable cores divided among the workers (2 serially on 2 cores, 1 in each of 2 workers), so
        workers never compete for the cores; with a remote dask scheduler, as the workers' machines allow.
    progress : callable, optional
        ``progress(done, total, fresh)`` after every finished record (``fresh``: estimated in this call).
    depth_tolerance : float
        Grains by which depth intervals are widened when neighbouring probes are joined into objects.
    draw_map : bool
        Write ``map.png`` when the survey ends.

    Returns
    -------
    SurveyResult

    Raises
    ------
    EstimateError, SignalError, OutputError, CalibrationError
        Before any estimate: a bad option, a record without a position or given twice, an output folder that
        holds another survey's results or is in use, an unknown backend. A record that cannot be read or
        estimated never raises: it becomes a row with its error.

    Notes
    -----
    A rerun on the same folder skips every record whose key (content digest, options, minefinder version) has a
    result, so a killed survey resumes and a changed option runs again only the records it changes. A record
    that failed with a typed input error is finished (a rerun would repeat the error); one that failed
    otherwise is retried. On Ctrl-C the summary files are written from every finished record before the
    interrupt propagates.
    """
    start = time.perf_counter()
    sweep.validate_backend(backend, n_jobs, scheduler)
    threads = worker_threads(backend, n_jobs, scheduler, threads_per_worker)
    depth_tolerance = float(depth_tolerance)
    if not depth_tolerance >= 0:
        raise EstimateError(f"depth_tolerance must be >= 0, got {depth_tolerance!r}", parameter="depth_tolerance")
    if not isinstance(positions, dict):
        positions = read_positions(positions)
    if manifest is not None and not isinstance(manifest, dict):
        manifest = read_manifest(manifest)
    options = check_options(estimate_options)
    scene = _load_scene(options)
    plan = plan_records(records, positions, options, manifest)
    client_cm = sweep.dask_client(scheduler, n_jobs) if backend == "dask" else contextlib.nullcontext()
    # connect first: an unreachable scheduler fails before the folder is touched
    with client_cm as client:
        folder = SurveyFolder(out, survey_identity(plan), records=len(plan))
        try:
            return _survey(plan, folder, scene, backend, n_jobs, threads, client, progress, depth_tolerance,
                           draw_map, start)
        finally:
            folder.release()


def worker_threads(backend: str, n_jobs: int, scheduler: str | None, requested: int | None) -> int | None:
    """Simulations each estimate of a survey runs at once: ``requested``, or the usable cores divided among the
    workers (:func:`minefinder.calibrate.sweep.threads_per_worker`; None, no limit, for a dask scheduler)."""
    if requested is not None:
        if isinstance(requested, bool) or not isinstance(requested, int) or requested < 1:
            raise EstimateError(f"threads_per_worker must be a positive integer, got {requested!r}",
                                parameter="threads_per_worker")
        return requested
    return sweep.threads_per_worker(backend, n_jobs, scheduler)


def _load_scene(options: dict):
    """The record's medium, loaded once (workers get the object), and the unit check the estimate would make."""
    scene = None
    if "scene" in options:
        from ..scene.schema import Scene

        scene = Scene.from_toml(options["scene"])
        if options.get("medium") == "fit":
            raise EstimateError("a fitted medium cannot be combined with a given scene: the scene already fixes "
                                "the medium", parameter="medium")
    if options.get("units") == "si" and scene is None:
        raise EstimateError("an SI record needs its medium (a scene in SI units)", parameter="scene")
    return scene


def _entry(rec, result: dict) -> dict:
    return {"key": rec.key, "record": rec.name, "path": os.fspath(rec.path), "digest": rec.digest,
            "options": rec.options, "estimate": result["estimate"], "error": result["error"],
            "seconds": result["seconds"]}


def _survey(plan, folder, scene, backend, n_jobs, threads, client, progress, depth_tolerance, draw_map, start
            ) -> SurveyResult:
    entries: list[dict | None] = [None] * len(plan)
    todo = []
    for i, rec in enumerate(plan):
        if rec.unreadable:
            entries[i] = _entry(rec, {"estimate": None, "seconds": 0.0,
                                      "error": {"type": "SignalError", "message": rec.unreadable, "final": False}})
            continue
        found = folder.load(rec.key)
        if found is not None and (found.get("error") is None or found["error"].get("final")):
            entries[i] = found
        else:
            worker_options = {k: v for k, v in rec.options.items() if k != "scene"}
            todo.append(sweep.Task(str(i), estimate_probe,
                                   (os.fspath(rec.path), rec.digest, worker_options, scene, threads)))
    report = sweep.SweepReport(len(plan), len(plan) - len(todo), progress)
    fresh = 0

    def current() -> SurveyResult:
        rows = [dict(_placed(e, rec)) if e is not None else {"record": rec.name, "x": rec.x, "y": rec.y}
                for e, rec in zip(entries, plan)]
        return build_result(folder.path, rows, depth_tolerance=depth_tolerance, fresh=fresh,
                            seconds=time.perf_counter() - start)

    if todo and backend != "serial":
        sweep.warm_kernels()
    # the summaries of what is already finished, at once (this also pays the joining's one-off imports
    # before the first record instead of in the middle of the survey)
    last = time.monotonic()
    write_results(current())
    wait = max(SUMMARY_SECONDS, SUMMARY_SPACING * (time.monotonic() - last))
    last = time.monotonic()
    try:
        for key, result in sweep.run_tasks(todo, backend=backend, n_jobs=n_jobs, client=client):
            i = int(key)
            entries[i] = _entry(plan[i], result)
            folder.save(plan[i].key, entries[i])
            fresh += 1
            report.advance(fresh)
            if time.monotonic() - last >= wait:
                began = time.monotonic()
                write_results(current())
                last = time.monotonic()
                wait = max(SUMMARY_SECONDS, SUMMARY_SPACING * (last - began))
    finally:
        result = current()
        write_results(result)      # also on Ctrl-C: every finished record is in the summary files
    if draw_map:
        from .figure import write_map

        write_map(result)
    return result


def _placed(entry: dict, rec) -> dict:
    """An entry with the position this survey gives its record."""
    return {**entry, "record": rec.name, "x": rec.x, "y": rec.y}
