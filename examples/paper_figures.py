#!/usr/bin/env python
"""Regenerate the figures of Hong & Kim, *Power-law behaviors in nonlinearly coupled granular chain under
gravity*, from minefinder's simulator and its calibration tables, and list the paper's values beside ours.

    python examples/paper_figures.py [--quick] [--out DIR] [--tables DIR]

Writes ``fig1a.png`` … ``fig5.png``, ``table-n2.5.png`` (the laws with their local slopes) and ``README.md``
(the paper's numbers against ours) into ``--out``. Figs. 1a, 1b, 2, 3a and 4 come from fresh simulations of the
paper's chain (N = 1000, a = 5657, g = 1, five grains of mass 0.5); Figs. 3b and 5 from the features and fits of
the shipped tables (``--tables DIR`` reads ``DIR/paper-n<exponent>.npz`` instead; a missing table is calibrated
on the fly on a small grid, and the README says so). ``--quick`` samples Fig. 4 more coarsely and writes
lower-resolution pictures (for the test suite); the numbers are the same otherwise.

Definitions (as in minefinder.echo and minefinder.calibrate): the leading peak v(d) is each grain's first
downward velocity maximum as the pulse passes; the echo is the signal minus the pristine chain's; v_r is the
first extremum of the top grain's echo; v_b is the first extremum of (impurity − pristine) velocity 10 grains
above the impurity. Fits are least squares in log-log over depths 40–900 with 95 % t intervals.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from minefinder import plotting
from minefinder.calibrate import fit_common_exponent, fit_power_law
from minefinder.scene import paper_scene
from minefinder.echo import echo_features
from minefinder.forward import ChainModel, simulate

VI = 0.1
FIT_RANGE = (40, 900)
EXPONENTS = (2.5, 3.0, 3.5, 4.0)
#: Hong, Ji & Kim (PRL 82, 3058, 1999): grain-velocity decay h^-(1/4)(1/3 + 1/(n-1)).
HJK = {n: 0.25 * (1 / 3 + 1 / (n - 1)) for n in EXPONENTS}
PAPER = {"alpha": 0.250, "beta": 0.167, "alpha_plus_beta": 0.417, "alpha_plus_beta_n3": 0.378, "vb2": -0.004}
PAPER_VI = (0.1, 0.05, 0.01)
#: Grains next to the bottom wall left out of Figs. 1b and 2 (the wall stops the pulse there).
WALL_GUARD = 20
#: Fig. 5 lowers the n = 3 lines by this factor to keep the groups apart (the paper's 1.1 is not enough here).
FIG5_SHIFT = 1.6


def one_way_time(scene) -> np.ndarray:
    """Linear time of flight from grain 1 to every grain of ``scene``'s chain."""
    return ChainModel.from_scene(scene).travel_time()


def paper_slope_line(ax, x, y, slope, label, color="0.35"):
    """A line of the paper's slope through the data's geometric middle, for the eye."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(y) & (y > 0)
    xm = math.exp(np.mean(np.log(x[ok])))
    ym = math.exp(np.interp(math.log(xm), np.log(x[ok]), np.log(y[ok])))
    xs = np.geomspace(x[ok].min(), x[ok].max(), 50)
    ax.plot(xs, ym * (xs / xm) ** (-slope) * 1.25, "--", color=color, lw=1.0, label=label)


def save(fig, out, name, dpi):
    path = plotting.save_figure(fig, out / name, dpi=dpi)
    kb = path.stat().st_size / 1024
    print(f"  wrote {path} ({kb:.0f} kB)")
    return path


# -- Fig. 1: the down-going pulse -----------------------------------------------------------------------

def fig1(out, dpi, numbers):
    sc = paper_scene(depth=None, velocity=VI)
    tt = one_way_time(sc)
    sc = sc.with_(sensor={"duration": float(tt[-1]) + 0.5})
    res = simulate(sc, leading_peaks=True, snapshots=0.5)
    energy = res.energy()
    drift = float(np.max(np.abs(energy - energy[0])) / energy[0])
    numbers["energy_drift"] = drift

    fig, ax = plt.subplots(figsize=(8.5, 4.2), layout="constrained")
    plotting.plot_snapshots(res.snapshot_times, res.snapshot_v, times=[1, 2, 4, 6, 8, 10, 12], downward=True,
                            ax=ax, title="Fig. 1(a): the down-going pulse disperses (Hertz chain, vᵢ = 0.1)")
    ax.text(0.99, 0.55, f"total energy constant to {drift:.1e} of the impulse's\n(kinetic + contact + gravity, "
            "snapshot to snapshot)", transform=ax.transAxes, ha="right", fontsize=8, color="0.3")
    save(fig, out, "fig1a.png", dpi)

    # the last grains feel the wall (the peak collapses on grain N): show the chain down to WALL_GUARD above it
    d = np.arange(1, sc.chain.grains - WALL_GUARD + 1, dtype=float)
    y = res.leading_peak[: d.size] / VI
    sel = (d >= FIT_RANGE[0]) & (d <= FIT_RANGE[1])
    fit = fit_power_law(d[sel], y[sel])
    numbers["alpha"] = (fit.exponent, fit.exponent_ci)
    fig, ax = plt.subplots(figsize=(6.5, 4.8), layout="constrained")
    show = np.unique(np.geomspace(1, d.size, 70).astype(int))
    ax.plot(d, y, "-", color="0.7", lw=0.8, label="every grain")
    plotting.plot_loglog_fit(d[show - 1], y[show - 1], fit.prefactor, fit.exponent, fit.cov, fit.dof,
                             fit_range=FIT_RANGE, ax=ax, label="leading peak v(d)/vᵢ",
                             line_label=f"fit over d = 40–900: slope −{fit.exponent:.4f}")
    paper_slope_line(ax, d[sel], y[sel], PAPER["alpha"], f"paper's slope −{PAPER['alpha']:.3f} (shifted)")
    ax.set_xlabel("location d of the leading peak (grain index, log scale)")
    ax.set_ylabel("v(d)/vᵢ (log scale)")
    ax.set_title(f"Fig. 1(b): α = {fit.exponent:.4f} [{fit.exponent_ci[0]:.4f}, {fit.exponent_ci[1]:.4f}]"
                 f" (paper 0.250)", fontsize=10)
    ax.legend(fontsize=8)
    save(fig, out, "fig1b.png", dpi)
    return res


# -- Fig. 2: other contact laws ---------------------------------------------------------------------------

def fig2(out, dpi, numbers):
    fig, ax = plt.subplots(figsize=(7.0, 5.0), layout="constrained")
    colors = plt.get_cmap("plasma")(np.linspace(0.0, 0.8, len(EXPONENTS)))
    rows = {}
    for n, color in zip(EXPONENTS, colors):
        sc = paper_scene(depth=None, velocity=VI, exponent=n)
        tt = one_way_time(sc)
        res = simulate(sc.with_(sensor={"duration": float(tt[-1]) + 0.5}), leading_peaks=True)
        d = np.arange(1, sc.chain.grains - WALL_GUARD + 1, dtype=float)
        y = res.leading_peak[: d.size] / VI
        t = res.leading_peak_time[: d.size]
        sel = (d >= FIT_RANGE[0]) & (d <= FIT_RANGE[1])
        in_depth = fit_power_law(d[sel], y[sel])
        in_time = fit_power_law(t[sel], y[sel])
        rows[n] = (in_depth.exponent, in_depth.exponent_ci, in_time.exponent, float(t[FIT_RANGE[0] - 1]))
        ok = t > 0
        ax.plot(t[ok], y[ok], "-", color=color, lw=1.3,
                label=f"n = {n:g}: slope in time −{in_time.exponent:.3f}; α (in depth) = {in_depth.exponent:.3f}"
                      f" (HJK {HJK[n]:.3f})")
        ts = np.geomspace(t[sel][0], t[sel][-1], 20)
        ax.plot(ts, in_time.prefactor * ts ** (-in_time.exponent), ":", color="k", lw=0.8)
    numbers["fig2"] = rows
    t40 = rows[2.5][3]
    ax.axvline(t40, color="0.6", lw=0.8, ls="--")
    ax.text(t40 * 1.05, 0.6, "Hertz pulse at grain 40", fontsize=8, color="0.4", rotation=90, va="top")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("elapsed time after the impulse (program units, log scale)")
    ax.set_ylabel("leading peak v/vᵢ (log scale)")
    ax.set_title("Fig. 2: leading peak for V = a·δⁿ (dotted: fits over grains 40–900)", fontsize=10)
    ax.legend(fontsize=7.5, loc="lower left")
    save(fig, out, "fig2.png", dpi)


# -- Fig. 3(a): scattering by five light grains at 500 ---------------------------------------------------------

def fig3a(out, dpi, numbers):
    depth = 500
    sc = paper_scene(depth=depth, velocity=VI).with_(sensor={"grains": (1, 2), "duration": 18.0})
    res = simulate(sc, snapshots=0.1)
    pri = simulate(sc.pristine().with_(solver={"method": res.method, "dt": res.dt}), snapshots=0.1)
    e1 = res.trace(1) - pri.trace(1)
    e2 = res.trace(2) - pri.trace(2)
    f1 = echo_features(res.t, e1, t_max=24.0)
    f2 = echo_features(res.t, e2, t_max=24.0)
    numbers["vb2"] = f2.peak_velocity
    numbers["vr_500"] = f1.peak_velocity
    tt = one_way_time(sc)
    fig, (a, b) = plt.subplots(2, 1, figsize=(8.5, 7.5), layout="constrained", height_ratios=(1.3, 1))
    # the incident pulse just above the impurity, then the reflected pulse's head at 400, 250 and 100 grains
    # (one linear time of flight back up) while the transmitted pulse goes on down
    t_imp = float(tt[depth - 1])
    times = [float(tt[470 - 1])] + [t_imp + (t_imp - float(tt[g - 1])) for g in (400, 250, 100)]
    plotting.plot_snapshots(res.snapshot_times, res.snapshot_v, times=times, ax=a, downward=True,
                            impurities=[(depth, depth + 4)], offset=-0.02,
                            title="Fig. 3(a): five light grains (mass 0.5) at 500 split the pulse "
                                  "(snapshots shifted down by 0.02 each)")
    a.annotate("reflected pulse going up", xy=(0.27, 0.2), xycoords="axes fraction", fontsize=8, color="0.25")
    a.annotate("transmitted pulse going down", xy=(0.72, 0.2), xycoords="axes fraction", fontsize=8,
               color="0.25")
    win = (res.t > f1.onset_time - 0.6) & (res.t < f1.onset_time + 2.0)
    b.plot(res.t[win], e2[win], color="tab:purple", lw=1.1, label="grain 2")
    b.plot(res.t[win], e1[win], color="tab:red", lw=1.1, label="grain 1 (the surface signal)")
    b.plot([f2.peak_time], [f2.peak_velocity], "o", mfc="none", mec="tab:purple",
           label=f"v_b(2) = {f2.peak_velocity:+.4f} (paper ≈ −0.004)")
    b.plot([f1.peak_time], [f1.peak_velocity], "s", mfc="none", mec="tab:red",
           label=f"v_r = {f1.peak_velocity:+.4f} (returned leading peak)")
    b.axhline(0, color="0.8", lw=0.6)
    b.set_xlabel(plotting.TIME_LABEL)
    b.set_ylabel("echo: velocity − pristine (program units)")
    b.set_title("the backscattered pulse reaching the top (difference from the pristine chain)", fontsize=10)
    b.legend(fontsize=8, loc="upper right")
    save(fig, out, "fig3a.png", dpi)


# -- Fig. 3(b) and 5: from the tables ----------------------------------------------------------------------------

def get_table(n, tables_dir, workdir, notes):
    """The table of the paper's medium for exponent ``n``: from ``tables_dir``, shipped, or calibrated now."""
    from minefinder.base.errors import TableError
    from minefinder.tables import load_default_table, load_table

    try:
        if tables_dir is not None:
            return load_table(Path(tables_dir) / f"paper-n{n:g}.npz")
        return load_default_table(n)
    except TableError as exc:
        from minefinder.calibrate import CalibrationSpec, calibrate
        from minefinder.scene import Scene

        print(f"  no table for n = {n:g} ({exc}); calibrating a small one now")
        notes.append(f"n = {n:g}: no shipped table was found; Figs. 3b/5 used a small table calibrated on the "
                     "fly (vᵢ 0.01, 0.05, 0.1; 10 depths 20–950; mass ratio 0.5)")
        spec = CalibrationSpec(base_scene=Scene().with_(chain={"exponent": n}), vi=PAPER_VI,
                               depths="20:950:10g", mass_ratios=(0.5,))
        return calibrate(spec, Path(workdir) / f"paper-n{n:g}.npz", progress=False, n_jobs=-1)


def fig3b(out, dpi, table, numbers):
    fig, ax = plt.subplots(figsize=(6.5, 4.8), layout="constrained")
    plotting.plot_table_laws(table, ax=ax, laws=("beta",), vi="reference",
                             title="Fig. 3(b): reflection coefficient of the leading peak (Hertz, mass 0.5)")
    j = int(np.argmin(np.abs(np.log(table.vi) - math.log(VI))))
    im = int(np.argmin(np.abs(np.log(table.mass_ratio) - math.log(0.5))))
    y = np.abs(table.backscatter_ratio[j, :, im])
    d = table.depth.astype(float)
    sel = (d >= FIT_RANGE[0]) & (d <= FIT_RANGE[1])
    paper_slope_line(ax, d[sel], y[sel], PAPER["beta"], f"paper's slope −{PAPER['beta']:.3f} (shifted)")
    ax.set_ylabel("|v_b(dᵢ)/v(dᵢ)| (log scale)")
    ax.set_xlabel("impurity depth dᵢ (grain index, log scale)")
    ax.legend(fontsize=8, loc="upper right")
    numbers["beta"] = (table.fits.get("beta"), table.fits.get("beta_ci"))
    save(fig, out, "fig3b.png", dpi)


def fig5(out, dpi, tables, numbers):
    fig, ax = plt.subplots(figsize=(7.0, 5.4), layout="constrained")
    styles = {2.5: ("o", plt.get_cmap("Blues")), 3.0: ("s", plt.get_cmap("Oranges"))}
    res = {}
    for n, tab in tables.items():
        im = int(np.argmin(np.abs(np.log(tab.mass_ratio) - math.log(0.5))))
        rows = [int(np.argmin(np.abs(np.log(tab.vi) - math.log(v)))) for v in PAPER_VI]
        d = tab.depth.astype(float)
        sel = (d >= FIT_RANGE[0]) & (d <= FIT_RANGE[1])
        ys = np.abs(tab.peak_velocity[rows][:, :, im]) / tab.vi[rows][:, None]
        common = fit_common_exponent(d[sel], ys[:, sel])
        e, ci = common["exponent"], common["exponent_ci"]
        if n == 2.5:   # what the largest excursion would give instead of the first extremum
            big = fit_common_exponent(d[sel], tab.max_abs[rows][:, sel, im] / tab.vi[rows][:, None])
            numbers["max_abs_exponent"] = big["exponent"]
        res[n] = {"three_vi": (e, ci), "table": (tab.fits.get("alpha_plus_beta"), tab.fits.get("alpha_plus_beta_ci")),
                  "R": [(float(tab.vi[j]), float(common["prefactors"][k])) for k, j in enumerate(rows)]}
        marker, cmap = styles[n]
        scale = FIG5_SHIFT if n == 3.0 else 1.0
        J = len(rows)
        for k, j in enumerate(rows):
            cov = np.array([[common["cov"][k, k], common["cov"][k, J]], [common["cov"][J, k], common["cov"][J, J]]])
            plotting.plot_loglog_fit(d, ys[k], float(common["prefactors"][k]), e, cov, common["dof"],
                                     fit_range=FIT_RANGE, ax=ax, color=cmap(0.45 + 0.2 * k), marker=marker,
                                     scale=scale,
                                     label=f"n = {n:g}{f' (÷{scale:g})' if scale != 1 else ''}, vᵢ = {tab.vi[j]:g}")
        paper = PAPER["alpha_plus_beta"] if n == 2.5 else PAPER["alpha_plus_beta_n3"]
        ax.text(0.02, 0.12 if n == 2.5 else 0.04,
                f"n = {n:g}: slope {e:.3f} [{ci[0]:.3f}, {ci[1]:.3f}] (paper {paper:.3f})",
                transform=ax.transAxes, fontsize=8.5, color=cmap(0.8))
    numbers["fig5"] = res
    ax.set_xlabel("impurity depth dᵢ (grain index, log scale)")
    ax.set_ylabel("|v_r|/vᵢ, returned leading peak (log scale)")
    ax.set_title("Fig. 5: returned leading peak at the surface, one slope per contact law\n"
                 "(solid: fits over 40–900 with 95 % bands)", fontsize=10)
    ax.legend(fontsize=7.5, loc="upper right", ncol=2)
    save(fig, out, "fig5.png", dpi)


# -- Fig. 4: the up-going backscattered pulse ---------------------------------------------------------------------

def fig4(out, dpi, numbers, stride):
    depth = 700
    grains = tuple(range(2, depth - 9, stride))
    sc = paper_scene(depth=depth, velocity=VI)
    tt = one_way_time(sc)
    duration = 2.0 * float(tt[depth - 1]) * 1.02 + 1.0
    sc = sc.with_(sensor={"grains": grains, "duration": duration})
    res = simulate(sc)
    pri = simulate(sc.pristine().with_(solver={"method": res.method, "dt": res.dt}))
    loc, peak = [], []
    for g in grains:
        f = echo_features(res.t, res.trace(g) - pri.trace(g))
        if f is not None:
            loc.append(g)
            peak.append(f.peak_velocity)
    loc = np.array(loc, dtype=float)
    peak = np.array(peak)
    a = np.abs(peak)
    slope, icpt = np.polyfit(loc, a, 1)
    mid = (loc >= 100) & (loc <= 600)
    s_mid, i_mid = np.polyfit(loc[mid], a[mid], 1)
    numbers["fig4"] = {"slope_per_100": 100 * s_mid, "at_600": float(np.interp(600, loc, a)),
                       "at_100": float(np.interp(100, loc, a)), "sign": int(np.sign(np.median(peak)))}
    fig, ax = plt.subplots(figsize=(7.5, 4.5), layout="constrained")
    ax.plot(loc, a, ".-", color="tab:purple", ms=3, lw=0.7,
            label="leading peak of the up-going backscattered pulse (magnitude; it moves grains "
                  f"{'down' if np.median(peak) < 0 else 'up'})")
    xs = np.array([100.0, 600.0])
    ax.plot(xs, s_mid * xs + i_mid, "k--", lw=1.0,
            label=f"linear fit over 100–600: {100 * s_mid:+.2e} per 100 grains "
                  f"({100 * s_mid * 100 / np.mean(a[mid]):+.1f} % of the mean)")
    ax.axvline(depth, color="tab:orange", lw=3, alpha=0.4, label="impurities at 700–704")
    ax.set_xlim(0, depth + 20)
    ax.set_ylim(0, 1.1 * float(np.max(a)))     # absolute scale from zero, as the paper draws it
    ax.set_xlabel("location of the leading peak (grain index)")
    ax.set_ylabel("|v_b| (program units)")
    ax.set_title("Fig. 4: the reflected pulse climbs with a nearly constant leading peak (impurities at 700)",
                 fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    save(fig, out, "fig4.png", dpi)


# -- README -------------------------------------------------------------------------------------------------------

def ci_text(value, ci, digits=3):
    if value is None:
        return "n/a"
    if ci is None:
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} [{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]"


def local_slope_range(table, law="alpha_plus_beta"):
    rec = (table.fits or {}).get("local_slope") or {}
    d = np.asarray(rec.get("depth", []), dtype=float)
    vi = np.asarray(rec.get("vi", []), dtype=float)
    if d.size == 0 or vi.size == 0:
        return None
    j = int(np.argmin(np.abs(np.log(vi) - math.log(VI))))
    s = np.array([np.nan if x is None else x for x in rec[law][j]], dtype=float)
    sel = (d >= FIT_RANGE[0]) & (d <= FIT_RANGE[1]) & np.isfinite(s)
    return float(s[sel][0]), float(d[sel][0]), float(s[sel][-1]), float(d[sel][-1])


def differences(numbers, f5):
    """The README's paragraph on where our numbers and the paper's part, written from the numbers."""
    a, b = numbers["alpha"][0], numbers["beta"][0]
    apb = f5[2.5]["three_vi"][0]
    f2 = numbers["fig2"]
    f4 = numbers["fig4"]
    out = []
    if abs(b - PAPER["beta"]) > 0.01:
        out.append(f"Our β = {b:.3f} differs from the paper's {PAPER['beta']:.3f} although α and α+β agree with it, "
                   f"so our α + β = {a + b:.3f} exceeds the directly fitted α+β = {apb:.3f}. The reflection "
                   "coefficient is the least power-law-like of the three laws (its local slope rises steeply over the "
                   "fit range, last rows of the table), so its exponent depends on the depth range and on where and "
                   "how v_b is read: the paper read it when the reflected peak separated from the incident tail, we "
                   "read it by pristine subtraction 10 grains above the impurity.")
    change = f4["at_100"] / f4["at_600"] - 1.0
    out.append(f"The up-going pulse (Fig. 4) is not exactly flat: its leading peak changes by {100 * change:+.0f} % "
               "as it climbs from grain 600 to grain 100 (a weak linear law, as the paper says), and grows sharply "
               "within ~20 grains of the free surface.")
    dev = {n: f2[n][0] - HJK[n] for n in (3.5, 4.0)}
    if all(v > 0.01 for v in dev.values()):
        out.append("The Hong–Ji–Kim long-wave law describes α for n = 2.5 and 3; for n ≥ 3.5 our leading peak decays "
                   f"faster than it predicts ({f2[3.5][0]:.3f} and {f2[4.0][0]:.3f} against {HJK[3.5]:.3f} and "
                   f"{HJK[4.0]:.3f}): the pulse is then only a few grains wide and the continuum approximation "
                   "behind the law fails.")
    return " ".join(out)


def write_readme(out, numbers, tables, notes, seconds, quick):
    a, a_ci = numbers["alpha"]
    f2 = numbers["fig2"]
    f5 = numbers["fig5"]
    f4 = numbers["fig4"]
    b, b_ci = numbers["beta"]
    hertz = tables[2.5]
    ls = local_slope_range(hertz)
    lsb = local_slope_range(hertz, "beta")
    rows = [
        ("α, leading-peak decay v(d)/vᵢ ∝ d^−α (Hertz, vᵢ = 0.1, d = 40–900)", "1b", "0.250", ci_text(a, a_ci, 4)),
        ("α for n = 3, 3.5, 4 (same fit)", "2",
         "close to each other, well separated from Hertz",
         ", ".join(f"{f2[n][0]:.3f}" for n in (3.0, 3.5, 4.0))
         + " (Hong–Ji–Kim law " + ", ".join(f"{HJK[n]:.3f}" for n in (3.0, 3.5, 4.0)) + ")"),
        ("slope of v/vᵢ against elapsed time, n = 2.5, 3, 3.5, 4", "2", "—",
         ", ".join(f"{f2[n][2]:.3f}" for n in EXPONENTS)),
        ("β, reflection coefficient v_b/v(dᵢ) ∝ dᵢ^−β (Hertz, mass 0.5, vᵢ = 0.1)", "3b", "0.167", ci_text(b, b_ci)),
        ("backscattered leading peak at grain 2, v_b(2) (impurity at 500, vᵢ = 0.1)", "3a", "≈ −0.004",
         f"{numbers['vb2']:+.4f}  (v_r at grain 1: {numbers['vr_500']:+.4f})"),
        ("up-going backscattered peak against its location (impurity at 700)", "4",
         "flat; a very weak linear law",
         f"{f4['slope_per_100']:+.2e} per 100 grains: magnitude {f4['at_100']:.4f} at grain 100, "
         f"{f4['at_600']:.4f} at 600"),
        ("α+β, returned peak v_r/vᵢ = R(vᵢ)·dᵢ^−(α+β), Hertz, vᵢ = 0.01, 0.05, 0.1", "5", "0.417 (caption 0.416)",
         ci_text(*f5[2.5]["three_vi"])),
        ("α+β, n = 3, same three vᵢ", "5", "0.378", ci_text(*f5[3.0]["three_vi"]) if 3.0 in f5 else "n/a"),
        ("α+β over all the table's vᵢ (Hertz; n = 3)", "table", "—",
         f"{ci_text(*f5[2.5]['table'])}; " + (ci_text(*f5[3.0]["table"]) if 3.0 in f5 else "n/a")),
        ("R(vᵢ) for vᵢ = 0.01, 0.05, 0.1 (Hertz)", "5", "depends only weakly on vᵢ",
         ", ".join(f"{r:.3f}" for _, r in sorted(f5[2.5]["R"]))),
        ("α + β (Fig. 1b + Fig. 3b) against the fitted α+β (Hertz)", "1b, 3b, 5", "0.250 + 0.167 = 0.417",
         f"{a:.3f} + {b:.3f} = {a + b:.3f} against {f5[2.5]['three_vi'][0]:.3f}"),
    ]
    if ls:
        rows.append(("local slope of the returned peak, Hertz, vᵢ = 0.1", "table", "one straight line",
                     f"{ls[0]:.3f} at d ≈ {ls[1]:.0f} rising to {ls[2]:.3f} at d ≈ {ls[3]:.0f}"))
    if lsb:
        rows.append(("local slope of the reflection coefficient (β), Hertz", "table", "one straight line",
                     f"{lsb[0]:.3f} at d ≈ {lsb[1]:.0f} rising to {lsb[2]:.3f} at d ≈ {lsb[3]:.0f}"))
    rows.append(("energy of the chain during Fig. 1(a)", "1a", "constant",
                 f"constant to {numbers['energy_drift']:.1e} (relative)"))
    lines = [
        "# The paper's figures, regenerated",
        "",
        "Generated by `python examples/paper_figures.py" + (" --quick" if quick else "") + "` "
        "(a few seconds) from minefinder's simulator (Figs. 1a, 1b, 2, 3a, 4) and the shipped calibration "
        "tables (Figs. 3b, 5). Program units throughout (length 1e-5 m, time 1.0102 ms, g = 1); the paper's "
        "chain: N = 1000, a = 5657, five impurity grains of mass 0.5, impulse vᵢ = 0.1 unless stated.",
        "",
        "## The paper's values beside ours",
        "",
        "| quantity | fig. | paper | minefinder |",
        "|---|---|---|---|",
    ] + [f"| {q} | {f} | {p} | {o} |" for q, f, p, o in rows] + [
        "",
        "Brackets are 95 % confidence intervals of the least-squares slope. They describe the scatter of the "
        "points about a straight line, which is mostly the laws' curvature: the local slopes drift with depth "
        "(see `table-n2.5.png`), so a fitted exponent depends on the depth range and on how the grid samples it.",
        "",
        "Definitions: v(d) is each grain's first downward velocity maximum as the pulse passes; the echo is the "
        "top grain's velocity minus the pristine chain's; v_r is the echo's first extremum (signed; a light "
        "impurity pulls the top grain down first); v_b is the first extremum of the (impurity − pristine) velocity "
        "10 grains above the impurity, which removes the incident pulse and its tail exactly where the paper "
        "waited for the reflected peak to separate. Taking the echo's largest excursion instead of its first "
        f"extremum gives a wrong α+β = {numbers['max_abs_exponent']:.3f} (same depths and impulses).",
        "",
        "Where we differ. " + differences(numbers, f5),
        "",
    ]
    if notes:
        lines += ["Notes on this run:", ""] + [f"* {x}" for x in notes] + [""]
    lines += ["## Figures", ""]
    captions = {
        "fig1a.png": "Fig. 1(a): snapshots of the down-going pulse (downward velocity against grain index).",
        "fig1b.png": "Fig. 1(b): leading peak against its location, log-log; slope −α.",
        "fig2.png": "Fig. 2: leading peak against elapsed time for n = 2.5, 3, 3.5, 4.",
        "fig3a.png": "Fig. 3(a): scattering by five light grains at 500; the echo at grains 1 and 2.",
        "fig3b.png": "Fig. 3(b): reflection coefficient of the leading peak against the impurity's depth; slope −β.",
        "fig4.png": "Fig. 4: leading peak of the up-going backscattered pulse against its location (linear axes).",
        "fig5.png": f"Fig. 5: returned leading peak at the surface, n = 2.5 and 3 (÷ {FIG5_SHIFT:g}; the paper "
                    "used 1.1, too little to separate ours), three impulses.",
        "table-n2.5.png": "The Hertz table's laws with fits and 95 % bands, and their local slopes against depth "
                          "(`minefinder plot table`).",
    }
    for name, cap in captions.items():
        lines += [f"**{cap}**", "", f"![{name}]({name})", ""]
    if (out / "detection_roc.png").is_file():    # written by examples/detection_roc.py, not by this script
        lines += ["## Beyond the paper", "",
                  "**Detection of five light grains in noisy records: ROC curves of `minefinder.estimate` for three "
                  "depths and four matched-filter SNRs (`python examples/detection_roc.py`, about 75 s).**", "",
                  "![detection_roc.png](detection_roc.png)", ""]
    (out / "README.md").write_text("\n".join(lines), encoding="utf-8")
    print(f"  wrote {out / 'README.md'}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="coarser Fig. 4 and lower-resolution pictures")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default: docs/figures for a full run, a new temporary folder with --quick, "
                         "so a quick run never overwrites the committed figures)")
    ap.add_argument("--tables", type=Path, default=None, help="directory of paper-n<n>.npz tables")
    args = ap.parse_args(argv)
    out = args.out
    if out is None:
        out = (Path(tempfile.mkdtemp(prefix="paper_figures-")) if args.quick
               else Path(__file__).resolve().parents[1] / "docs" / "figures")
    out.mkdir(parents=True, exist_ok=True)
    dpi = 70 if args.quick else 110
    t0 = time.perf_counter()
    numbers, notes = {}, []
    with tempfile.TemporaryDirectory() as work:
        print("Fig. 1 (a, b)")
        fig1(out, dpi, numbers)
        print("Fig. 2")
        fig2(out, dpi, numbers)
        print("Fig. 3(a)")
        fig3a(out, dpi, numbers)
        print("Fig. 4")
        fig4(out, dpi, numbers, stride=12 if args.quick else 2)
        print("Figs. 3(b), 5 from the tables")
        tables = {n: get_table(n, args.tables, work, notes) for n in (2.5, 3.0)}
        fig3b(out, dpi, tables[2.5], numbers)
        fig5(out, dpi, tables, numbers)
        save(plotting.table_report(tables[2.5]), out, "table-n2.5.png", dpi)
    seconds = time.perf_counter() - t0
    write_readme(out, numbers, tables, notes, seconds, args.quick)
    print(f"done in {seconds:.1f} s")


if __name__ == "__main__":
    main()
