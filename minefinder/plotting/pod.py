"""A detection study's figures, drawn from its aggregated results (they simulate and estimate nothing)."""

from __future__ import annotations

import numpy as np


def pod_figure(cells: list[dict], *, false_alarm: float, confidence: float = 0.95, title: str = ""):
    """POD against depth, one curve per mass ratio, with the binomial intervals as error bars.

    Parameters
    ----------
    cells : list of dict
        ``depth``, ``mass_ratio``, ``pod``, ``pod_low``, ``pod_high`` per cell; the pristine cell (depth None)
        gives the measured false-alarm rate, drawn as a band.
    false_alarm : float
        The stated false-alarm probability (a dotted line).
    confidence : float
        Level of the intervals (for the legend).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.4), constrained_layout=True)
    masses = sorted({c["mass_ratio"] for c in cells if c["depth"] is not None})
    for m in masses:
        row = sorted((c for c in cells if c["mass_ratio"] == m and c["trials"]), key=lambda c: c["depth"])
        d = np.array([c["depth"] for c in row], float)
        p = np.array([c["pod"] for c in row], float)
        lo = np.array([c["pod_low"] for c in row], float)
        hi = np.array([c["pod_high"] for c in row], float)
        ax.errorbar(d, p, yerr=[p - lo, hi - p], fmt="o-", capsize=3, label=f"mass ratio {m:g}")
    pristine = next((c for c in cells if c["depth"] is None and c["trials"]), None)
    if pristine is not None:
        ax.axhspan(pristine["pod_low"], pristine["pod_high"], color="0.85", zorder=0,
                   label=f"false alarms on pristine records ({pristine['detections']}/{pristine['trials']})")
    ax.axhline(false_alarm, color="black", ls=":", lw=1, label=f"stated false-alarm probability {false_alarm:g}")
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel("depth (grain index of the object's top)")
    ax.set_ylabel(f"probability of detection ({100 * confidence:g} % Clopper-Pearson)")
    ax.set_title(title or "probability of detection of the full estimate", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    return fig


def roc_figure(curve: dict, *, depth: int, false_alarm: float, title: str = ""):
    """The ROC of the scan's statistic at one depth: detection probability against false-alarm rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.8, 4.4), constrained_layout=True)
    ax.step(curve.get("false_alarm", []), curve.get("pod", []), where="post", color="tab:blue")
    ax.axvline(false_alarm, color="black", ls=":", lw=1, label=f"stated false-alarm probability {false_alarm:g}")
    ax.plot([0, 1], [0, 1], color="0.7", lw=0.8)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("false-alarm rate (pristine records)")
    ax.set_ylabel("probability of detection")
    ax.set_title(title or f"ROC of the detection statistic at depth {depth} (all mass ratios)", fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    return fig
