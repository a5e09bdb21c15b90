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
    import numpy as np

    from .. import inversion
    from ..units import PROGRAM

    if vi is None:
        raise EstimateError("--vi is required (the impulse velocity)")
    si = units is Units.si
    table_obj = _load_table(table, exponent)
    medium = None
    if scene is not None:
        from ..scene import Scene

        medium = Scene.from_toml(scene)
        if (medium.units == "si") != si:
            raise EstimateError(f"--units {units.value} does not match the scene's units = {medium.units!r}")
        ft, fv = _medium_factors(medium, table_obj)
    elif si:
        ft, fv = 1.0 / PROGRAM.time_s, 1.0 / PROGRAM.velocity_m_s
    else:
        ft, fv = 1.0, 1.0

    def to_prog_v(x):
        return x * fv

    def to_prog_t(x):
        return x * ft

    vi_p = to_prog_v(vi)
    sig = None
    if signal is None:
        if vr is None or tr is None:
            raise EstimateError("give a SIGNAL file, or both --vr and --tr")
        est = inversion.estimate_from_features(to_prog_v(vr), to_prog_t(tr), vi_p, table=table_obj,
                                               velocity_sigma=to_prog_v(noise) if noise is not None else None)
    else:
        if vr is not None or tr is not None:
            raise EstimateError("give either a SIGNAL file or --vr/--tr, not both")
        from ..signal_io import read_signal

        sig = read_signal(signal)
        t = np.asarray(sig.t, dtype=float)
        v = np.asarray(sig.v, dtype=float)
        if sig.units == "si" and not si:
            raise EstimateError(f"signal file {str(signal)!r} is in SI units: pass --units si")
        t, v = to_prog_t(t), to_prog_v(v)
        est = inversion.estimate((t, v), vi_p, table=table_obj,
                                 noise=to_prog_v(noise) if noise is not None else None, false_alarm=false_alarm)
    out = est.to_dict(posterior=posterior)
    out = _from_table_units(out, ft, fv)
    if medium is not None and est.depth is not None:
        out["depth_m"] = medium.depth_in_metres(est.depth)
        out["depth_m_interval"] = [medium.depth_in_metres(x) for x in est.depth_interval]
    out["units"] = units.value
    if plot is not None:
        if sig is None:
            raise EstimateError("--plot needs a SIGNAL file")
        _plot(plot, t, v, est, table_obj)
    if as_json:
        emit_json(out)
    else:
        print(est.summary())


def _load_table(path, exponent):
    from ..tables import load_default_table, load_table

    return load_table(path) if path is not None else load_default_table(exponent)


def _medium_factors(medium, table):
    """Factors (time, velocity) taking the medium's numbers to the table's medium (exact chain scaling)."""
    src, dst = medium.scales(), table.base_scene.scales()
    if medium.chain.exponent != table.base_scene.chain.exponent:
        raise EstimateError(f"the scene's exponent {medium.chain.exponent:g} differs from the table's "
                            f"{table.base_scene.chain.exponent:g}")
    return dst.time / src.time, dst.velocity / src.velocity


def _from_table_units(d: dict, ft: float, fv: float) -> dict:
    """Express the time and velocity fields of an estimate's dict in the record's units."""
    for k in ("peak_velocity", "peak_velocity_sigma", "noise_sigma", "vi"):
        if d.get(k) is not None:
            d[k] = d[k] / fv
    for k in ("arrival_time", "arrival_time_sigma"):
        if d.get(k) is not None:
            d[k] = d[k] / ft
    return d


def _plot(path, t, v, est, table):
    import matplotlib

    matplotlib.use("Agg")
    from .. import plotting

    plotting.save_figure(plotting.signal_report(t, v, est.vi, table=table, estimate=est), path)
