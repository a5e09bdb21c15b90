"""``minefinder survey``: many probes' records estimated once each, mapped, resumable.

::

    minefinder survey RECORDS... --positions positions.csv --out survey/ [--vi 0.05] [--exponent 2.5]
                      [--medium fit|table] [--noise SIGMA] [--units program|si --scene MEDIUM.toml]
                      [--manifest manifest.csv] [--backend serial|loky|threads|dask] [--n-jobs N]
                      [--scheduler ADDRESS]
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ._output import emit_json, err
from ..base.errors import MinefinderError
from .estimate import MediumModel
from .options import Backend, Units
from .progress import sweep_bar


def survey_command(
    records: Annotated[list[Path], typer.Argument(metavar="RECORD", help="Record files: signal CSV/NPZ, WAV "
                                                  "or scope CSV (as for estimate).", show_default=False)],
    positions: Annotated[Path, typer.Option("--positions", help="CSV with columns record, x and optionally y "
                                            "(the probe positions, one length unit).", show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder (made if missing): results.csv, "
                                      "results.jsonl, objects.csv, map.png.", show_default=False)],
    vi: Annotated[Optional[float], typer.Option("--vi", help="Impulse velocity (default: each record's "
                                                "-v(0)).", show_default=False)] = None,
    exponent: Annotated[Optional[float], typer.Option(help="Contact exponent of the shipped table.",
                                                      show_default=False)] = None,
    table: Annotated[Optional[Path], typer.Option(help="Calibration table (.npz) instead of a shipped one.")]
    = None,
    noise: Annotated[Optional[float], typer.Option(help="Noise standard deviation of the records.")] = None,
    units: Annotated[Optional[Units], typer.Option(help="Units of the records, --vi and --noise.",
                                                   show_default=False)] = None,
    scene: Annotated[Optional[Path], typer.Option(help="The records' medium (scene TOML).")] = None,
    medium_model: Annotated[Optional[MediumModel], typer.Option(
        "--medium", help="fit: fit each record's medium to its head wave; table: assume the table's.  "
                         "[default: fit; table with --scene]", show_default=False)] = None,
    false_alarm: Annotated[float, typer.Option(help="False-alarm probability of a detection, per record.")]
    = 1e-3,
    time_column: Annotated[Optional[str], typer.Option(help="Record: time column of a scope CSV.")] = None,
    value_column: Annotated[Optional[str], typer.Option(help="Record: value column of a scope CSV; a WAV's "
                                                       "channel.")] = None,
    scale: Annotated[Optional[float], typer.Option(help="Record: velocity per volt (per full scale for PCM "
                                                  "WAV).", show_default=False)] = None,
    trigger: Annotated[Optional[str], typer.Option(metavar="<auto|TIME>", help="Record: the impulse's time, or "
                                                  "auto.")] = None,
    manifest: Annotated[Optional[Path], typer.Option(help="CSV of per-record options: a record column and any "
                                                     "of vi, exponent, noise, units, medium, false_alarm, scale, "
                                                     "trigger, time_column, value_column.")] = None,
    backend: Annotated[Backend, typer.Option("--backend", help="Where the records are estimated (dask: with "
                                             "--scheduler, or a local cluster).")] = Backend.loky,
    n_jobs: Annotated[int, typer.Option("--n-jobs", "-j", help="Workers (-1: all cores).")] = -1,
    scheduler: Annotated[Optional[str], typer.Option("--scheduler", help="dask scheduler address "
                                                     "(tcp://host:8786); default: a local cluster.")] = None,
    threads_per_worker: Annotated[Optional[int], typer.Option(
        "--threads-per-worker", help="Simulations each record's estimate runs at once.  [default: the "
        "cores divided among the workers]", show_default=False)] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the survey's summary as JSON.")] = False,
):
    """Estimate every probe's record of a line or grid once and map what is buried (resumable: a rerun on the
    same --out skips every finished record)."""
    from .. import survey
    from ..calibrate.sweep import validate_backend

    validate_backend(backend.value, n_jobs, scheduler)
    options = {"vi": vi, "exponent": exponent, "table": table, "noise": noise,
               "units": units.value if units else None, "scene": scene,
               "medium": medium_model.value if medium_model else None, "false_alarm": false_alarm,
               "time_column": time_column, "value_column": value_column, "scale": scale, "trigger": trigger}
    if not quiet:
        err(f"surveying {len(records)} records ({backend.value}, n_jobs = {n_jobs}) into {out}")
    try:
        with sweep_bar(not quiet, "surveying", unit="records", digits=2) as progress:
            result = survey.run(records, positions, out, estimate_options=options, manifest=manifest,
                                backend=backend.value, scheduler=scheduler, n_jobs=n_jobs,
                                threads_per_worker=threads_per_worker, progress=progress)
    except MinefinderError as exc:
        if exc.parameter == "records":      # the RECORD arguments: no flag to name
            exc.parameter = None
        raise
    if as_json:
        emit_json({"folder": str(out), "records": len(result.records) + result.missing, "fresh": result.fresh,
                   "missing": result.missing, "seconds": result.seconds, "objects": result.objects,
                   "failed": sorted({r["record"] for r in result.rows if r["status"] == "failed"})})
    else:
        print(result.summary())
        if not quiet:
            err(f"wrote {out}/results.csv, results.jsonl, objects.csv, map.png ({result.seconds:.1f} s)")
