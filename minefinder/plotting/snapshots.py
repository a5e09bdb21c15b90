"""Pictures of the chain itself: the velocity waveform down the chain at chosen times."""

from __future__ import annotations

import numpy as np

from ..base.errors import SignalError
from ._style import axes_or_new, legend_outside, vi_colors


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
        Times to draw (the nearest snapshot each; the title says which were drawn when they differ);
        default ``count`` spread over the record.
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
    ax = axes_or_new(ax, figsize=(9.0, 4.2))
    t = np.asarray(t, dtype=float)
    v = np.asarray(v_grains, dtype=float)
    if v.ndim != 2 or v.shape[0] != t.size:
        raise SignalError(f"snapshots: velocities of shape {v.shape} do not match {t.size} snapshot times")
    idx = snapshot_times(t, times, count)
    note = drawn_times_note(t, times, idx)
    n = v.shape[1]
    g = np.arange(1, n + 1)
    lo, hi = grains if grains else (1, n)
    sel = (g >= lo) & (g <= hi)
    sign = -1.0 if downward else 1.0
    colors = vi_colors(len(idx))
    for k, i in enumerate(idx):
        shift = (offset or 0.0) * k
        ax.plot(g[sel], sign * v[i, sel] + shift, color=colors[k], lw=1.0,
                label=f"t = {t[i]:.4g}" + (" (program units)" if k == 0 else ""))
    for first, last in impurities:
        ax.axvspan(first - 0.5, last + 0.5, color="tab:orange", alpha=0.3, lw=0,
                   label=f"impurity grain {first}" if first == last else f"impurity grains {first}–{last}")
    ax.axhline(0, color="0.8", lw=0.6, zorder=0)
    ax.set_xlim(lo, hi)
    ax.set_xlabel("grain index (1 = top, dimensionless)")
    ax.set_ylabel(("downward velocity −v" if downward else "velocity v, up > 0") + " (program units)")
    legend_outside(ax, fontsize=8)
    if title or note:
        import textwrap

        # the note wrapped to the axes' width (a centred title wider than the axes runs off the figure)
        ax.set_title("\n".join(([title] if title else []) + textwrap.wrap(note, 80)),
                     fontsize=9 if note else None)
    return ax


def drawn_times_note(t, times, idx) -> str:
    """What a snapshot figure says when the frames drawn are not at the times asked for (empty when they are).

    Parameters
    ----------
    t : array_like, shape (K,)
        Snapshot times.
    times : sequence of float or None
        The times asked for (None: the default spread, nothing to say).
    idx : sequence of int
        The frames drawn (:func:`snapshot_times`).

    Returns
    -------
    str
        E.g. ``"no snapshot at t = 2, 6; drawn the nearest: t = 1.987, 5.962 (snapshots every 0.4968)"``.
    """
    if times is None:
        return ""
    t = np.asarray(t, dtype=float)
    asked = np.atleast_1d(np.asarray(times, dtype=float))
    nearest = t[[int(np.argmin(np.abs(t - x))) for x in asked]]
    off = np.abs(nearest - asked) > 1e-9 * np.maximum(1.0, np.abs(asked))
    if not off.any():
        return ""
    step = float(np.median(np.diff(t))) if t.size > 1 else float("nan")
    return (f"no snapshot at t = {', '.join(f'{x:g}' for x in asked[off])}; drawn the nearest: t = "
            f"{', '.join(f'{x:.4g}' for x in nearest[off])} (snapshots every {step:.4g})")
