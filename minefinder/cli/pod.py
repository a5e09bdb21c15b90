"""``minefinder pod``: probability of detection of the full estimate at a stated false-alarm rate.

::

    minefinder pod --scene MEDIUM.toml --noise SIGMA --depths 100,200,400 --mass 0.5,0.9 --trials K --out pod/
                   [--false-alarm 1e-3] [--roc-depth D] [--seed 0] [--backend ...] [--n-jobs N] [--scheduler ADDR]
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ._output import emit_json, err
from ..base.errors import MinefinderError
from .options import GRID_HELP, Backend
from .progress import sweep_bar


def pod_command(
    scene: Annotated[Path, typer.Option("--scene", help="The medium, impulse, sensor and solver (scene TOML); "
                                        "its impurities are replaced.", show_default=False)],
    noise: Annotated[float, typer.Option("--noise", help="Noise σ added to every record (scene units).",
                                         show_default=False)],
    depths: Annotated[str, typer.Option("--depths", help="Depths of the object's top: " + GRID_HELP,
                                        show_default=False)],
    mass: Annotated[str, typer.Option("--mass", help="Mass ratios of the object, e.g. 0.5,0.9 (not 1).",
                                      show_default=False)],
    trials: Annotated[int, typer.Option("--trials", help="Records per (depth, mass) cell, and pristine records.",
                                        show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder: pod.csv, trials.csv, pod.json, "
                                      "pod.png, roc.png.", show_default=False)],
    false_alarm: Annotated[float, typer.Option(help="False-alarm probability of a detection, per record.")]
    = 1e-3,
    pristine_trials: Annotated[Optional[int], typer.Option(help="Pristine records (the false-alarm rate).  "
                                                           "[default: --trials]", show_default=False)] = None,
    roc_depth: Annotated[Optional[int], typer.Option(help="Depth of the ROC.  [default: the first depth]",
                                                     show_default=False)] = None,
    seed: Annotated[int, typer.Option(help="Seed of the noise.")] = 0,
    count: Annotated[int, typer.Option(help="Grains of the object.")] = 5,
    known_noise: Annotated[bool, typer.Option("--known-noise", help="Tell the estimate the noise σ (default: "
                                              "it estimates it from each record).")] = False,
    table: Annotated[Optional[Path], typer.Option(help="Calibration table (.npz) instead of a shipped one.")]
    = None,
    backend: Annotated[Backend, typer.Option("--backend", help="Where the trials run.")] = Backend.loky,
    n_jobs: Annotated[int, typer.Option("--n-jobs", "-j", help="Workers (-1: all cores).")] = -1,
    scheduler: Annotated[Optional[str], typer.Option("--scheduler", help="dask scheduler address.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the study's summary as JSON.")] = False,
):
    """Monte-Carlo probability of detection and depth error of the full estimate on simulated records, with
    Clopper-Pearson intervals, the ROC at one depth and the minimum detectable mass ratio per depth (resumable:
    a rerun on the same --out keeps every finished trial)."""
    from .. import pod
    from ..calibrate.spec import parse_grid
    from ..calibrate.sweep import validate_backend

    validate_backend(backend.value, n_jobs, scheduler)
    grid_depths = parse_grid(depths, "depths", integer=True)
    masses = parse_grid(mass, "mass")
    options = {"noise": noise if known_noise else None, "table": str(table) if table else None}
    try:
        with sweep_bar(not quiet, "trials", unit="records", digits=2) as progress:
            result = pod.run(scene, noise=noise, depths=grid_depths, mass_ratios=masses, trials=trials, out=out,
                             pristine_trials=pristine_trials, false_alarm=false_alarm, roc_depth=roc_depth,
                             seed=seed, count=count,
                             estimate_options=options, backend=backend.value, scheduler=scheduler,
                             n_jobs=n_jobs, progress=progress)
    except MinefinderError as exc:
        if exc.parameter == "mass_ratios":      # the flag is --mass
            exc.parameter = "mass"
        raise
    if as_json:
        emit_json({"folder": str(out), "false_alarm": result.false_alarm, "cells": result.cells,
                   "minimum_detectable": {str(k): v for k, v in result.minimum_detectable.items()},
                   "fresh": result.fresh, "missing": result.missing})
    else:
        print(result.summary())
        if not quiet:
            err(f"wrote {out}/pod.csv, trials.csv, pod.json, pod.png, roc.png")
