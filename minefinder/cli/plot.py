"""``minefinder plot``: pictures of signals, tables and snapshots.

The drawing lives in :mod:`minefinder.plotting`; this module parses options, validates inputs (bad input
raises the typed errors of :mod:`minefinder.base.errors`, which the CLI prints as one line with exit code 2) and
saves through the Agg backend. matplotlib, numba and scipy are imported inside the commands only, so
``minefinder --help`` stays instant.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from ._output import emit_json, err
from ..base.validate import positive
from ..base.errors import MinefinderError, SignalError

plot_app = typer.Typer(help="Pictures: a signal with its estimate, a table's laws, snapshots of the chain.",
                       no_args_is_help=True, add_completion=False, rich_markup_mode=None)

OutOpt = Annotated[Path, typer.Option("--out", "-o", help="Picture to write (.png, .pdf, .svg).",
                                      show_default=False)]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print a JSON summary on stdout.")]


def _agg():
    """Select the non-interactive Agg backend before pyplot is imported (no display needed)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    from .. import plotting

    return plotting


def _check_out(out: Path, inputs: dict) -> None:
    """Refuse, before any work, an output path that cannot be written or that names one of the command's
    ``inputs`` (parameter name → path or None): a figure never replaces what it was drawn from."""
    from ..base.atomic import check_outputs

    check_outputs({"out": out}, inputs)      # an input, a symbolic link, a missing directory
    out = Path(out)
    if out.is_dir():
        raise MinefinderError(f"--out {str(out)!r} is a directory")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise MinefinderError(f"cannot write {str(out)!r}: directory {str(parent)!r} does not exist")
    fmt = out.suffix.lower().lstrip(".")
    if fmt not in ("png", "pdf", "svg", "jpg", "jpeg", "eps", "ps", "tif", "tiff", "webp"):
        raise MinefinderError(f"cannot write a figure to {str(out)!r}: unknown format "
                              f"{fmt or '(no suffix)'!r} (use .png, .pdf or .svg)")


def parse_times(text: str | None) -> list[float] | None:
    """``"1,2,4"`` → ``[1.0, 2.0, 4.0]``; a malformed list is a :class:`SignalError`."""
    if text is None:
        return None
    try:
        times = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise SignalError(f"--times: cannot parse {text!r} (use comma-separated times, e.g. 1,2,4)") from None
    if not times or not all(math.isfinite(x) for x in times):
        raise SignalError(f"--times: no finite times in {text!r}")
    return times


def parse_grains(text: str | None, n: int) -> tuple[int, int] | None:
    """``"1:600"`` → ``(1, 600)`` within a chain of ``n`` grains."""
    if text is None:
        return None
    try:
        lo, hi = (int(x) for x in text.split(":"))
    except ValueError:
        raise SignalError(f"--grains: cannot parse {text!r} (use first:last, e.g. 1:600)") from None
    if not 1 <= lo < hi <= n:
        raise SignalError(f"--grains {text!r}: need 1 <= first < last <= {n}")
    return lo, hi


@plot_app.command("signal")
def plot_signal_cmd(
    signal_path: Annotated[Path, typer.Argument(help="Surface signal (CSV t,v or NPZ).", show_default=False)],
    out: OutOpt,
    vi: Annotated[Optional[float], typer.Option("--vi", help="Impulse velocity of the record (program units). "
                                                "Optional: default -v(0), the record's first sample.",
                                                show_default=False)] = None,
    with_estimate: Annotated[bool, typer.Option("--estimate", help="Estimate and add the pristine response, the "
                                                "residual with every object's and the bottom's echo, and the "
                                                "warnings (needs a table).")] = False,
    exponent: Annotated[Optional[float], typer.Option(help="Contact exponent of the shipped table (with "
                                                            "--table: must be the table's).  [default: 2.5]",
                                                       show_default=False)] = None,
    table: Annotated[Optional[Path], typer.Option(help="Calibration table (default: the shipped one).")] = None,
    noise: Annotated[Optional[float], typer.Option(help="Noise σ of the record (default: estimated).")] = None,
    truth: Annotated[Optional[float], typer.Option(help="True depth to mark (synthetic records).")] = None,
    as_json: JsonOpt = False,
):
    """Plot a surface signal; with --estimate also its residual, every object and the bottom found in it."""
    from ..io.signal import as_signal, read_signal

    _check_out(out, {"signal_path": signal_path, "table": table})
    if vi is not None:
        positive(vi, "--vi", parameter="vi")
    sig = as_signal(read_signal(signal_path))     # the inversion's checks: values whose squares overflow cannot be drawn
    summary = {"out": str(out), "signal": str(signal_path), "samples": len(sig)}
    if vi is None:
        # The record starts at the impulse: grain 1 moves down at vi, so v(0) = -vi.
        vi = -float(sig.v[0])
        if not vi > 0:
            raise SignalError(f"the first sample of {str(signal_path)!r} is v(0) = {-vi:g}, not a downward "
                              "impulse; give --vi")
        summary["vi_from"] = "record: -v(0)"
    summary["vi"] = vi
    if with_estimate:
        if sig.units != "program":
            raise SignalError(f"{str(signal_path)!r} is in {sig.units} units; --estimate reads program units "
                              f"(for SI records: minefinder estimate SIGNAL --units si [--scene MEDIUM.toml] "
                              f"--plot fig.png)")
        plotting = _agg()
        if table is not None and exponent is not None:   # an explicit exponent must be the table's
            from ..tables.format import resolve_table

            resolve_table(table, exponent)
        tab = plotting.as_table(table, 2.5 if exponent is None else exponent)
        from ..inversion import estimate
        from .estimate import fitted_curve

        est = estimate(sig, vi, table=tab, noise=noise)
        # the figure draws the estimate's own chain: its pristine response, fitted model, objects and bottom
        fig = plotting.estimate_record_figure(sig.t, sig.v, est, fitted=fitted_curve(est),
                                              truth=None if truth is None else [truth],
                                              title=f"{signal_path.name}: vᵢ = {est.vi:.4g}, contact exponent "
                                                    f"n = {est.exponent:g} — {plotting.status_line(est)}")
        summary["estimate"] = est.to_dict()
    else:
        plotting = _agg()
        ax = plotting.plot_signal(sig.t, sig.v, title=f"surface signal {signal_path.name}")
        if sig.units == "si":
            ax.set_xlabel("time t (s)")
            ax.set_ylabel("velocity of grain 1, up > 0 (m/s)")
        fig = ax.figure
    plotting.save_figure(fig, out)
    if as_json:
        emit_json(summary)
    else:
        err(f"wrote {out}")


@plot_app.command("table")
def plot_table_cmd(
    table_path: Annotated[Optional[Path], typer.Argument(help="Calibration table (.npz); default: the shipped "
                                                         "table for --exponent.", show_default=False)] = None,
    out: OutOpt = ...,
    exponent: Annotated[float, typer.Option(help="Contact exponent of the shipped table.")] = 2.5,
    as_json: JsonOpt = False,
):
    """Plot a table's power laws (fits with 95 % confidence bands) and their local slopes against depth."""
    _check_out(out, {"table_path": table_path})
    plotting = _agg()
    tab = plotting.as_table(table_path, exponent)
    plotting.save_figure(plotting.table_report(tab), out)
    if as_json:
        laws = tab.laws
        emit_json({"out": str(out), "exponent": tab.exponent,
                   **{k: getattr(laws, k) for k in ("alpha", "alpha_ci", "beta", "beta_ci", "alpha_plus_beta",
                                                    "alpha_plus_beta_ci")}})
    else:
        err(f"wrote {out}")


@plot_app.command("snapshots")
def plot_snapshots_cmd(
    snap_path: Annotated[Path, typer.Argument(help="Snapshots archive of `simulate --snapshots`.",
                                              show_default=False)],
    out: OutOpt,
    times: Annotated[Optional[str], typer.Option(help="Comma-separated times to draw (the nearest "
                                                 "snapshot each, named on the figure when it differs); default "
                                                 "six over the record.")] = None,
    grains: Annotated[Optional[str], typer.Option(help="Grain range first:last (default all).")] = None,
    downward: Annotated[bool, typer.Option(help="Draw the downward velocity −v (the paper's Fig. 1a).")] = False,
    as_json: JsonOpt = False,
):
    """Plot the velocity waveform down the chain at chosen times."""
    _check_out(out, {"snap_path": snap_path})
    from ..io.snapshots import read_snapshots

    snaps = read_snapshots(snap_path)
    wanted = parse_times(times)
    rng = parse_grains(grains, snaps["v"].shape[1])
    plotting = _agg()
    idx = plotting.snapshot_times(snaps["t"], wanted)
    ax = plotting.plot_snapshots(snaps["t"], snaps["v"], times=wanted, grains=rng, downward=downward,
                                 impurities=snaps["impurities"], title=f"velocity down the chain ({snap_path.name})")
    plotting.save_figure(ax.figure, out)
    note = plotting.drawn_times_note(snaps["t"], wanted, idx)
    if as_json:
        emit_json({"out": str(out), "times": [float(snaps["t"][i]) for i in idx], "times_asked": wanted})
    else:
        if note:
            err(f"note: {note}")
        err(f"wrote {out}")
