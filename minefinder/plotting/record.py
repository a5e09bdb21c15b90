"""Pictures of a surface signal and of an estimate made from it: the record, the echo, the depth posterior."""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import SignalError
from ..echo.noise import robust_sigma
from ._style import DEPTH_LABEL, TIME_LABEL, VELOCITY_LABEL, axes_or_new

def _echo_scale(signal_max, echo_max):
    """Power of ten that makes an echo about as tall as a fifth of the signal (1 if it already is)."""
    if echo_max <= 0 or signal_max <= 0 or echo_max >= 0.05 * signal_max:
        return 1.0
    return 10.0 ** math.floor(math.log10(0.2 * signal_max / echo_max))


def plot_signal(t, v, pristine=None, echo=None, estimate=None, ax=None, *, echo_scale=None, truth=None,
                yscale="symlog", title=None):
    """The surface signal with the pristine response, the echo and the detected arrival.

    Parameters
    ----------
    t, v : array_like, shape (M,)
        Sample times and top-grain velocity (program units, positive upward).
    pristine : array_like, shape (M,), optional
        The pristine chain's response (dashed).
    echo : array_like, shape (M,), optional
        ``v - pristine`` (or any echo); drawn scaled by ``echo_scale``.
    estimate : minefinder.inversion.Estimate, optional
        Marks the fitted leading-peak arrival and the estimate's depth in the legend.
    echo_scale : float, optional
        Factor the echo is drawn with; default: a power of ten chosen so it is visible beside the signal
        (only with ``yscale="linear"``; on the symlog scale it is drawn as is).
    truth : float, optional
        True depth, quoted in the legend.
    yscale : {"symlog", "linear"}
        The record spans the impulse (``vᵢ``) and echoes 10–1000 times smaller: symlog shows both.
    title : str, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = axes_or_new(ax)
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    ax.plot(t, v, color="k", lw=0.9, label="surface signal")
    if pristine is not None:
        ax.plot(t, np.asarray(pristine, dtype=float), color="0.55", lw=1.2, ls="--", label="pristine response")
    if echo is not None:
        echo = np.asarray(echo, dtype=float)
        if echo_scale is None:
            echo_scale = 1.0 if yscale == "symlog" else _echo_scale(np.max(np.abs(v)), np.max(np.abs(echo)))
        lab = "echo = signal − pristine" + ("" if echo_scale == 1 else f" (×{echo_scale:g})")
        ax.plot(t, echo * echo_scale, color="tab:red", lw=1.0, alpha=0.85, label=lab)
    if yscale == "symlog":
        floor = _noise_floor(v if echo is None else echo)
        top = float(np.nanmax(np.abs(v)))
        # a noisy record leaves less than two decades above its noise: a linear scale then shows more
        if floor < 0.02 * top:
            ax.set_yscale("symlog", linthresh=floor, linscale=0.8)
            _symlog_ticks(ax, floor, top)
    _mark_arrival(ax, estimate, truth)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(VELOCITY_LABEL)
    ax.axhline(0, color="0.8", lw=0.6, zorder=0)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    if title:
        ax.set_title(title)
    return ax


def _noise_floor(y):
    """A symlog linear threshold: above the record's noise (5 σ, robust), at least 1e-4 of its largest value."""
    a = np.asarray(y, dtype=float)
    a = a[np.isfinite(a)]
    top = float(np.max(np.abs(a))) if a.size else 0.0
    if top == 0:
        return 1e-6
    sigma = robust_sigma(a)
    return float(max(5.0 * sigma, top * 1e-4))


def _symlog_ticks(ax, linthresh, top):
    """Decade ticks ±10^k above ``linthresh`` and 0 (matplotlib's default crowds the linear band)."""
    k0 = math.ceil(math.log10(linthresh) + 0.3)
    k1 = math.ceil(math.log10(top))
    from matplotlib import ticker

    dec = [10.0**k for k in range(k0, k1 + 1)]
    ax.set_yticks([-x for x in reversed(dec)] + [0.0] + dec)
    ax.yaxis.set_major_formatter(ticker.FuncFormatter(
        lambda y, _: "0" if y == 0 else f"{'−' if y < 0 else ''}$10^{{{round(math.log10(abs(y)))}}}$"))
    ax.yaxis.set_minor_locator(ticker.NullLocator())


def _mark_arrival(ax, estimate, truth=None):
    if estimate is None:
        return
    if estimate.detected and estimate.arrival_time is not None:
        lab = f"detected arrival t = {estimate.arrival_time:.3f}"
        if estimate.depth is not None:
            lo, hi = estimate.depth_interval
            lab += f"\n→ depth {estimate.depth:.1f} [{lo:.1f}, {hi:.1f}] (90 %)"
        if truth is not None:
            lab += f"; true {truth:g}"
        ax.axvline(estimate.arrival_time, color="tab:blue", lw=1.0, ls=":", label=lab)
    else:
        ax.text(0.02, 0.04, status_line(estimate), transform=ax.transAxes, fontsize=8, color="tab:blue")


def plot_echo(t, echo, estimate=None, model=None, ax=None, *, window=None, truth=None, title=None):
    """The echo around its arrival with the table's model echo, the arrival and its depth interval in time.

    Parameters
    ----------
    t, echo : array_like, shape (M,)
        Sample times and echo (signal minus pristine response).
    estimate : Estimate, optional
        The detection to mark. With ``model`` its fitted echo is overlaid and its depth interval is drawn as
        the band of arrival times it corresponds to.
    model : minefinder.tables.model.TableModel, optional
        ``table_model(table)`` of the table the estimate used.
    window : (float, float), optional
        Time range shown; default: 1.5 time units before to 2.5 after the arrival (the whole record without
        a detection).
    truth : float, optional
        True depth: its model arrival time is marked.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = axes_or_new(ax)
    t = np.asarray(t, dtype=float)
    echo = np.asarray(echo, dtype=float)
    if window is not None and not window[0] < window[1]:
        raise SignalError(f"echo window {window} is empty")
    detected = estimate is not None and estimate.detected and estimate.arrival_time is not None
    if window is None:
        window = (estimate.arrival_time - 2.0, estimate.arrival_time + 2.5) if detected else (t[0], t[-1])
    sel = (t >= window[0]) & (t <= window[1])
    ax.plot(t[sel], echo[sel], color="tab:red", lw=0.9, label="echo = signal − pristine")
    if detected and model is not None and estimate.depth is not None:
        vi = estimate.vi
        fit = model.echo(vi, estimate.depth, estimate.mass_ratio, t[sel])
        ax.plot(t[sel], fit, color="tab:blue", lw=1.3, alpha=0.8,
                label=f"table echo, depth {estimate.depth:.1f}, mass ratio {estimate.mass_ratio:.2f}")
        lo, hi = estimate.depth_interval
        t_lo, _ = model.features(vi, lo, estimate.mass_ratio)
        t_hi, _ = model.features(vi, hi, estimate.mass_ratio)
        ax.axvspan(float(t_lo), float(t_hi), color="tab:blue", alpha=0.18, lw=0,
                   label=f"90 % depth interval [{lo:.1f}, {hi:.1f}] as arrival time")
        if truth is not None:
            t_true, _ = model.features(vi, truth, estimate.mass_ratio)
            ax.axvline(float(t_true), color="tab:green", lw=1.0, ls="--", label=f"true depth {truth:g}")
    if detected:
        ax.plot([estimate.arrival_time], [estimate.peak_velocity], "o", ms=6, mfc="none", mec="tab:blue",
                label=f"leading peak v_r = {estimate.peak_velocity:+.3e} at t = {estimate.arrival_time:.3f}")
    if estimate is not None and estimate.noise_sigma > 0:
        ax.axhspan(-2 * estimate.noise_sigma, 2 * estimate.noise_sigma, color="0.85", lw=0, zorder=0,
                   label=f"±2σ noise (σ = {estimate.noise_sigma:.2g})")
    if estimate is not None and not detected:
        ax.text(0.02, 0.04, status_line(estimate), transform=ax.transAxes, fontsize=8)
    ax.axhline(0, color="0.7", lw=0.6, zorder=0)
    ax.set_xlim(*window)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("echo velocity (program units)")
    # room below the echo for the legend, so it hides neither the leading peak nor the fit
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo - 0.45 * (hi - lo), hi)
    ax.legend(loc="lower left", fontsize=7, framealpha=0.9)
    if title:
        ax.set_title(title)
    return ax


def plot_posterior(estimate, ax=None, *, truth=None, title=None):
    """Posterior density of the depth with its median, 90 % interval and the power-law depth.

    Parameters
    ----------
    estimate : minefinder.inversion.Estimate
    truth : float, optional
        True depth (green line).

    Returns
    -------
    matplotlib.axes.Axes
        With a note instead of a curve when the estimate has no posterior (nothing detected, no fit).
    """
    ax = axes_or_new(ax)
    ax.set_xlabel(DEPTH_LABEL)
    ax.set_ylabel("posterior density (1/grain)")
    if title:
        ax.set_title(title)
    if estimate is None or estimate.posterior_depth is None or estimate.depth is None:
        why = "no echo detected" if estimate is None or not estimate.detected else (estimate.message or "no depth")
        ax.text(0.5, 0.5, f"no posterior: {why}", transform=ax.transAxes, ha="center", va="center")
        ax.set_yticks([])
        return ax
    d = np.asarray(estimate.posterior_depth, dtype=float)
    p = np.asarray(estimate.posterior_pdf, dtype=float)
    lo, hi = estimate.depth_interval
    ax.plot(d, p, color="tab:blue", lw=1.4, label="posterior")
    inside = (d >= lo) & (d <= hi)
    ax.fill_between(d[inside], p[inside], color="tab:blue", alpha=0.25, lw=0,
                    label=f"90 % interval [{lo:.2f}, {hi:.2f}]")
    ax.axvline(estimate.depth, color="tab:blue", lw=1.0, label=f"median {estimate.depth:.2f}")
    if truth is not None:
        ax.axvline(truth, color="tab:green", lw=1.2, ls="--", label=f"true depth {truth:g}")
    span = max(hi - lo, 1.0)
    left, right = min(lo, truth if truth is not None else lo) - 2 * span, \
        max(hi, truth if truth is not None else hi) + 2 * span
    pl = estimate.depth_powerlaw
    if pl is not None and math.isfinite(pl):
        if left - 10 * span < pl < right + 10 * span:
            left, right = min(left, pl - span), max(right, pl + span)
            ax.axvline(pl, color="tab:orange", lw=1.0, ls="-.", label=f"paper's power law: {pl:.1f}")
        else:   # far off: say so in the legend rather than squash the posterior
            ax.plot([], [], " ", label=f"paper's amplitude-only\npower law: {pl:.1f} (off scale)")
    ax.set_xlim(max(left, d[0] - span), min(right, d[-1] + span))
    ax.set_ylim(bottom=0)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    return ax


def status_line(estimate) -> str:
    """What the figure says about detection: the objects found, or why none is reported (the statistic
    compared with its threshold the right way round)."""
    z, th = estimate.detection_statistic, estimate.detection_threshold
    if estimate.echoes:
        parts = [f"{len(estimate.echoes)} object{'s' if len(estimate.echoes) > 1 else ''} detected "
                 f"(statistic {z:.2f} > {th:.2f})"]
        if not estimate.converged:
            parts.append("fit not fully converged: see the warnings")
        return "; ".join(parts)
    if estimate.detected:
        head = f"echo detected (statistic {z:.2f} > {th:.2f})"
        if estimate.depth is not None:
            return head + f", depth {estimate.depth:.1f}"
        return head + f", no depth: {estimate.message or 'see the warnings'}"
    if z > th:
        return (f"no object reported: the statistic {z:.2f} exceeds {th:.2f}, but no object's fit confirmed it "
                "(see the notes)")
    return f"no echo detected (statistic {z:.2f} < {th:.2f})"


def grains_text(n) -> str:
    """``"1 grain"``, ``"5 grains"``."""
    return f"{n} grain" if n == 1 else f"{n} grains"


def _unit_of(label: str) -> str:
    """The unit a label ends with, ``"time t (ms)"`` → ``"ms"``; empty for the program units."""
    if not label.rstrip().endswith(")") or "(" not in label:
        return ""
    unit = label.rstrip()[label.rfind("(") + 1:-1].split(",")[0].strip()
    return "" if "program units" in unit else unit


def _fit_label(label: str, width: int = 34) -> str:
    """An axis label broken before its units when it is longer than ``width`` characters, so that it fits
    beside an axes of the figure's height."""
    cut = label.rfind(" (")
    return label if len(label) <= width or cut <= 0 else label[:cut] + "\n" + label[cut + 1:]


def _mark_multiples(a, b, times, time_scale, color, whose):
    """Vertical lines at the surface multiples' arrivals ``times`` on both axes, one legend entry."""
    for i, tm in enumerate(times):
        for ax in (a, b):
            ax.axvline(tm * time_scale, color=color, lw=0.9, ls=(0, (1, 4)), alpha=0.9,
                       label=f"surface multiple(s) of {whose}" if (ax is a and i == 0) else None)


#: Legend entries per column beside one axes of the estimate figure (more go into further columns).
_LEGEND_ROWS = 9


def estimate_record_figure(t, v, estimate, *, pristine=None, fitted=None, time_scale=1.0, time_label=TIME_LABEL,
                           velocity_scale=1.0, velocity_label=VELOCITY_LABEL, truth=None, title=None, fig=None):
    """The figure of an estimate: the record and its residual with every object's echo, the bottom's and their
    surface multiples marked, and the status, warnings and notes.

    Top: the record (symlog) with the pristine response the estimate subtracted. Middle: the record minus
    that pristine response, with the fitted model's echoes when ``fitted`` is given (objects, bottom, and their
    surface multiples and codas, which the simulator holds). Each object's arrival and the bottom's are drawn
    as vertical lines, and so is every surface multiple within the record (sparse dots). Everything marked
    comes from ``estimate`` (its own chain: medium, grain count and bottom), nothing from a table's chain.
    Legends stand beside the axes (they never cover data); the status line, the warnings and the notes fill a
    text panel at the bottom. The figure computes nothing: it draws what it is handed.

    Parameters
    ----------
    t, v : array_like, shape (M,)
        The record in the table's units (as :class:`~minefinder.inversion.RecordEstimate` holds it), the one
        the estimate was made from.
    estimate : minefinder.inversion.Estimate
    pristine : array_like, shape (M,), optional
        The pristine response subtracted from the record; default ``estimate.curves["pristine"]``, the
        response of the estimate's own model chain. NaN where unknown.
    fitted : array_like, shape (M,), optional
        The fitted model's record on the same samples (e.g. ``estimate.curves["model"]()``, which simulates
        it); without it the residual is drawn alone.
    time_scale, velocity_scale : float
        Factors from the table's units to the units drawn (e.g. to milliseconds and m/s for an SI record).
    time_label, velocity_label : str
        Axis labels, their units in parentheses at the end; every time and velocity the figure quotes is in
        those units.
    truth : sequence of float, optional
        True object depths (synthetic records), quoted in the legend.
    title : str, optional
    fig : matplotlib.figure.Figure, optional
        Drawn into (its size is kept; a long text panel then gets smaller type).

    Returns
    -------
    matplotlib.figure.Figure
        Three axes: record, residual, text.

    Raises
    ------
    SignalError
        ``t``, ``v``, ``pristine`` or ``fitted`` of different shapes (a pristine response or model of another
        record).
    """
    import textwrap

    from ._style import legend_outside

    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    if v.shape != t.shape:
        raise SignalError(f"signal and time arrays differ in shape: {t.shape}, {v.shape}")
    if pristine is None:
        pristine = estimate.curves.get("pristine")
    for name, curve in (("pristine", pristine), ("fitted", fitted)):
        if curve is not None and np.shape(curve) != t.shape:
            raise SignalError(f"the {name} curve has shape {np.shape(curve)}, the record {t.shape}: it belongs to "
                              "another record", parameter=name)
    t_unit, v_unit = _unit_of(time_label), _unit_of(velocity_label)
    t_suffix, v_suffix = (f" {t_unit}" if t_unit else ""), (f" {v_unit}" if v_unit else "")
    lines = _text_lines(estimate, fitted is not None, time_scale, velocity_scale, t_unit, v_unit)
    wrapped = "\n".join(textwrap.fill(x, 150, subsequent_indent="    ") for x in lines)
    n_lines = wrapped.count("\n") + 1
    if fig is None:
        import matplotlib.pyplot as plt

        # the text panel grows with its lines (every warning is printed, in readable type)
        fig = plt.figure(figsize=(12, 7.2 + 0.14 * n_lines), layout="constrained")
        text_height = 0.14 * n_lines + 0.3
    else:
        text_height = 1.4
    gs = fig.add_gridspec(3, 1, height_ratios=(3, 3, 3 * text_height / 3.1))
    a, b, c = fig.add_subplot(gs[0]), fig.add_subplot(gs[1]), fig.add_subplot(gs[2])
    ts, vs = t * time_scale, v * velocity_scale
    a.plot(ts, vs, color="k", lw=0.9, label="record")
    if pristine is not None:
        p = np.asarray(pristine, dtype=float) * velocity_scale
        a.plot(ts, p, color="0.55", lw=1.1, ls="--", label="pristine response (the estimate's model)")
        b.plot(ts, vs - p, color="k", lw=0.8, label="record − pristine")
        if fitted is not None:
            b.plot(ts, np.asarray(fitted, dtype=float) * velocity_scale - p, color="tab:red", lw=0.9, alpha=0.8,
                   label="fitted model − pristine")
    else:
        b.text(0.5, 0.5, "no pristine response to subtract", transform=b.transAxes, ha="center")
    floor = _noise_floor(vs)
    top = float(np.nanmax(np.abs(vs))) if vs.size else 0.0
    if 0 < floor < 0.02 * top:
        a.set_yscale("symlog", linthresh=floor, linscale=0.8)
        _symlog_ticks(a, floor, top)
    colors = ("tab:blue", "tab:green", "tab:purple", "tab:olive", "tab:cyan", "tab:pink", "tab:brown", "navy")
    for k, e in enumerate(estimate.echoes):
        lo, hi = e.depth_interval
        lab = (f"object {k + 1}: {e.reflector}, depth {e.depth:.1f} [{lo:.1f}, {hi:.1f}], m = {e.mass_ratio:.3g}"
               f"{'' if e.count is None else ', ' + grains_text(e.count)}, t = {e.arrival_time * time_scale:.4g}"
               f"{t_suffix}")
        if truth is not None and k < len(truth):
            lab += f" (true {truth[k]:g})"
        col = colors[k % len(colors)]
        for ax in (a, b):
            ax.axvline(e.arrival_time * time_scale, color=col, lw=1.0, ls=":", label=lab if ax is a else None)
        _mark_multiples(a, b, getattr(e, "multiples", ()), time_scale, col, f"object {k + 1}")
    if estimate.bottom is not None:
        bt = estimate.bottom
        lo, hi = bt.depth_interval
        for ax in (a, b):
            ax.axvline(bt.arrival_time * time_scale, color="0.3", lw=1.0, ls="-.",
                       label=(f"bottom: wall under grain {bt.depth:.0f} [{lo:.0f}, {hi:.0f}], "
                              f"t = {bt.arrival_time * time_scale:.4g}{t_suffix}") if ax is a else None)
        _mark_multiples(a, b, getattr(bt, "multiples", ()), time_scale, "0.3", "the bottom")
    for ax, name in ((a, "record"), (b, "residual: record − pristine, with the fitted echoes")):
        ax.set_xlabel(time_label)
        ax.set_ylabel(_fit_label(velocity_label))
        if ts.size:
            ax.set_xlim(ts[0], ts[-1])
        ax.set_title(name, fontsize=9)
        entries = len(ax.get_legend_handles_labels()[1])
        legend_outside(ax, ncol=max(1, math.ceil(entries / _LEGEND_ROWS)))
    c.axis("off")
    c.text(0.0, 1.0, wrapped, transform=c.transAxes, va="top", ha="left",
           fontsize=7.5 if text_height > 1.4 else max(4.5, min(7.5, 7.5 * 16 / n_lines)), family="monospace",
           color="darkred" if estimate.severity == "warning" else "k")
    fig.suptitle(title or f"vᵢ = {estimate.vi * velocity_scale:.4g}{v_suffix}, contact exponent n = "
                 f"{estimate.exponent:g} — {status_line(estimate)}", fontsize=10)
    return fig


def _text_lines(estimate, fitted, time_scale, velocity_scale, t_unit, v_unit):
    """The text panel of :func:`estimate_record_figure`: status, search, multiples, warnings and notes."""
    lines = [status_line(estimate)]
    if estimate.searched_depths is not None:
        lines.append(estimate.searched_text() + f"; vᵢ from {estimate.vi_source}; exponent {estimate.exponent:g}")
    n_mult = sum(len(getattr(e, "multiples", ())) for e in estimate.echoes) + (
        len(getattr(estimate.bottom, "multiples", ())) if estimate.bottom is not None else 0)
    if n_mult:
        lines.append(f"{n_mult} surface multiple(s) within the record (marked with sparse dots): they are in the "
                     "fitted model" + (" (red)" if fitted else "") + ", not fitted as objects")
    elif fitted:
        lines.append("no surface multiple within the record; codas are in the fitted model (red)")
    if (time_scale, velocity_scale) != (1.0, 1.0) and (estimate.warnings or estimate.notes):
        # the inversion's messages speak its table's units; say how they read on these axes
        lines.append(f"times and velocities in the warnings and notes are in the table's units: 1 time unit = "
                     f"{time_scale:.4g} {t_unit or 'on the time axis'}, 1 velocity unit = {velocity_scale:.4g} "
                     f"{v_unit or 'on the velocity axis'}")
    # each warning with its severity and code: "WARNING" where a number may be wrong, "note" where it informs
    lines += [f"{'WARNING' if w.severity == 'warning' else 'note'} [{w.code}]: {w}"
              for w in estimate.warnings] or ["no warnings"]
    lines += [f"note: {n}" for n in estimate.notes[:3]]
    if len(estimate.notes) > 3:
        lines.append(f"(+ {len(estimate.notes) - 3} more notes)")
    return lines


def estimate_figure(t, v, pristine, estimate, *, model=None, truth=None, title=None, fig=None):
    """Deprecated alias of :func:`estimate_record_figure` (``model``, a table's, is no longer drawn: the
    figure marks the estimate's own echoes and bottom); kept for one release."""
    import warnings

    warnings.warn("minefinder.plotting.estimate_figure is deprecated; use estimate_record_figure",
                  DeprecationWarning, stacklevel=2)
    return estimate_record_figure(t, v, estimate, pristine=pristine, truth=None if truth is None else [truth],
                                  title=title, fig=fig)


def signal_report(t, v, vi=None, *, table=None, exponent=2.5, estimate=None, noise=None, truth=None, title=None,
                  fig=None):
    """Deprecated alias of :func:`estimate_record_figure` for an estimate already made (``vi``, ``table``,
    ``exponent`` and ``noise`` are no longer used: the figure draws the estimate's own model); kept for one
    release.

    Raises
    ------
    EstimateError
        No ``estimate`` given: the figure draws an estimate, it does not make one.
    """
    import warnings

    from ..base.errors import EstimateError

    warnings.warn("minefinder.plotting.signal_report is deprecated; use estimate_record_figure",
                  DeprecationWarning, stacklevel=2)
    if estimate is None:
        raise EstimateError("signal_report draws an estimate it is given: pass estimate=minefinder.inversion."
                            "estimate(...)", parameter="estimate")
    return estimate_record_figure(t, v, estimate, truth=None if truth is None else [truth], title=title, fig=fig)
