"""``minefinder estimate``: depth, reflector type and detection from a surface signal (a public contract).

::

    minefinder estimate SIGNAL [--vi 0.1] [--exponent 2.5 | --table TABLE.npz] [--json] [--plot out.png]
                        [--noise SIGMA] [--units program|si --scene MEDIUM.toml] [--false-alarm 1e-3]
                        [--medium fit|table] [--source auto|kick|striker] [--sensor auto|fit|ideal|scene]
                        [--refine]
    minefinder estimate --vr X --tr T --vi 0.1 [...]

A SIGNAL is inverted with the simulator in the loop (every object, the bottom, warnings); features
(--vr/--tr) need only the table: nothing is compiled and nothing simulated.
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from ._output import emit_json
from .options import Units
from .progress import stage_spinner
from ..base.errors import EstimateError


class Source(str, Enum):
    """The record's source (without a scene)."""

    auto = "auto"
    kick = "kick"
    striker = "striker"


class SensorModel(str, Enum):
    """How the record's sensor is read."""

    auto = "auto"
    fit = "fit"
    ideal = "ideal"
    scene = "scene"


class MediumModel(str, Enum):
    """Which medium a SIGNAL is estimated in."""

    fit = "fit"
    table = "table"


def estimate(
    signal: Annotated[Optional[Path], typer.Argument(help="Signal CSV (t,v), .npz with arrays t and v, or an "
                                                     "instrument record: .wav, or a scope CSV with "
                                                     "--time-column/--value-column.",
                                                     show_default=False)] = None,
    vi: Annotated[Optional[float], typer.Option("--vi", help="Impulse velocity (downward speed given to "
                                                            "grain 1). Optional: default -v(0), the record's "
                                                            "first sample.", show_default=False)] = None,
    exponent: Annotated[Optional[float], typer.Option(help="Contact exponent of the shipped table to use "
                                                            "(with --table: must be the table's).  [default: 2.5]",
                                                       show_default=False)] = None,
    table: Annotated[Optional[Path], typer.Option(help="Calibration table (.npz) instead of a shipped one.")]
    = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")] = False,
    plot: Annotated[Optional[Path], typer.Option(help="Draw the record, its residual, every object's and the "
                                                                "bottom's echo and the warnings (.png, .pdf, .svg).")]
    = None,
    noise: Annotated[Optional[float], typer.Option(help="Noise standard deviation of the record.")] = None,
    units: Annotated[Optional[Units], typer.Option(help="Units of the signal, --vi, --vr, --tr and --noise "
                                                        "(must match the file's declaration).  [default: the "
                                                        "file's, else program]", show_default=False)] = None,
    vr: Annotated[Optional[float], typer.Option(help="Returned leading-peak velocity (signed), measured "
                                                     "elsewhere.")] = None,
    tr: Annotated[Optional[float], typer.Option(help="Arrival time of that peak.")] = None,
    false_alarm: Annotated[float, typer.Option(help="False-alarm probability of a detection.")] = 1e-3,
    posterior: Annotated[bool, typer.Option(help="Include the depth posterior grid in --json.")] = False,
    scene: Annotated[Optional[Path], typer.Option(
        help="The record's medium (scene TOML, e.g. steel beads in SI): the table is mapped onto it by the "
             "exact scaling of the chain's dynamics.")] = None,
    time_column: Annotated[Optional[str], typer.Option(
        help="Record: name of the time column of a scope CSV (default: the first column).")] = None,
    value_column: Annotated[Optional[str], typer.Option(
        help="Record: name of the value column of a scope CSV (default: v, else the second column); a "
             "WAV's channel number.")] = None,
    scale: Annotated[Optional[float], typer.Option(
        help="Record: velocity per volt (per full scale for PCM WAV) in --units; negative for inverted "
             "polarity.  [default: 1]", show_default=False)] = None,
    medium_model: Annotated[Optional[MediumModel], typer.Option(
        "--medium", help="fit: fit the record's stiffness scale, contact damping and impulse to its head wave (the first "
             "time unit) and estimate in that medium, detecting against the medium's own clutter and widening "
             "the depth intervals by the medium's uncertainty (--json gains a medium block); table: assume the "
             "table's medium exactly. --scene fixes the medium and implies table.  [default: fit; table with "
             "--scene]", show_default=False)] = None,
    trigger: Annotated[Optional[str], typer.Option(
        metavar="<auto|TIME>", help="Record: the impulse's time in the file's time base, or auto to find it; "
                                    "earlier samples give the offset (removed) and are dropped. Needed when "
                                    "the record does not start at the impulse.")] = None,
    source: Annotated[Source, typer.Option(
        help="The record's source when no --scene describes it: kick (the paper's: a record that starts at rest is "
             "refused), striker (a striker's mass and speed fitted to the head wave; --json gains a source block; "
             "read in the table's medium), auto: a striker when the record starts at rest.")] = Source.auto,
    sensor: Annotated[SensorModel, typer.Option(
        help="The record's sensor: fit (a velocity sensor's 2nd-order Butterworth cutoff, delay and gain fitted "
             "to the head wave, the gain only with --vi: without, --vi's fitted value carries it; --json gains a "
             "sensor block; read in the table's medium), ideal (the paper's), scene (--scene's), auto: --scene's "
             "when given, else the fitted sensor when a record that starts at rest shows a response that explains "
             "its head wave better than the ideal sensor and a striker.")] = SensorModel.auto,
    refine: Annotated[bool, typer.Option(
        "--refine", help="Then refine every object's depth and mass and the medium's stiffness scale, damping and "
                         "impulse jointly by least squares with the simulator in the loop (seconds per record); "
                         "prints the refined values and the misfit (--json gains a refinement block).")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress display (shown on a terminal's stderr "
                                                              "when the estimate runs over a second).")] = False,
):
    """Estimate the depth (with a 90 % interval), mass ratio and type of a buried reflector."""
    if signal is None and vr is None and tr is None:
        raise EstimateError("nothing to estimate: give a SIGNAL file (the record), or the echo's --vr and --tr "
                            "with --vi")
    if vi is None and signal is None:
        raise EstimateError("--vi is required with --vr/--tr (the impulse velocity)")
    if plot is not None and signal is None:
        raise EstimateError("--plot needs a SIGNAL file")
    if refine and signal is None:
        raise EstimateError("--refine needs a SIGNAL file (it fits the waveform)")
    from ..base.validate import number

    # magnitudes before any arithmetic: below 1e-12 no noise model holds; above 1e100 squares overflow
    number(false_alarm, "false-alarm probability", error=EstimateError, minimum=1e-12, maximum=1.0,
           strict_max=True, parameter="false_alarm")
    for value, name in ((noise, "noise"), (vr, "vr"), (tr, "tr")):
        if value is not None:
            number(value, name, error=EstimateError, minimum=-1e100, maximum=1e100, parameter=name)
    from ..base.atomic import check_outputs

    # every output before any work (--json goes to stdout): never an input, never a link, its directory exists
    check_outputs({"plot": plot}, {"signal": signal, "table": table, "scene": scene})
    medium = None
    if scene is not None:
        from ..scene.schema import Scene

        medium = Scene.from_toml(scene)
    if table is not None and exponent is not None:   # an explicit exponent must be the table's
        from ..tables.format import resolve_table

        resolve_table(table, exponent)
    with stage_spinner(not quiet) as progress:
        result, refinement = _estimate(signal, vi, table, exponent, noise, units, vr, tr, false_alarm, posterior,
                                       medium, time_column, value_column, scale, medium_model, trigger, refine,
                                       progress, source.value, sensor.value)
    if plot is not None:
        _plot(plot, result)
    if as_json:
        emit_json(dict(result.record, refinement=refinement.to_dict() if refinement else None) if refine
                  else result.record)
    else:
        _print_text(result, refinement, refine)


def _estimate(signal, vi, table, exponent, noise, units, vr, tr, false_alarm, posterior, medium, time_column,
              value_column, scale, medium_model, trigger, refine, progress, source="auto", sensor="auto"):
    """(RecordEstimate, Refinement or None) of the command's arguments, checked already."""
    from ..inversion import estimate_record, estimate_record_from_features

    uv = units.value if units is not None else None
    common = dict(table=table, exponent=exponent, units=uv or "program", medium=medium, noise=noise,
                  posterior=posterior)
    if signal is None:
        if medium_model is MediumModel.fit:
            raise EstimateError("--medium fit needs a SIGNAL file (the medium is fitted to its head wave)")
        if vr is None or tr is None:
            raise EstimateError("give a SIGNAL file, or both --vr and --tr")
        common["exponent"] = 2.5 if exponent is None else exponent
        result = estimate_record_from_features(vr, tr, vi, **common)
    else:
        if vr is not None or tr is not None:
            raise EstimateError("give either a SIGNAL file or --vr/--tr, not both")
        record = _read(signal, uv, time_column, value_column, scale, trigger)
        common["units"] = uv or getattr(record, "units", None) or "program"
        model = (medium_model or (MediumModel.table if medium is not None else MediumModel.fit)).value
        result = estimate_record(record, vi, false_alarm=false_alarm, medium_model=model, progress=progress,
                                 source=source, sensor=sensor, **common)
    refinement = None
    if refine:
        from ..inversion.refine import refine_record
        from ..inversion.result import report_stage

        if result.refinement is None:
            report_stage(progress, 2)
        refinement = result.refinement or refine_record(result, noise=noise)
    return result, refinement


def _print_text(result, refinement, refine: bool) -> None:
    """The text output: the estimate in the record's units (as in --json), its warnings and notes."""
    print(result.summary())
    if refine:
        print(refinement.summary() if refinement else "full-waveform refinement: no object to refine")


def _read(path, units, time_column, value_column, scale, trigger):
    """The signal file, or an instrument record when it is a WAV or any record option is given."""
    if path.suffix.lower() != ".wav" and all(x is None for x in (time_column, value_column, scale, trigger)):
        from ..io.signal import read_signal

        return read_signal(path, units=units)
    from ..io.records import read_record
    from ._output import err

    signal, info = read_record(path, time_column=time_column, value_column=value_column, scale=scale,
                               trigger=_trigger(trigger), units=units or "program")
    err(info.describe())
    _check_polarity(info, scale)
    return signal


def _trigger(text: str | None):
    """``--trigger``: None, "auto", or a time (float) in the record's time unit."""
    if text is None or text.strip().lower() == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise EstimateError(f"--trigger must be auto or a time in the record's time unit, got {text!r}",
                            parameter="trigger") from None


def _check_polarity(info, scale: float | None) -> None:
    """Refuse a record whose impulse points up after ``--scale``: the impulse is a downward kick (v < 0), so
    an upward one means the sensor's sign is the other way round."""
    if info.impulse_velocity > 0:
        given = 1.0 if scale is None else scale
        raise EstimateError(f"the record's impulse is upward (v = {info.impulse_velocity:+.3g} at t = "
                            f"{info.trigger_time:.6g}) after scaling by {given:g}: the sign looks inverted "
                            f"(the impulse is a downward kick, v < 0); try --scale {-given:g}", parameter="scale")


def _plot(path, result):
    """Draw the record (in the table's units) with its estimate."""
    import matplotlib

    matplotlib.use("Agg")
    from .. import plotting

    m = result.mapping
    if m.units == "si":     # the record's own units: milliseconds and metres per second
        scales = dict(time_scale=1e3 / m.time_factor, time_label="time t (ms)", velocity_scale=1.0 / m.velocity_factor,
                      velocity_label="velocity of grain 1, up > 0 (m/s)")
    elif m.time_factor != 1.0 or m.velocity_factor != 1.0:
        scales = dict(time_scale=1.0 / m.time_factor, time_label="time t (the record's program units)",
                      velocity_scale=1.0 / m.velocity_factor,
                      velocity_label="velocity of grain 1, up > 0 (the record's program units)")
    else:
        scales = {}
    est = result.estimate
    plotting.save_figure(plotting.estimate_record_figure(result.t, result.v, est, fitted=fitted_curve(est), **scales),
                         path)


def fitted_curve(est):
    """The estimate's fitted model on its record's samples (simulated here, so the figure only draws), or None
    when nothing was fitted."""
    model = est.curves.get("model")
    if model is None or not (est.echoes or est.bottom is not None):
        return None
    return model() if callable(model) else model
