"""A whole calibration: the sweep of a spec with a checkpoint per run, then the table.

:func:`calibrate` runs the pristine runs, then the impurity runs (:mod:`.runs`) through :mod:`.sweep`,
checkpointing every result in ``<out>.parts/`` (written in batches, :meth:`~.sweep.Checkpoint.add`);
:func:`assemble_table` gathers them into arrays, fits the laws (:mod:`.fits`) and builds the
:class:`~minefinder.tables.Table`.
"""

from __future__ import annotations

import contextlib
import datetime
import math
import os
import time
from pathlib import Path

import numpy as np

from ..base.atomic import check_outputs
from ..base.validate import shown
from ..echo.features import BOTTOM_GUARD
from ..forward import budget
from ..base.errors import CalibrationError
from ..tables.format import FEATURES as TABLE_FEATURES
from ..tables.format import FORMAT, SCHEMA_VERSION, make_table, save_table
from . import sweep
from .fits import fit_table
from .manifest import check_folder
from .runs import Plan, make_plan, run_point, run_pristine, solver_settings
from .spec import CalibrationSpec


def _pristine_key(ivi: int) -> str:
    return f"pristine-{ivi:03d}"


def _point_key(ivi: int, idepth: int, imass: int) -> str:
    return f"point-{ivi:03d}-{idepth:04d}-{imass:03d}"


def parts_directory(out) -> Path:
    """Checkpoint directory of a table being built at ``out``: ``<out>.parts``."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


def calibrate(spec: CalibrationSpec, out, *, resume: bool = False, backend: str = "loky", n_jobs: int = -1,
              scheduler: str | None = None, progress=None, keep_parts: bool = False,
              max_memory: float | None = None):
    """Run the sweep of ``spec``, checkpointing every run, and write the table to ``out``.

    Parameters
    ----------
    spec : CalibrationSpec
    out : path
        The table file (``.npz``); checkpoints go to ``<out>.parts/`` and are removed once it is written
        (unless ``keep_parts``).
    resume : bool
        Continue from existing checkpoints of the same spec (finished runs are not repeated; the table is
        identical to that of an uninterrupted run, except ``meta["created"]`` and ``meta["build"]``).
    backend, n_jobs, scheduler
        See :mod:`minefinder.calibrate.sweep`. ``n_jobs`` above the machine's usable cores is capped at them
        (unless a dask scheduler is named): ``meta["build"]`` records ``n_jobs`` (the workers that ran),
        ``n_jobs_requested`` and ``n_jobs_note`` (why they differ; None when they do not).
    progress : callable or None
        ``progress(done, total, fresh)`` after every finished run: runs done of ``total`` (checkpointed ones
        included) and ``fresh`` of them computed in this call (None: no reports).
    max_memory : float, optional
        Memory limit of one run (bytes; default :data:`minefinder.base.limits.DEFAULT_MAX_MEMORY`), checked for the
        longest run before any checkpoint exists.

    Raises
    ------
    CalibrationError, OutputError, LimitError
        A bad output, a run above the limits, a directory in use by a running calibration (naming its
        process), checkpoints of another spec. Nothing is left behind unless a run finished (then
        ``--resume`` continues).

    Returns
    -------
    minefinder.tables.Table
    """
    sweep.validate_backend(backend, n_jobs, scheduler)
    check_table_output(out)
    out = Path(out)
    t_start = time.perf_counter()
    plan = make_plan(spec)
    with budget.limits(max_memory=max_memory):   # the longest run must fit before any checkpoint exists
        budget.check(spec.base_scene.with_(impurities=(spec.impurity(spec.depths[-1], spec.mass_ratios[0]),),
                                           impulse={"velocity": spec.vi[-1]}, solver=solver_settings(spec, plan),
                                           sensor={"sample_interval": spec.sample_interval,
                                                   "duration": plan.pristine_duration}))
    fresh = 0
    client_cm = sweep.dask_client(scheduler, n_jobs) if backend == "dask" else contextlib.nullcontext()
    # Connect first: an unreachable scheduler must fail before a checkpoint directory exists.
    with client_cm as client, budget.limits(max_memory=max_memory):
        ckpt = sweep.Checkpoint(parts_directory(out), spec.digest(), resume=resume,
                                description=f"minefinder calibrate -> {out.name}")
        try:
            table, fresh, done = _sweep(spec, plan, ckpt, backend, n_jobs, client, progress)
            build = {"seconds": time.perf_counter() - t_start, "backend": backend,
                     "n_jobs": sweep.effective_jobs(n_jobs, backend, scheduler) if backend != "serial" else 1,
                     "n_jobs_requested": n_jobs, "n_jobs_note": sweep.jobs_note(n_jobs, backend, scheduler),
                     "runs": spec.n_runs, "runs_this_session": fresh, "resumed": len(done) > 0}
            table = assemble_table(spec, plan, *table, build=build)
            save_table(table, out)
        except BaseException:
            ckpt.release(remove_if_created=True)     # a start that saved nothing leaves nothing behind
            raise
    if keep_parts:
        ckpt.release()
    else:
        ckpt.remove()
    return table


def check_table_output(out) -> None:
    """Refuse a table output that is a link, a directory, a device or a FIFO, or whose directory is missing.

    A table is written beside its checkpoint directory ``<out>.parts``, so it must be a regular file path, and
    an existing ``<out>.parts`` must be this tool's checkpoint folder (:func:`.manifest.check_folder`).
    """
    check_outputs({"out": out})
    p = Path(out)
    if os.path.lexists(p) and not p.is_file():
        raise CalibrationError(f"{shown(str(p), 200)} is not a regular file (a device or FIFO): a table is "
                               "written beside its checkpoints, give a file name", parameter="out")
    check_folder(parts_directory(p))


def _sweep(spec, plan, ckpt, backend, n_jobs, client, progress):
    """Run what ``ckpt`` lacks; returns ``((pristine, points), fresh, done)``."""
    fresh = 0
    sweep.warm_kernels(spec.exponent, spec.method)
    done = ckpt.keys()
    V, D, M = spec.grid_shape
    report = sweep.SweepReport(spec.n_runs, len(done & _all_keys(spec)), progress)
    # phase 1: pristine runs (every impurity run needs its vᵢ's pristine signals)
    pristine: dict[int, dict] = {}
    todo = []
    for i in range(V):
        r = ckpt.load(_pristine_key(i)) if _pristine_key(i) in done else None
        if r is None:
            todo.append(sweep.Task(_pristine_key(i), run_pristine, (spec, plan, i)))
        else:
            pristine[i] = r
    try:
        for key, r in sweep.run_tasks(todo, backend=backend, n_jobs=n_jobs, client=client):
            ckpt.add(key, r)
            pristine[int(key.split("-")[1])] = r
            fresh += 1
            report.advance(fresh)
    finally:
        ckpt.flush()              # every impurity run needs them: never leave them to a later batch
    # phase 2: impurity runs, deepest (longest) first so the last tasks are short ones
    points: dict[tuple, dict] = {}
    todo = []
    for j in reversed(range(D)):
        depth = spec.depths[j]
        m = int(math.floor(plan.run_duration(spec, depth) / spec.sample_interval + 1e-9)) + 1
        probe = spec.probe(depth)
        for i in range(V):
            p = pristine[i]
            probe_v = None if probe is None else p["probes"][plan.probes.index(probe), :m].copy()
            top = p["top"][:m].copy()
            inc = float(p["leading_peak"][depth - 1])
            bottom = float(p["bottom_echo_time"])
            for k in range(M):
                key = _point_key(i, j, k)
                r = ckpt.load(key) if key in done else None
                if r is None:
                    todo.append(sweep.Task(key, run_point, (spec, plan, i, j, k, top, probe_v, inc, bottom)))
                else:
                    points[(i, j, k)] = r
    try:
        for key, r in sweep.run_tasks(todo, backend=backend, n_jobs=n_jobs, client=client):
            ckpt.add(key, r)
            _, i, j, k = key.split("-")
            points[(int(i), int(j), int(k))] = r
            fresh += 1
            report.advance(fresh)
    finally:
        ckpt.flush()              # an interrupted sweep keeps every result that reached this process
    return (pristine, points), fresh, done


def _all_keys(spec: CalibrationSpec) -> set[str]:
    V, D, M = spec.grid_shape
    return {_pristine_key(i) for i in range(V)} | {_point_key(i, j, k) for i in range(V) for j in range(D)
                                                  for k in range(M)}


def assemble_table(spec: CalibrationSpec, plan: Plan, pristine: dict, points: dict, *, build: dict | None = None):
    """Gather run results into arrays, fit the laws and build the :class:`~minefinder.tables.Table`.

    Parameters
    ----------
    pristine : dict
        ``ivi`` → result of :func:`run_pristine`.
    points : dict
        ``(ivi, idepth, imass)`` → result of :func:`run_point`.
    """
    from .. import __version__

    V, D, M = spec.grid_shape
    L = spec.template_samples
    P = min(int(np.asarray(pristine[i]["top"]).size) for i in range(V))
    arrays = {
        "vi": np.array(spec.vi), "depth": np.array(spec.depths, dtype=np.int64),
        "mass_ratio": np.array(spec.mass_ratios),
        "pristine_v": np.stack([np.asarray(pristine[i]["top"])[:P] for i in range(V)]),
        "wall_echo_time": np.array([float(pristine[i]["bottom_echo_time"]) for i in range(V)]),
        "leading_peak": np.stack([pristine[i]["leading_peak"] for i in range(V)]),
        "leading_peak_time": np.stack([pristine[i]["leading_peak_time"] for i in range(V)]),
        "template": np.zeros((V, D, M, L), dtype=np.float32),
        "template_valid": np.zeros((V, D, M), dtype=np.int64),
        "grain_steps": np.zeros((V, D, M), dtype=np.int64),
    }
    for name in TABLE_FEATURES:
        arrays[name] = np.full((V, D, M), np.nan)
    for (i, j, k), r in points.items():
        for name in TABLE_FEATURES:
            arrays[name][i, j, k] = float(r[name])
        arrays["template"][i, j, k] = r["template"]
        arrays["template_valid"][i, j, k] = int(r["template_valid"])
        arrays["grain_steps"][i, j, k] = int(r["grain_steps"])
    try:
        fits = fit_table(arrays["vi"], arrays["depth"], arrays["mass_ratio"], arrays["leading_peak"],
                         arrays["backscatter_ratio"], arrays["peak_velocity"], depth_min=spec.fit_depth_min,
                         depth_max=spec.fit_depth_max, fit_mass_ratio=spec.fit_mass_ratio,
                         reference_vi=spec.reference_vi)
    except CalibrationError as exc:    # e.g. a grid of one depth: keep the table, say why there are no fits
        fits = {"error": str(exc)}
    missing = int(np.isnan(arrays["peak_time"]).sum())
    meta = {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "minefinder_version": __version__,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "base_scene": spec.base_scene.to_toml(),
        "spec": spec.to_toml(),
        "spec_digest": spec.digest(),
        "exponent": spec.exponent,
        "grids": {"vi": list(spec.vi), "depth": list(spec.depths), "mass_ratio": list(spec.mass_ratios),
                  "count": spec.count},
        "solver": {"method": spec.method, "dt": plan.dt},
        "sample_interval": spec.sample_interval,
        "pristine_duration": plan.pristine_duration,
        "template": {"dt": spec.template_dt, "pre": spec.template_pre, "length": L},
        "backscatter_offset": spec.backscatter_offset,
        "missing_echoes": missing,
        "fits": {k: fits.get(k) for k in ("alpha", "alpha_ci", "beta", "beta_ci", "alpha_plus_beta",
                                          "alpha_plus_beta_ci", "R", "settings", "error") if k in fits},
        "definitions": {
            "echo": "top-grain velocity minus the pristine run's (same dt), positive upward",
            "onset_time": "first sample with |echo| > 0.1 max|echo| in [0, min(run end, wall echo - "
                          f"{BOTTOM_GUARD})] (minefinder.echo.echo_features)",
            "peak_time/peak_velocity": "first local extremum after the onset, parabolic sub-sample (v_r, signed)",
            "backscatter_ratio": f"first extremum of (impurity - pristine) velocity of grain depth - "
                                 f"{spec.backscatter_offset}, divided by the pristine leading peak v(depth)",
            "wall_echo_time": "echo_features onset of the unsubtracted pristine signal after half the linear "
                              "round trip to the bottom",
        },
        "build": build or {},
    }
    return make_table(meta, fits, arrays)
