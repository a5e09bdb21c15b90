"""Pictures of surface signals, estimates, calibration tables and chain snapshots (matplotlib).

Every ``plot_*`` function draws on the axes it is given (``ax=None`` creates a new figure) and returns the
axes, so panels compose freely::

    import matplotlib.pyplot as plt
    from minefinder import plotting

    fig, (a, b) = plt.subplots(1, 2)
    plotting.plot_table_laws(table, ax=a)
    plotting.plot_local_slope(table, ax=b)
    plotting.save_figure(fig, "laws.png")

:func:`signal_report` and :func:`table_report` build the multi-panel figures of ``minefinder plot signal`` and
``minefinder plot table``; :func:`save_figure` writes a figure atomically (complete file or none).

Quantities are in the paper's program units (length 1e-5 m, time 1.0102e-3 s, velocity ≈ 9.9e-3 m/s);
velocity is positive upward, as everywhere in minefinder. This module imports matplotlib but neither numba
nor the simulator: plotting a recorded signal against a table needs no compiled code.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import MinefinderError, SignalError, TableError

__all__ = [
    "PAPER_VALUES",
    "plot_signal",
    "plot_echo",
    "plot_posterior",
    "plot_table_laws",
    "plot_local_slope",
    "plot_snapshots",
    "plot_loglog_fit",
    "signal_report",
    "estimate_figure",
    "table_report",
    "snapshot_times",
    "as_table",
    "save_figure",
]

#: Exponents the founding paper states (Hong & Kim), by contact exponent n; used to annotate plots.
PAPER_VALUES = {
    2.5: {"alpha": 0.250, "beta": 0.167, "alpha_plus_beta": 0.417},
    3.0: {"alpha_plus_beta": 0.378},
}
#: How each law is named on plots.
LAW_LABELS = {"alpha": "α", "beta": "β", "alpha_plus_beta": "α+β"}
_LAW_YLABELS = {"alpha": r"$v(d)/v_i$", "beta": r"$|v_b/v(d_i)|$", "alpha_plus_beta": r"$|v_r|/v_i$"}
_LAW_MARKERS = {"alpha": "o", "beta": "^", "alpha_plus_beta": "s"}
TIME_LABEL = "time t (program units, 1.0102 ms)"
VELOCITY_LABEL = "velocity of grain 1, up > 0 (program units)"
DEPTH_LABEL = "depth d (grain index from the top)"


# -- helpers ------------------------------------------------------------------------------------------------

def _axes(ax, figsize=(7.0, 4.2)):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def _paper_values(exponent) -> dict:
    for n, vals in PAPER_VALUES.items():
        if exponent is not None and math.isclose(float(exponent), n, abs_tol=1e-9):
            return vals
    return {}


def _vi_colors(n):
    import matplotlib as mpl

    cmap = mpl.colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.1, 0.8, max(n, 1))]


def _t_quantile(confidence, dof):
    if not dof or dof <= 0:
        return float("nan")
    from scipy import stats

    return float(stats.t.ppf(0.5 + 0.5 * confidence, dof))


def _fmt_ci(value, ci):
    if value is None:
        return "n/a"
    if ci is None or any(c is None for c in ci):
        return f"{value:.3f}"
    return f"{value:.3f} [{ci[0]:.3f}, {ci[1]:.3f}]"


def save_figure(fig, out, *, dpi: int = 110) -> Path:
    """Write ``fig`` to ``out`` atomically (format from the suffix) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    out : path
        Destination; its directory must exist. The suffix picks the format (``.png``, ``.pdf``, ``.svg``...).
    dpi : int
        Resolution of raster formats.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    MinefinderError
        An output format matplotlib cannot write.
    OSError
        The file cannot be written (missing directory, permissions); nothing is left behind.
    """
    import matplotlib.pyplot as plt

    from .._atomic import atomic_path

    out = Path(out)
    fmt = out.suffix.lower().lstrip(".")
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        plt.close(fig)
        raise MinefinderError(f"cannot write a figure to {str(out)!r}: unknown format {fmt or '(no suffix)'!r} "
                              f"(use one of {', '.join(sorted(supported))})")
    try:
        with atomic_path(out) as tmp:
            fig.savefig(tmp, dpi=dpi, format=fmt)
    finally:
        plt.close(fig)
    return out


# -- signals and estimates --------------------------------------------------------------------------------------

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
    ax = _axes(ax)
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
    d = np.diff(a)
    sigma = 1.4826 * float(np.median(np.abs(d - np.median(d)))) / math.sqrt(2.0) if d.size > 2 else 0.0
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
        ax.text(0.02, 0.04, f"no echo detected (statistic {estimate.detection_statistic:.2f} < "
                f"{estimate.detection_threshold:.2f})", transform=ax.transAxes, fontsize=8, color="tab:blue")


def plot_echo(t, echo, estimate=None, model=None, ax=None, *, window=None, truth=None, title=None):
    """The echo around its arrival with the table's model echo, the arrival and its depth interval in time.

    Parameters
    ----------
    t, echo : array_like, shape (M,)
        Sample times and echo (signal minus pristine response).
    estimate : Estimate, optional
        The detection to mark. With ``model`` its fitted echo is overlaid and its depth interval is drawn as
        the band of arrival times it corresponds to.
    model : minefinder.inversion.TableModel, optional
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
    ax = _axes(ax)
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
        ax.text(0.02, 0.04, f"no echo detected (statistic {estimate.detection_statistic:.2f} < "
                f"{estimate.detection_threshold:.2f})", transform=ax.transAxes, fontsize=8)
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
    ax = _axes(ax)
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


def signal_report(t, v, vi, *, table=None, exponent=2.5, estimate=None, noise=None, truth=None, title=None,
                  fig=None):
    """Three panels: the record with the pristine response, the echo with its fit, the depth posterior.

    Parameters
    ----------
    t, v : array_like, shape (M,)
        The recorded surface signal (program units).
    vi : float
        Impulse velocity.
    table : Table, path or None
        Calibration table (default: the shipped one for ``exponent``).
    estimate : Estimate, optional
        Computed with :func:`minefinder.inversion.estimate` when not given.
    noise : float, optional
        Passed to ``estimate`` when it is computed here.
    truth : float, optional
        True depth, for synthetic records.
    fig : matplotlib.figure.Figure, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..inversion import estimate as run_estimate
    from ..table_model import table_model

    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    tab = as_table(table, exponent)
    model = table_model(tab)
    if estimate is None:
        estimate = run_estimate((t, v), vi, table=tab, noise=noise)
    keep = t <= model.pristine_t_end
    p, _ = model.pristine(vi, t[keep])
    pristine = np.full(t.shape, np.nan)
    pristine[keep] = p
    return estimate_figure(t, v, pristine, estimate, model=model, truth=truth, title=title, fig=fig)


def estimate_figure(t, v, pristine, estimate, *, model=None, truth=None, title=None, fig=None):
    """The three panels of :func:`signal_report` from a record, its pristine response and an estimate.

    Parameters
    ----------
    t, v, pristine : array_like, shape (M,)
        Record and the pristine response subtracted from it (NaN where unknown).
    estimate : Estimate
    model : TableModel, optional
        ``table_model(table)``: adds the fitted table echo, the depth interval as arrival times and the wall
        echo's time.
    truth : float, optional
        True depth.
    fig : matplotlib.figure.Figure, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    pristine = np.asarray(pristine, dtype=float)
    if pristine.shape != t.shape or v.shape != t.shape:
        raise SignalError(f"signal, time and pristine arrays differ in shape: {t.shape}, {v.shape}, "
                          f"{pristine.shape}")
    echo = v - pristine
    vi = estimate.vi
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(11, 7.5), layout="constrained")
    gs = fig.add_gridspec(2, 2)
    a = fig.add_subplot(gs[0, :])
    b = fig.add_subplot(gs[1, 0])
    c = fig.add_subplot(gs[1, 1])
    plot_signal(t, v, pristine=pristine, echo=echo, estimate=estimate, truth=truth, ax=a, title="surface signal")
    if model is not None:
        wall = float(np.interp(math.log(vi), model.log_vi, model.wall_echo_time))
        if wall <= t[-1]:
            a.axvline(wall, color="0.4", lw=0.8, ls="-.", label=f"bottom-wall echo (t = {wall:.2f})")
            a.legend(loc="upper right", fontsize=8, framealpha=0.9)
    plot_echo(t, echo, estimate=estimate, model=model, ax=b, truth=truth,
              title="echo and the table's fit" if model is not None else "echo")
    plot_posterior(estimate, ax=c, truth=truth, title="depth posterior")
    head = title or f"vᵢ = {vi:g}, contact exponent n = {estimate.exponent:g}"
    if estimate.detected and estimate.depth is not None:
        lo, hi = estimate.depth_interval
        head += (f" — {estimate.reflector} reflector at depth {estimate.depth:.1f} [{lo:.1f}, {hi:.1f}], "
                 f"SNR {estimate.snr:.3g}")
    elif estimate.detected:
        head += f" — echo detected (SNR {estimate.snr:.3g}), no depth: {estimate.message}"
    else:
        head += " — no echo detected"
    fig.suptitle(head, fontsize=10)
    return fig


# -- tables -------------------------------------------------------------------------------------------------

def as_table(table=None, exponent=2.5):
    """A :class:`~minefinder.tables.Table` from a table, a path, or ``None`` (the shipped one for ``exponent``)."""
    from .. import tables

    if table is None:
        return tables.load_default_table(exponent)
    if isinstance(table, (str, Path)):
        return tables.load_table(table)
    return table


def _fit_record(table, law, j):
    """(prefactor, exponent, cov2x2 of (ln C, e), dof, confidence) of ``law`` at vᵢ index ``j``, or None."""
    fits = getattr(table, "fits", None) or {}
    conf = float((fits.get("settings") or {}).get("confidence", 0.95))
    if law == "alpha_plus_beta":
        rec = fits.get("alpha_plus_beta_fit") or {}
        rs = fits.get("R") or []
        e = fits.get("alpha_plus_beta")
        if e is None or j >= len(rs) or not rec.get("cov"):
            return None
        cov = np.asarray(rec["cov"], dtype=float)
        J = cov.shape[0] - 1
        c2 = np.array([[cov[j, j], cov[j, J]], [cov[J, j], cov[J, J]]])
        return float(rs[j]["R"]), float(e), c2, rec.get("dof"), conf
    per = fits.get("per_vi") or []
    if j >= len(per):
        return None
    rec = per[j].get(law + "_fit")
    if not rec:
        return None
    return (float(rec["prefactor"]), float(rec["exponent"]), np.asarray(rec["cov"], dtype=float),
            rec.get("dof"), float(rec.get("confidence", conf)))


def _law_points(table, law, j, m):
    depth = np.asarray(table.depth, dtype=float)
    vi = float(table.vi[j])
    if law == "alpha":
        y = np.asarray(table.leading_peak)[j, np.asarray(table.depth, dtype=int) - 1] / vi
    elif law == "beta":
        y = np.abs(np.asarray(table.backscatter_ratio)[j, :, m])
    else:
        y = np.abs(np.asarray(table.peak_velocity)[j, :, m]) / vi
    return depth, y


def _fit_settings(table):
    fits = getattr(table, "fits", None) or {}
    s = fits.get("settings") or {}
    vi = np.asarray(table.vi, dtype=float)
    m = np.asarray(table.mass_ratio, dtype=float)
    ref_vi = s.get("reference_vi", 0.1)
    j_ref = int(np.argmin(np.abs(np.log(vi) - math.log(ref_vi))))
    im = int(np.argmin(np.abs(np.log(m) - math.log(s.get("mass_ratio", 0.5)))))
    return j_ref, im, float(s.get("depth_min", table.depth[0])), float(s.get("depth_max", table.depth[-1]))


def plot_loglog_fit(x, y, prefactor, exponent, cov=None, dof=None, *, confidence=0.95, fit_range=None, ax=None,
                    color="k", marker="o", label=None, band=True, line_label=None, scale=1.0):
    """Points ``y(x)`` on log-log axes with the fitted power law ``C·x^-e`` and its confidence band.

    Parameters
    ----------
    x, y : array_like
        Positive data.
    prefactor, exponent : float
        The fit ``y = prefactor · x**(-exponent)``.
    cov : ndarray, shape (2, 2), optional
        Covariance of ``(ln C, e)``; gives the band of the fitted line, ``ln ŷ ± t·sqrt(var)``.
    dof : int, optional
        Degrees of freedom of the t quantile.
    fit_range : (float, float), optional
        Where the line is drawn solid (the fitted range); it is extended dotted to the data's range.
    scale : float
        Divide points and line by this (the paper's Fig. 5 lowers the n = 3 lines by 1.1).

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    ax.plot(x[ok], y[ok] / scale, marker, color=color, ms=4, mfc="none" if marker != "." else color, label=label)
    if prefactor is not None and exponent is not None and ok.any():
        lo, hi = fit_range if fit_range else (x[ok].min(), x[ok].max())
        xs = np.geomspace(max(min(x[ok].min(), lo), 1e-9), max(x[ok].max(), hi), 200)
        ys = prefactor * xs ** (-exponent) / scale
        inside = (xs >= lo) & (xs <= hi)
        ax.plot(xs[inside], ys[inside], "-", color=color, lw=1.2, label=line_label)
        ax.plot(xs, ys, ":", color=color, lw=0.8)
        if band and cov is not None and dof:
            cov = np.asarray(cov, dtype=float)
            lx = np.log(xs)
            var = cov[0, 0] + lx * lx * cov[1, 1] - 2 * lx * cov[0, 1]
            q = _t_quantile(confidence, dof)
            if np.all(np.isfinite(var)) and math.isfinite(q):
                half = q * np.sqrt(np.maximum(var, 0.0))
                ax.fill_between(xs[inside], ys[inside] * np.exp(-half[inside]), ys[inside] * np.exp(half[inside]),
                                color=color, alpha=0.2, lw=0)
    ax.set_xscale("log")
    ax.set_yscale("log")
    return ax


def plot_table_laws(table, ax=None, *, laws=("alpha", "alpha_plus_beta"), vi="all", title=None):
    """The paper's power laws in a table: points on the depth grid, fitted lines and 95 % confidence bands.

    ``v(d)/vᵢ`` (α, the pristine leading peak) is drawn for the reference vᵢ of the fits, ``|v_r|/vᵢ`` (α + β,
    the returned leading peak, one exponent shared by all vᵢ as in the paper's Fig. 5) for every vᵢ, and
    ``|v_b/v(dᵢ)|`` (β) for the reference vᵢ when asked for. The bands are the t-distribution confidence bands
    of the fitted lines; the laws' curvature (see :func:`plot_local_slope`) makes them wider than the scatter.

    Parameters
    ----------
    table : minefinder.tables.Table
    laws : sequence of {"alpha", "beta", "alpha_plus_beta"}
    vi : "all", "reference" or float
        Which impulses' returned-peak law to draw.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax, figsize=(7.0, 5.0))
    j_ref, im, dmin, dmax = _fit_settings(table)
    vis = np.asarray(table.vi, dtype=float)
    if vi == "all":
        rows = list(range(vis.size))
    elif vi == "reference":
        rows = [j_ref]
    else:
        rows = [int(np.argmin(np.abs(np.log(vis) - math.log(float(vi)))))]
    colors = _vi_colors(vis.size)
    fits = getattr(table, "fits", None) or {}
    paper = _paper_values(table.exponent)
    notes = []
    for law in laws:
        if law not in LAW_LABELS:
            raise TableError(f"unknown law {law!r} (choose alpha, beta, alpha_plus_beta)")
        for j in (rows if law == "alpha_plus_beta" else [j_ref]):
            x, y = _law_points(table, law, j, im)
            rec = _fit_record(table, law, j)
            color = colors[j] if law == "alpha_plus_beta" else {"alpha": "k", "beta": "tab:purple"}[law]
            lab = f"{_LAW_YLABELS[law]}, vᵢ = {vis[j]:g}"
            if rec is None:
                plot_loglog_fit(x, y, None, None, ax=ax, color=color, marker=_LAW_MARKERS[law], label=lab)
            else:
                C, e, cov, dof, conf = rec
                plot_loglog_fit(x, y, C, e, cov, dof, confidence=conf, fit_range=(dmin, dmax), ax=ax, color=color,
                                marker=_LAW_MARKERS[law], label=lab)
        value = fits.get(law)
        ci = fits.get(law + "_ci")
        ref = paper.get(law)
        notes.append(f"{LAW_LABELS[law]} = {_fmt_ci(value, ci)}" + (f"  (paper {ref:.3f})" if ref else ""))
    conf = float((fits.get("settings") or {}).get("confidence", 0.95))
    ax.text(0.02, 0.03, "\n".join(notes) + f"\nfits over depths {dmin:g}–{dmax:g}, {conf:.0%} confidence bands",
            transform=ax.transAxes, fontsize=8, va="bottom",
            bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))
    ax.set_xlabel(DEPTH_LABEL)
    ax.set_ylabel("leading-peak velocity / vᵢ, ratio")
    ax.legend(loc="upper right", fontsize=7.5, framealpha=0.9)
    ax.set_title(title or f"power laws of the table (n = {table.exponent:g}, mass ratio "
                 f"{float(table.mass_ratio[im]):g})", fontsize=10)
    return ax


def _local_slopes(table):
    """The fits' ``local_slope`` record, or the same computed from the arrays (older tables)."""
    fits = getattr(table, "fits", None) or {}
    rec = fits.get("local_slope")
    if rec:
        return rec
    _, im, _, _ = _fit_settings(table)
    d = np.asarray(table.depth, dtype=float)
    mids = np.sqrt(d[:-1] * d[1:])
    out = {"depth": mids.tolist(), "vi": np.asarray(table.vi).tolist()}
    for law in LAW_LABELS:
        rows = []
        for j in range(np.asarray(table.vi).size):
            _, y = _law_points(table, law, j, im)
            with np.errstate(divide="ignore", invalid="ignore"):
                rows.append((-np.diff(np.log(y)) / np.diff(np.log(d))).tolist())
        out[law] = rows
    return out


def plot_local_slope(table, ax=None, *, laws=("alpha", "beta", "alpha_plus_beta"), title=None):
    """Local log-log slope ``-dln y / dln d`` of each law against depth (reference vᵢ solid, others thin).

    A pure power law would be flat; the drift shows why minefinder inverts with the full calibrated curves,
    not the fitted exponent. Dashed lines: the fitted exponents; dotted: the paper's.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax, figsize=(7.0, 4.5))
    rec = _local_slopes(table)
    j_ref, _, dmin, dmax = _fit_settings(table)
    mids = np.asarray(rec["depth"], dtype=float)
    vis = np.asarray(rec.get("vi", table.vi), dtype=float)
    fits = getattr(table, "fits", None) or {}
    paper = _paper_values(table.exponent)
    colors = {"alpha": "k", "beta": "tab:purple", "alpha_plus_beta": "tab:red"}
    for law in laws:
        rows = rec.get(law)
        if not rows:
            continue
        for j, row in enumerate(rows):
            y = np.array([np.nan if s is None else s for s in row], dtype=float)
            main = j == j_ref
            ax.plot(mids, y, "-" if main else "-", marker="." if main else None, color=colors[law],
                    lw=1.5 if main else 0.6, alpha=1.0 if main else 0.45,
                    label=f"{LAW_LABELS[law]}, vᵢ = {vis[j]:g}" if main else None)
        if fits.get(law) is not None:
            ax.axhline(fits[law], color=colors[law], ls="--", lw=0.9,
                       label=f"fitted {LAW_LABELS[law]} = {fits[law]:.3f}")
        if paper.get(law):
            ax.axhline(paper[law], color=colors[law], ls=":", lw=1.2, label=f"paper {LAW_LABELS[law]} = "
                       f"{paper[law]:.3f}")
    ax.axvspan(dmin, dmax, color="0.93", zorder=0, label="fitted depth range")
    ax.set_xscale("log")
    ax.set_xlabel(DEPTH_LABEL)
    ax.set_ylabel("local slope −Δln y / Δln d")
    ax.legend(loc="best", fontsize=7, ncol=2, framealpha=0.9)
    ax.set_title(title or "local slopes (thin: other vᵢ)", fontsize=10)
    return ax


def table_report(table, *, fig=None):
    """``minefinder plot table``: the laws with fits and bands beside their local slopes.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(13, 5.2), layout="constrained")
    a, b = fig.subplots(1, 2)
    plot_table_laws(table, ax=a)
    plot_local_slope(table, ax=b)
    build = (getattr(table, "meta", None) or {}).get("created", "")
    fig.suptitle(f"calibration table: n = {table.exponent:g}, vᵢ {table.vi[0]:g}–{table.vi[-1]:g}, "
                 f"depths {int(table.depth[0])}–{int(table.depth[-1])} ({table.depth.size}), mass ratios "
                 f"{', '.join(f'{m:g}' for m in table.mass_ratio)}" + (f", built {build}" if build else ""),
                 fontsize=10)
    return fig


# -- snapshots ----------------------------------------------------------------------------------------------

def snapshot_times(t, times=None, count=6):
    """Indices of the snapshots nearest to ``times`` (default: ``count`` spread over the record).

    Raises
    ------
    SignalError
        A requested time outside the snapshots' range, or no snapshots.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise SignalError("snapshots: no snapshot times")
    if times is None:
        # skip t = 0 (only grain 1 moves) and spread over the rest
        picks = np.linspace(t[0], t[-1], count + 1)[1:] if t.size > 1 else t
    else:
        picks = np.atleast_1d(np.asarray(times, dtype=float))
        step = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        bad = [x for x in picks if not np.isfinite(x) or x < t[0] - step / 2 or x > t[-1] + step / 2]
        if bad:
            raise SignalError(f"snapshot time {bad[0]:g} lies outside the snapshots' range "
                              f"[{t[0]:g}, {t[-1]:g}]")
    idx = [int(np.argmin(np.abs(t - x))) for x in picks]
    return list(dict.fromkeys(idx))


def plot_snapshots(t, v_grains, times=None, ax=None, *, grains=None, downward=False, impurities=(),
                   offset=None, count=6, title=None):
    """The velocity waveform along the chain at chosen times.

    Parameters
    ----------
    t : array_like, shape (K,)
        Snapshot times.
    v_grains : array_like, shape (K, N)
        Velocity of every grain (positive upward) at each snapshot.
    times : sequence of float, optional
        Times to draw (the nearest snapshot each); default ``count`` spread over the record.
    grains : (int, int), optional
        1-based range of grains shown (default all).
    downward : bool
        Draw the downward velocity ``-v`` (a down-going pulse then points up, as in the paper's Fig. 1a).
    impurities : sequence of (first, last)
        Grain ranges to shade.
    offset : float, optional
        Shift successive snapshots vertically by this much (a waterfall); default 0 (overlaid).

    Returns
    -------
    matplotlib.axes.Axes

    Raises
    ------
    SignalError
        Shapes that do not match, or times outside the record.
    """
    ax = _axes(ax, figsize=(8.0, 4.2))
    t = np.asarray(t, dtype=float)
    v = np.asarray(v_grains, dtype=float)
    if v.ndim != 2 or v.shape[0] != t.size:
        raise SignalError(f"snapshots: velocities of shape {v.shape} do not match {t.size} snapshot times")
    idx = snapshot_times(t, times, count)
    n = v.shape[1]
    g = np.arange(1, n + 1)
    lo, hi = grains if grains else (1, n)
    sel = (g >= lo) & (g <= hi)
    sign = -1.0 if downward else 1.0
    colors = _vi_colors(len(idx))
    for k, i in enumerate(idx):
        shift = (offset or 0.0) * k
        ax.plot(g[sel], sign * v[i, sel] + shift, color=colors[k], lw=1.0, label=f"t = {t[i]:.2f}")
    for first, last in impurities:
        ax.axvspan(first - 0.5, last + 0.5, color="tab:orange", alpha=0.3, lw=0,
                   label=f"impurity grains {first}–{last}")
    ax.axhline(0, color="0.8", lw=0.6, zorder=0)
    ax.set_xlim(lo, hi)
    ax.set_xlabel("grain index (1 = top)")
    ax.set_ylabel(("downward velocity −v" if downward else "velocity v, up > 0") + " (program units)")
    ax.legend(loc="upper right", fontsize=8, ncol=2 if len(idx) > 4 else 1, framealpha=0.9)
    if title:
        ax.set_title(title)
    return ax
