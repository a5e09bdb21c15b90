"""The accuracy-cost study's figure, drawn from the study's summary (it measures nothing itself)."""

from __future__ import annotations

import math

import numpy as np

from ._style import legend_outside

#: Relative energy resolution of a float64 sum over N contacts is about N·ε; panel (d) marks it.
_EPS = float(np.finfo(np.float64).eps)


def accuracy_cost_figure(summary: dict, *, methods, target_echo_error: float, tolerance: float):
    """The accuracy-cost study's figure: frontier, convergence, scaling, Gear's energy drift and, with a
    downstream section, the depth error against the table's cost and per case.

    Parameters
    ----------
    summary : dict
        :func:`minefinder.bench.run_accuracy_cost`'s result: ``rows`` (the CSV rows), ``info["orders"]``,
        ``series`` (energy curves: label → (t, (E - E₀)/E₀)), ``recommendation``, ``downstream``, ``profile``
        and ``machine["cpu"]``.
    methods : sequence of str
        Integrators drawn, in legend order.
    target_echo_error : float
        Echo error / vᵢ marked on the frontier panel.
    tolerance : float
        The downstream "good" tolerance in grains, marked on panel (e).

    Returns
    -------
    matplotlib.figure.Figure
        Two rows of panels, three with downstream rows.
    """
    import matplotlib

    # A file-only figure: no display is needed or wanted.
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = summary["rows"]
    colors = {"verlet": "tab:blue", "gear3": "tab:orange", "srkn4": "tab:green", "auto": "black"}
    fwd = [r for r in rows if r["section"] == "forward" and r["seconds"] != "" and math.isfinite(r["echo_error"])]
    v0 = min(r["velocity"] for r in fwd)
    down = [r for r in rows if r["section"] == "downstream"]
    fig, axes = plt.subplots(3 if down else 2, 2, figsize=(13, 19 if down else 12.5), layout="constrained")

    ax = axes[0, 0]
    this = [r for r in fwd if r["velocity"] == v0]
    for m in methods:
        pts = sorted((r["seconds"], r["echo_error"]) for r in this if r["method"] == m)
        ax.loglog(*zip(*pts), "o-", color=colors[m], label=m, ms=4)
    front = sorted((r["seconds"], r["echo_error"]) for r in this if r["frontier"] == 1)
    ax.loglog(*zip(*front), "-", color="grey", lw=7, alpha=0.3, label="frontier", zorder=0)
    auto = [r for r in this if r["method"] == "auto"]
    if auto:
        ax.loglog(auto[0]["seconds"], auto[0]["echo_error"], "*", color="black", ms=14,
                  label=f"current default ({auto[0]['label'].split('(')[1].rstrip(')')})")
    rec = summary["recommendation"]
    ax.axhline(target_echo_error, color="red", ls=":", lw=1, label=f"echo error {target_echo_error:g}")
    ax.set_xlabel("compute seconds (signal run, best of repeats)")
    ax.set_ylabel("echo error  max|echo - echo_ref| / v_i")
    ax.set_title(f"(a) accuracy vs cost: N = {this[0]['grains']}, impurity at {this[0]['depth']}, v_i = {v0:g}",
                 fontsize=10)
    legend_outside(ax, where="below", fontsize=8, ncol=3)
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[0, 1]
    styles = ["-", "--", ":"]
    vels = sorted({r["velocity"] for r in fwd})
    for i, vi in enumerate(vels):
        for m in methods:
            pts = sorted((r["dt_fraction"], r["echo_error"]) for r in fwd if r["velocity"] == vi and r["method"] == m)
            order = summary["info"]["orders"][(m, vi)]["order"]
            ax.loglog(*zip(*pts), styles[i % 3], marker="o", ms=3, color=colors[m],
                      label=f"{m}, v_i = {vi:g} (order {order:.2f})")
    ax.axvline(rec["fraction"], color="black", ls="-.", lw=1,
               label=f"recommended {rec['method']} at {rec['fraction']:g}")
    ax.set_xlabel("dt / stability limit")
    ax.set_ylabel("echo error / v_i")
    ax.set_title("(b) convergence; dashed/dotted: top contacts open", fontsize=10)
    legend_outside(ax, where="below", fontsize=7, ncol=3)
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[1, 0]
    scal = [r for r in rows if r["section"] == "scaling"]
    big = max(r["grains"] for r in scal)
    # Chain length and impurity depth are different quantities: each gets its own x axis (bottom: N,
    # top: depth), and one legend lists the three series.
    top = ax.twiny()
    for axis, name, mk, color, what in (
            (ax, "N window+cone", "o-", "C0", f"vs N (bottom axis), impurity at {scal[0]['depth']}, shortcuts on"),
            (ax, "N none", "s--", "C1", f"vs N (bottom axis), impurity at {scal[0]['depth']}, shortcuts off"),
            (top, "depth", "^-", "C2", f"vs impurity depth (top axis), N = {big}, shortcuts on")):
        key = "depth" if name == "depth" else "grains"
        pts = sorted((r[key], r["seconds"]) for r in scal if r["series"] == name)
        axis.loglog(*zip(*pts), mk, color=color, label=what)
    ax.set_xlabel("N, chain length (grains)")
    top.set_xlabel("impurity depth (grains)", color="C2")
    top.tick_params(axis="x", colors="C2")
    ax.set_ylabel("compute seconds (srkn4 default step)")
    ax.set_title("(c) scaling: with shortcuts cost follows depth, not N", fontsize=10)
    handles = ax.get_legend_handles_labels()[0] + top.get_legend_handles_labels()[0]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.16), borderaxespad=0.0, fontsize=8)
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[1, 1]
    gear_styles = iter(["--", "-", ":", "-."])
    # |ΔE/E| on a log axis down to the round-off floor of the energy sum (a symlog axis would blow
    # round-off-level wiggles up to the size of a drift); the sign goes into the legend.
    drift = [r for r in rows if r["section"] == "drift"]
    floor = _EPS * (max(r["grains"] for r in drift) if drift else 1000)
    for label, (t, rel) in summary["series"].items():
        m = label.split()[0]
        rel = np.asarray(rel, dtype=float)
        sign = "loses energy" if rel[-1] < 0 else "gains energy" if rel[-1] > 0 else ""
        ax.plot(t, np.maximum(np.abs(rel), floor), color=colors.get(m, "grey"), lw=1.2 if m == "gear3" else 0.8,
                ls=next(gear_styles) if m == "gear3" else "-",
                label=f"{label}" + (f" ({sign})" if m == "gear3" and sign else ""))
    ax.axhspan(floor / 3, floor, color="0.85", zorder=0,
               label=f"round-off floor of the energy sum, N·ε = {floor:.1e}")
    ax.set_xlabel("time (program units)")
    ax.set_ylabel("|E(t) - E(0)| / E(0)")
    ax.set_yscale("log")
    ax.set_ylim(floor / 3, None)
    ax.set_title("(d) energy over a long run: Gear drifts, Verlet/srkn4 bounded", fontsize=10)
    legend_outside(ax, where="below", fontsize=8, ncol=2)
    ax.grid(True, alpha=0.3)

    if down:
        downstream_panels(axes[2, 0], axes[2, 1], down, summary.get("downstream") or {}, tolerance=tolerance)

    fig.suptitle(f"minefinder bench accuracy-cost ({summary['profile']}) on {summary['machine']['cpu']}",
                 fontsize=11)
    return fig


def error_floor(errors, *, lowest=1e-12, highest=1e-4) -> float:
    """Where a log axis of errors draws an exact (zero) error: a decade below the smallest positive error
    (between ``lowest`` and ``highest``), so that small errors are drawn where they are, not at the floor.

    Parameters
    ----------
    errors : sequence of float
        Errors of any sign (their magnitudes count); zeros and NaNs are skipped.

    Returns
    -------
    float
        A power of ten.
    """
    a = np.abs(np.asarray(list(errors), dtype=float))
    a = a[np.isfinite(a) & (a > 0)]
    if not a.size:
        return highest
    return float(min(highest, max(lowest, 10.0 ** (math.floor(math.log10(float(a.min()))) - 1))))


def downstream_panels(ax_cost, ax_cases, down: list[dict], ds: dict, *, tolerance: float) -> None:
    """(e) depth error against calibration seconds per table setting; (f) each case's error against depth."""
    from matplotlib.ticker import NullFormatter

    floor = error_floor([r["depth_error_median"] for r in down] + [r["depth_error_max"] for r in down]
                        + [e for r in down for e in np.abs(np.asarray(r["case_errors"], dtype=float))])
    cheapest = (ds.get("cheapest") or {}).get("table_setting")
    colors = [f"C{i % 10}" for i in range(len(down))]
    best = down[0]
    for r, color in zip(down, colors):
        sec = r["calibration_seconds"]
        med, mx = max(r["depth_error_median"], floor), max(r["depth_error_max"], floor)
        mark = "o" if r["good"] else "X"
        ax_cost.plot([sec, sec], [med, mx], "-", color=color, lw=1.2, alpha=0.7)
        ax_cost.plot(sec, med, mark, color=color, ms=7,
                     label=r["table_setting"] + ("" if r["good"] else " (not good)"))
        ax_cost.plot(sec, mx, "v", color=color, ms=6, mfc="none")
        if r["table_setting"] == cheapest:
            ax_cost.plot(sec, med, "*", color="black", ms=18, mfc="none", zorder=5)
    ax_cost.plot([], [], "v", color="grey", mfc="none", label="max over cases (filled: median)")
    ax_cost.plot([], [], "*", color="black", mfc="none", ms=12, label=f"cheapest good: {cheapest}")
    ax_cost.axhline(best["depth_error_max"] + tolerance, color="grey", ls=":", lw=1,
                    label=f"reference's max + {tolerance:g} grain")
    ax_cost.set_xscale("log")
    ax_cost.set_yscale("log")
    ax_cost.xaxis.set_minor_formatter(NullFormatter())
    ax_cost.set_xlabel("calibration CPU seconds (serial, 1 job)")
    ax_cost.set_ylabel(f"|estimated depth - truth| (grains; below {floor:g} drawn at {floor:g})")
    ax_cost.set_title(f"(e) downstream: depth error of estimate vs table cost ({len(best['case_errors'])} cases;\n"
                      f"good = every case within {tolerance:g} grain of the reference table's error)",
                      fontsize=10)
    legend_outside(ax_cost, where="below", fontsize=7, ncol=3)
    ax_cost.grid(True, which="both", alpha=0.3)

    for r, color in zip(down, colors):
        order = np.argsort(r["case_depths"])
        d = r["case_depths"][order]
        e = np.maximum(np.abs(r["case_errors"][order]), floor)
        if r is best:   # a wide halo underneath: cheaper tables that agree with it draw on top
            ax_cases.plot(d, e, "-", color=color, lw=5, alpha=0.35, label=r["table_setting"], zorder=1)
        else:
            ax_cases.plot(d, e, "-" if r["good"] else "--", marker=".", color=color, lw=0.9, ms=4,
                          label=r["table_setting"], zorder=2)
    ax_cases.set_xscale("log")
    ax_cases.set_yscale("log")
    ax_cases.xaxis.set_minor_formatter(NullFormatter())
    ax_cases.set_xlabel("true impurity depth (grains)")
    ax_cases.set_ylabel(f"|estimated depth - truth| (grains; below {floor:g} drawn at {floor:g})")
    ax_cases.set_title("(f) each case (wide: the reference table; dashed: not good)", fontsize=10)
    legend_outside(ax_cases, where="below", fontsize=7, ncol=3)
    ax_cases.grid(True, which="both", alpha=0.3)
