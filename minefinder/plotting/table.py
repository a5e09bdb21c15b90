"""Pictures of a calibration table: its power laws with fits and confidence bands, and their local slopes."""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import TableError
from ..base.stats import t_quantile
from ._style import (DEPTH_LABEL, LAW_LABELS, LAW_MARKERS, LAW_YLABELS, axes_or_new, format_interval, paper_values,
                     vi_colors, legend_outside)


def as_table(table=None, exponent=2.5):
    """A :class:`~minefinder.tables.Table` from a table, a path, or ``None`` (the shipped one for ``exponent``)."""
    from ..tables.format import resolve_table

    return resolve_table(table, exponent if table is None else None)


def _fit_record(table, law, j):
    """(prefactor, exponent, cov2x2 of (ln C, e), dof, confidence) of ``law`` at vᵢ index ``j``, or None."""
    laws = table.laws
    conf = laws.settings.confidence if laws.settings is not None else 0.95
    if law == "alpha_plus_beta":
        fit = laws.alpha_plus_beta_fit
        if laws.alpha_plus_beta is None or j >= len(laws.R) or fit is None or fit.cov.size == 0:
            return None
        cov = fit.cov
        J = cov.shape[0] - 1
        c2 = np.array([[cov[j, j], cov[j, J]], [cov[J, j], cov[J, J]]])
        return float(laws.R[j].R), float(laws.alpha_plus_beta), c2, fit.dof, conf
    if j >= len(laws.per_vi):
        return None
    fit = getattr(laws.per_vi[j], law + "_fit")
    if fit is None:
        return None
    return float(fit.prefactor), float(fit.exponent), fit.cov, fit.dof, float(fit.confidence)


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
    """(reference vᵢ index, fitted mass-ratio index, fit depth range) of the table's laws."""
    s = table.laws.settings
    vi = np.asarray(table.vi, dtype=float)
    m = np.asarray(table.mass_ratio, dtype=float)
    # A table without fits: the calibration's defaults, over the whole depth grid.
    ref_vi, mass = (s.reference_vi, s.mass_ratio) if s is not None else (0.1, 0.5)
    # The depths the fits actually used (the grid inside the fit window), not the window itself: a table
    # whose grid covers only part of the window was fitted over less.
    used = s.depths_used if s is not None and s.depths_used else (table.depth[0], table.depth[-1])
    dmin, dmax = min(used), max(used)
    j_ref = int(np.argmin(np.abs(np.log(vi) - math.log(ref_vi))))
    im = int(np.argmin(np.abs(np.log(m) - math.log(mass))))
    return j_ref, im, float(dmin), float(dmax)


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
    ax = axes_or_new(ax)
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
            q = t_quantile(confidence, dof)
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
    ax = axes_or_new(ax, figsize=(8.5, 5.0))
    j_ref, im, dmin, dmax = _fit_settings(table)
    vis = np.asarray(table.vi, dtype=float)
    if vi == "all":
        rows = list(range(vis.size))
    elif vi == "reference":
        rows = [j_ref]
    else:
        rows = [int(np.argmin(np.abs(np.log(vis) - math.log(float(vi)))))]
    colors = vi_colors(vis.size)
    laws_fit = table.laws
    paper = paper_values(table.exponent)
    notes = []
    for law in laws:
        if law not in LAW_LABELS:
            raise TableError(f"unknown law {law!r} (choose alpha, beta, alpha_plus_beta)")
        for j in (rows if law == "alpha_plus_beta" else [j_ref]):
            x, y = _law_points(table, law, j, im)
            rec = _fit_record(table, law, j)
            color = colors[j] if law == "alpha_plus_beta" else {"alpha": "k", "beta": "tab:purple"}[law]
            lab = f"{LAW_YLABELS[law]}, vᵢ = {vis[j]:g}"
            if rec is None:
                plot_loglog_fit(x, y, None, None, ax=ax, color=color, marker=LAW_MARKERS[law], label=lab)
            else:
                C, e, cov, dof, conf = rec
                plot_loglog_fit(x, y, C, e, cov, dof, confidence=conf, fit_range=(dmin, dmax), ax=ax, color=color,
                                marker=LAW_MARKERS[law], label=lab)
        value = getattr(laws_fit, law)
        ci = getattr(laws_fit, law + "_ci")
        ref = paper.get(law)
        notes.append(f"{LAW_LABELS[law]} = {format_interval(value, ci)}" + (f"  (paper {ref:.3f})" if ref else ""))
    conf = laws_fit.settings.confidence if laws_fit.settings is not None else 0.95
    # The fitted values go under the legend, outside the data area, where they cannot hide a point.
    ax.text(1.02, 0.0, "\n".join(notes) + f"\nfits over depths {dmin:g}–{dmax:g},\n{conf:.0%} confidence bands",
            transform=ax.transAxes, fontsize=7.5, va="bottom", ha="left",
            bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))
    ax.set_xlabel(DEPTH_LABEL)
    ax.set_ylabel("leading-peak velocity / vᵢ (ratio, dimensionless)")
    legend_outside(ax)
    ax.set_title(title or f"power laws of the table (n = {table.exponent:g}, mass ratio "
                 f"{float(table.mass_ratio[im]):g})", fontsize=10)
    return ax


def table_local_slopes(table):
    """The laws' :class:`~minefinder.tables.laws.LocalSlopes`, or the same from the arrays (a table without fits)."""
    stored = table.laws.local_slope
    if stored is not None:
        return stored
    from ..calibrate import local_slope
    from ..tables.laws import LocalSlopes

    _, im, _, _ = _fit_settings(table)
    d = np.asarray(table.depth, dtype=float)
    vis = np.asarray(table.vi, dtype=float)
    mids = local_slope(d, d)[0]
    slopes = {law: np.array([local_slope(d, _law_points(table, law, j, im)[1])[1] for j in range(vis.size)])
              .reshape(vis.size, mids.size) for law in LAW_LABELS}
    return LocalSlopes(depth=mids, vi=vis, **slopes)


def plot_local_slope(table, ax=None, *, laws=("alpha", "beta", "alpha_plus_beta"), title=None):
    """Local log-log slope ``-dln y / dln d`` of each law against depth (reference vᵢ solid, others thin).

    A pure power law would be flat; the drift shows why minefinder inverts with the full calibrated curves,
    not the fitted exponent. Dashed lines: the fitted exponents; dotted: the paper's.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = axes_or_new(ax, figsize=(8.5, 4.5))
    rec = table_local_slopes(table)
    j_ref, _, dmin, dmax = _fit_settings(table)
    mids = np.asarray(rec.depth, dtype=float)
    vis = np.asarray(rec.vi, dtype=float)
    laws_fit = table.laws
    paper = paper_values(table.exponent)
    colors = {"alpha": "k", "beta": "tab:purple", "alpha_plus_beta": "tab:red"}
    for law in laws:
        rows = np.asarray(getattr(rec, law), dtype=float)
        if rows.size == 0:
            continue
        for j, y in enumerate(rows):
            main = j == j_ref
            ax.plot(mids, y, "-", marker="." if main else None, color=colors[law],
                    lw=1.5 if main else 0.6, alpha=1.0 if main else 0.45,
                    label=f"{LAW_LABELS[law]}, vᵢ = {vis[j]:g}" if main else None)
        fitted = getattr(laws_fit, law)
        if fitted is not None:
            ax.axhline(fitted, color=colors[law], ls="--", lw=0.9, label=f"fitted {LAW_LABELS[law]} = {fitted:.3f}")
        if paper.get(law):
            ax.axhline(paper[law], color=colors[law], ls=":", lw=1.2, label=f"paper {LAW_LABELS[law]} = "
                       f"{paper[law]:.3f}")
    ax.axvspan(dmin, dmax, color="0.93", zorder=0, label="fitted depth range")
    ax.set_xscale("log")
    ax.set_xlabel(DEPTH_LABEL)
    ax.set_ylabel("local slope −Δln y / Δln d (dimensionless)")
    legend_outside(ax, fontsize=7)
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

        fig = plt.figure(figsize=(15, 5.6), layout="constrained")
    a, b = fig.subplots(1, 2)
    plot_table_laws(table, ax=a)
    plot_local_slope(table, ax=b)
    build = (getattr(table, "meta", None) or {}).get("created", "")
    fig.suptitle(f"calibration table: n = {table.exponent:g}, vᵢ {table.vi[0]:g}–{table.vi[-1]:g}, "
                 f"depths {int(table.depth[0])}–{int(table.depth[-1])} ({table.depth.size}), mass ratios "
                 f"{', '.join(f'{m:g}' for m in table.mass_ratio)}" + (f", built {build}" if build else ""),
                 fontsize=10)
    return fig
