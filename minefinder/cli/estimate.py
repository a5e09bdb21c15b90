"""``minefinder estimate``: depth, reflector type and detection from a surface signal (a public contract).

::

    minefinder estimate SIGNAL --vi 0.1 [--exponent 2.5 | --table TABLE.npz] [--json] [--plot out.png]
                        [--noise SIGMA] [--units program|si] [--false-alarm 1e-3]
    minefinder estimate --vr X --tr T --vi 0.1 [...]

Only numpy and the table are loaded: nothing is compiled and nothing simulated.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ._output import emit_json
from .options import Units
from ..errors import EstimateError


def estimate(
    signal: Annotated[Optional[Path], typer.Argument(help="Signal CSV (t,v) or .npz with arrays t and v.",
                                                     show_default=False)] = None,
    vi: Annotated[Optional[float], typer.Option("--vi", help="Impulse velocity (downward speed given to "
                                                            "grain 1); required.", show_default=False)] = None,
    exponent: Annotated[float, typer.Option(help="Contact exponent of the shipped table to use.")] = 2.5,
    table: Annotated[Optional[Path], typer.Option(help="Calibration table (.npz) instead of a shipped one.")]
    = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")] = False,
    plot: Annotated[Optional[Path], typer.Option(help="Draw signal, pristine, echo and posterior (PNG).")]
    = None,
    noise: Annotated[Optional[float], typer.Option(help="Noise standard deviation of the record.")] = None,
    units: Annotated[Units, typer.Option(help="Units of the signal, --vi, --vr, --tr and --noise.")]
    = Units.program,
    vr: Annotated[Optional[float], typer.Option(help="Returned leading-peak velocity (signed), measured "
                                                     "elsewhere.")] = None,
    tr: Annotated[Optional[float], typer.Option(help="Arrival time of that peak.")] = None,
    false_alarm: Annotated[float, typer.Option(help="False-alarm probability of a detection.")] = 1e-3,
    posterior: Annotated[bool, typer.Option(help="Include the depth posterior grid in --json.")] = False,
    scene: Annotated[Optional[Path], typer.Option(
        help="The record's medium (scene TOML, e.g. steel beads in SI): the table is mapped onto it by the "
             "exact scaling of the chain's dynamics.")] = None,
):
    """Estimate the depth (with a 90 % interval), mass ratio and type of a buried reflector."""
    from ..inversion import estimate_record, estimate_record_from_features

    if vi is None:
        raise EstimateError("--vi is required (the impulse velocity)")
    if plot is not None and signal is None:
        raise EstimateError("--plot needs a SIGNAL file")
    medium = None
    if scene is not None:
        from ..scene import Scene

        medium = Scene.from_toml(scene)
    common = dict(table=table, exponent=exponent, units=units.value, medium=medium, noise=noise,
                  posterior=posterior)
    if signal is None:
        if vr is None or tr is None:
            raise EstimateError("give a SIGNAL file, or both --vr and --tr")
        result = estimate_record_from_features(vr, tr, vi, **common)
    else:
        if vr is not None or tr is not None:
            raise EstimateError("give either a SIGNAL file or --vr/--tr, not both")
        from ..signal_io import read_signal

        result = estimate_record(read_signal(signal), vi, false_alarm=false_alarm, **common)
    if plot is not None:
        _plot(plot, result)
    if as_json:
        emit_json(result.record)
    else:
        print(result.estimate.summary())


def _plot(path, result):
    """Draw the record (in the table's units) with its estimate."""
    import matplotlib

    matplotlib.use("Agg")
    from .. import plotting

    est = result.estimate
    plotting.save_figure(plotting.signal_report(result.t, result.v, est.vi, table=result.table, estimate=est),
                         path)
