#!/usr/bin/env python
"""How reliably does minefinder detect a buried impurity in a noisy record? ROC curves by simulation.

    python examples/detection_roc.py [--quick] [--out PICTURE.png] [--trials N] [--seed S]

For each depth, the paper's chain (Hertz, vᵢ = 0.1) is simulated once with five light grains (mass 0.5) at that
depth and once without (its pristine twin, same step). Each trial adds fresh white Gaussian noise of standard
deviation σ to both records and runs :func:`minefinder.inversion.estimate` on each (noise σ estimated from the
record, as a user would). The detection statistic of the impurity records against that of the empty records,
swept over every threshold, gives the ROC curve: detection probability P_D against false-alarm probability P_FA.

SNR here is the matched-filter signal-to-noise ratio ``‖echo‖₂ / σ`` (the root sum of squares of the echo over
the searched record, divided by σ): the statistic a detector that knew the echo and its arrival exactly would
reach on average. It makes depths comparable, whereas the per-sample ratio ``|v_r|/σ`` (printed too) does not: a deep
echo is long and carries its energy in many samples. The marked points are the estimator's own threshold
(``estimate``'s default false-alarm probability 1e-3 per record); the last panel compares its P_D there with a
detector that knows the echo and its arrival (``Φ(SNR − 3.09)`` at P_FA 1e-3) and with the same known echo at the
estimator's higher threshold ``z_th``, raised because it scans every arrival time (``Φ(SNR − z_th)``).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path
from statistics import NormalDist

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from minefinder import plotting
from minefinder.echo import search_end
from minefinder.inversion import estimate
from minefinder.scene import paper_scene
from minefinder.forward import pristine_twin, simulate
from minefinder.tables import load_default_table, load_table

VI = 0.1


def records(depth, table):
    """(t, impurity record, pristine record, echo energy, |v_r|) up to the table's wall-echo time."""
    wall = float(np.interp(math.log(VI), np.log(table.vi), table.wall_echo_time))
    res = simulate(paper_scene(depth=depth, velocity=VI).with_(sensor={"duration": wall}))
    twin = pristine_twin(res)
    echo = res.v - twin.v
    searched = res.t <= search_end(res.t[-1], wall)      # the window estimate searches
    clean = estimate((res.t, res.v), VI, table=table)
    return res.t, res.v, twin.v, float(np.sqrt(np.sum(echo[searched] ** 2))), abs(clean.peak_velocity)


def roc(signal_stats, null_stats):
    """P_FA and P_D at every threshold (the union of both samples), from (0, 0) to (1, 1)."""
    s = np.sort(np.asarray(signal_stats))
    n = np.sort(np.asarray(null_stats))
    th = np.unique(np.concatenate((s, n, [np.inf])))[::-1]
    pd = 1.0 - np.searchsorted(s, th, side="left") / s.size
    pfa = 1.0 - np.searchsorted(n, th, side="left") / n.size
    return pfa, pd


def auc(pfa, pd):
    return float(np.trapezoid(pd, pfa))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="two depths, two SNRs, 25 trials (seconds)")
    ap.add_argument("--out", type=Path, default=None,
                    help="picture to write (default: docs/figures/detection_roc.png for a full run, a new "
                         "temporary folder with --quick, so a quick run never overwrites the committed figure)")
    ap.add_argument("--trials", type=int, default=None, help="noisy records per case (default 150; quick 25)")
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--table", type=Path, default=None, help="calibration table (default: the shipped Hertz one)")
    args = ap.parse_args(argv)
    if args.out is None:
        args.out = (Path(tempfile.mkdtemp(prefix="detection_roc-")) / "detection_roc.png" if args.quick
                    else Path(__file__).resolve().parents[1] / "docs" / "figures" / "detection_roc.png")
    depths = (150, 600) if args.quick else (100, 400, 800)
    snrs = (3.0, 5.0) if args.quick else (3.0, 4.0, 5.0, 6.0)
    trials = args.trials or (25 if args.quick else 150)
    table = load_table(args.table) if args.table else load_default_table(2.5)
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()

    results = {}
    threshold = None
    for depth in depths:
        t, v_imp, v_pri, energy, vr = records(depth, table)
        for snr in snrs:
            sigma = energy / snr
            zs, zn, errs = [], [], []
            for _ in range(trials):
                e_s = estimate((t, v_imp + rng.normal(0.0, sigma, t.size)), VI, table=table)
                e_n = estimate((t, v_pri + rng.normal(0.0, sigma, t.size)), VI, table=table)
                zs.append(e_s.detection_statistic)
                zn.append(e_n.detection_statistic)
                threshold = e_s.detection_threshold
                if e_s.detected and e_s.depth is not None:
                    errs.append(e_s.depth - depth)
            results[(depth, snr)] = dict(zs=np.array(zs), zn=np.array(zn), sigma=sigma, per_sample=vr / sigma,
                                         errs=np.array(errs))
        print(f"depth {depth}: done ({time.perf_counter() - t0:.1f} s)")

    fig, axes = plt.subplots(1, len(depths) + 1, figsize=(4.2 * (len(depths) + 1), 4.4), layout="constrained")
    colors = plt.get_cmap("viridis")(np.linspace(0.1, 0.85, len(snrs)))
    print(f"\n{'depth':>5} {'SNR':>4} {'|v_r|/σ':>8} {'σ':>9} {'AUC':>6} {'P_D':>6} {'P_FA':>6} {'depth err':>10}")
    ideal = NormalDist()
    for ax, depth in zip(axes, depths):
        for snr, color in zip(snrs, colors):
            r = results[(depth, snr)]
            pfa, pd = roc(r["zs"], r["zn"])
            a = auc(pfa, pd)
            pd_th = float(np.mean(r["zs"] > threshold))
            pfa_th = float(np.mean(r["zn"] > threshold))
            r.update(auc=a, pd_th=pd_th, pfa_th=pfa_th)
            ax.step(np.maximum(pfa, 0.5 / trials), pd, where="post", color=color, lw=1.4,
                    label=f"SNR {snr:g} (|v_r|/σ = {r['per_sample']:.2f}), AUC {a:.3f}")
            ax.plot([max(pfa_th, 0.5 / trials)], [pd_th], "o", color=color, mec="k", ms=6)
            err = f"{np.median(np.abs(r['errs'])):.2f}" if r["errs"].size else "—"
            print(f"{depth:>5} {snr:>4g} {r['per_sample']:>8.3f} {r['sigma']:>9.2e} {a:>6.3f} {pd_th:>6.2f} "
                  f"{pfa_th:>6.3f} {err:>10}")
        xs = np.geomspace(0.5 / trials, 1, 50)
        ax.plot(xs, xs, ":", color="0.5", lw=0.8, label="chance")
        ax.set_xscale("log")
        ax.set_xlim(0.3 / trials, 1.05)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel(f"false-alarm probability P_FA (0 drawn at {0.5 / trials:.2g})")
        ax.set_ylabel("detection probability P_D")
        ax.set_title(f"impurity at depth {depth} (vᵢ = {VI:g}, Hertz)", fontsize=10)
        ax.legend(fontsize=7, loc="lower right")
    ax = axes[-1]
    grid = np.linspace(min(snrs) - 1, max(snrs) + 1, 100)
    z_known = ideal.inv_cdf(1 - 1e-3)
    ax.plot(grid, [ideal.cdf(x - z_known) for x in grid], "k:", lw=1.0,
            label=f"known echo and arrival: Φ(SNR − {z_known:.2f})")
    ax.plot(grid, [ideal.cdf(x - threshold) for x in grid], "k--", lw=1.0,
            label=f"known echo, scan's threshold: Φ(SNR − {threshold:.2f})")
    for depth, marker in zip(depths, "os^"):
        ax.plot(snrs, [results[(depth, s)]["pd_th"] for s in snrs], marker + "-", ms=6, label=f"depth {depth}")
    ax.set_xlabel("matched-filter SNR ‖echo‖₂/σ")
    ax.set_ylabel("P_D at the estimator's threshold (P_FA 1e-3)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title("P_D at the default threshold (the dots at left)", fontsize=10)
    ax.legend(fontsize=7.5, loc="upper left")
    fig.suptitle(f"minefinder.estimate on noisy records: {trials} records with and {trials} without five light "
                 f"grains per case (seed {args.seed}); SNR = ‖echo‖₂/σ", fontsize=10)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    plotting.save_figure(fig, args.out, dpi=70 if args.quick else 100)
    null_all = np.concatenate([r["zn"] for r in results.values()])
    print(f"\nempty records above the threshold {threshold:.2f}: {int(np.sum(null_all > threshold))} of "
          f"{null_all.size} (nominal rate 1e-3)")
    print(f"wrote {args.out} in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
