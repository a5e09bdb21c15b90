"""Speed and accuracy of `estimate` (the simulator-in-the-loop, multi-echo inversion) on 15 001-sample records.

Run: ``PYTHONPATH=. python benchmarks/bench_estimate.py [--out benchmarks/results/estimate.md] [--no-baseline]``.

Each record is made with minefinder's simulator (the paper's chain, vᵢ = 0.05, duration 30, sample interval
0.002) and estimated warm (numba's cache loaded, the shipped tables loaded once) with the simulation cache
cleared before every call. Per record: CPU seconds of the process (``time.process_time``, all threads: the
machine is shared, so wall seconds depend on its load), wall seconds, number of simulations, CPU seconds
inside ``simulate`` (summed per thread) and the depth errors against the truth.

Baseline, measured in the same run (``--no-baseline`` skips it): the same records with the rules the
inversion had before its speed work (every object alternative of a wall-like echo fitted to the end and
restarted, every grain count of the count search fitted to the end, one simulation at a time:
``sequential.RIVAL = inf``, ``runcache.THREADS = 1``). The report gives both and their ratio.

``--accuracy N`` also runs the older sweep of fresh synthetic single impurities (both shipped exponents,
noiseless and at SNR 20, N cases per exponent) through the current `estimate`; it takes minutes.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import time
from pathlib import Path

import numpy as np

import minefinder.forward as forward
from minefinder.echo import echo_features
from minefinder.forward import pristine_twin, simulate
from minefinder.inversion import estimate
from minefinder.inversion import runcache, sequential, simmodel
from minefinder.scene import Impurity, paper_scene
from minefinder.tables import load_default_table

VI = 0.05
SECTION = "## Simulator-in-the-loop estimate (multi-echo)"


def record(objects, grains=1000, exponent=2.5, duration=30.0):
    sc = paper_scene(depth=None, velocity=VI, exponent=exponent).with_(
        chain={"grains": grains}, impurities=[Impurity(depth=d, count=5, mass=m) for d, m in objects],
        sensor={"duration": duration})
    return simulate(sc)


def records():
    """(name, (t, v), told exponent, true objects, true chain length)."""
    rng = np.random.default_rng(7)
    out = []
    for name, objs, grains, told in [("1 object (455, m 0.5)", [(455, 0.5)], 1000, 2.5),
                                     ("2 objects (310 m 0.5, 640 m 2)", [(310, 0.5), (640, 2.0)], 1000, 2.5),
                                     ("pristine", [], 1000, 2.5),
                                     ("N = 600 chain, object 400 (m 0.5)", [(400, 0.5)], 600, 2.5),
                                     ("1 object (455, m 0.5), no --exponent", [(455, 0.5)], 1000, None),
                                     ("2 objects (250 m 2, 700 m 0.5), no --exponent", [(250, 2.0), (700, 0.5)],
                                      1000, None)]:
        res = record(objs, grains)
        out.append((name, (res.t, res.v), told, objs, grains))
    res = record([(380, 0.5)])
    f = echo_features(res.t, res.v - pristine_twin(res).v, t_max=0.97 * 2 * res.model.travel_time()[-1])
    sigma = abs(f.peak_velocity) / 20.0
    out.append(("noisy (380, m 0.5; SNR 20)", (res.t, res.v + rng.normal(0.0, sigma, res.v.size)), 2.5,
                [(380, 0.5)], 1000))
    return out


class _SimClock:
    """Wraps ``minefinder.forward.simulate``: CPU seconds inside it, summed over the threads that call it."""

    def __init__(self):
        self.cpu = 0.0
        self._orig = forward.simulate

    def __enter__(self):
        def timed(*a, **k):
            c0 = time.thread_time()
            try:
                return self._orig(*a, **k)
            finally:
                self.cpu += time.thread_time() - c0
        forward.simulate = timed
        return self

    def __exit__(self, *exc):
        forward.simulate = self._orig


def run(rec):
    name, sig, told, objs, grains = rec
    simmodel.clear_cache()
    with _SimClock() as clock:
        c0, w0 = time.process_time(), time.perf_counter()
        est = estimate(sig, VI, exponent=told)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    truth = sorted(d for d, _ in objs)
    found = [e.depth for e in est.echoes]
    if len(found) == len(truth):
        errs = [abs(a - b) for a, b in zip(found, truth)]
        cover = all(e.depth_interval[0] <= d <= e.depth_interval[1] for e, d in zip(est.echoes, truth))
    else:
        errs, cover = None, False
    bot = None if est.bottom is None else abs(est.bottom.depth - grains)
    return dict(name=name, cpu=cpu, wall=wall, sims=int(est.timing["sims"]), sim_cpu=clock.cpu, errs=errs,
                cover=cover, bottom=bot, n_found=len(found), n_true=len(truth), warnings=len(est.warnings),
                exponent=est.exponent)


def features_path():
    """Seconds of :func:`estimate_from_features` (the table-only path: nothing simulated), best of 7."""
    from minefinder.inversion import estimate_from_features

    estimate_from_features(-2.0e-3, 13.28, VI, exponent=2.5)
    best = math.inf
    for _ in range(7):
        t0 = time.perf_counter()
        estimate_from_features(-2.0e-3, 13.28, VI, exponent=2.5)
        best = min(best, time.perf_counter() - t0)
    return best


def baseline_rules():
    """Switch to the rules before the speed work; returns a function restoring the current ones."""
    old = sequential.RIVAL, runcache.THREADS, sequential._object_fit
    fit = sequential._object_fit

    def every_restart(ctx, objects, T, a, N, sel, ladder=False, rival=math.inf):
        return fit(ctx, objects, T, a, N, sel, ladder, rival if objects else math.inf)   # grain-count search

    sequential.RIVAL, runcache.THREADS, sequential._object_fit = math.inf, 1, every_restart

    def restore():
        sequential.RIVAL, runcache.THREADS, sequential._object_fit = old
    return restore


def speed(with_baseline=True):
    recs = records()
    estimate(record([(100, 0.5)], duration=5.0), VI, exponent=2.5)     # numba cache and tables loaded
    rows = []
    for rec in recs:
        row = run(rec)
        if with_baseline:
            restore = baseline_rules()
            try:
                row["base"] = run(rec)
            finally:
                restore()
        rows.append(row)
        print(_line(row), flush=True)
    return rows


def _errs(r):
    if r["errs"] is None:
        return f"{r['n_found']} found of {r['n_true']}"
    return ", ".join(f"{e:.4f}" for e in r["errs"]) or "–"


def _line(r):
    bottom = "–" if r["bottom"] is None else f"{r['bottom']:.3f}"
    s = (f"| {r['name']} | {r['cpu']:.2f} | {r['wall']:.2f} | {r['sims']} | {r['sim_cpu']:.2f} | {_errs(r)} | "
         f"{bottom} |")
    if "base" in r:
        b = r["base"]
        s += (f" {b['cpu']:.2f} | {b['sims']} | {_errs(b)} | {b['cpu'] / r['cpu']:.1f}× |")
    return s


def report(rows, seconds):
    base = "base" in rows[0]
    head = ("| record | CPU s | wall s | simulations | CPU s in `simulate` | depth error (grains) | bottom error |"
            + (" before: CPU s | before: simulations | before: depth error | CPU ratio |" if base else ""))
    sep = "|---" * (7 + (4 if base else 0)) + "|"
    load = os.getloadavg()
    lines = [SECTION, "",
             f"`PYTHONPATH=. python benchmarks/bench_estimate.py` (warm: numba cache and shipped tables loaded; simulation cache "
             f"cleared per record), 15 001-sample records of the paper's chain (vᵢ = 0.05, duration 30), "
             f"`estimate(record, 0.05, exponent=…)`. Shared 2-core machine, load average at the end "
             f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (1 / 5 / 15 min): CPU "
             "seconds (`process_time`, all threads) are the figure to compare, wall seconds show the load. "
             "*before*: the same records, same run, with the rules before the speed work (object alternatives "
             "of a wall-like echo and every grain count fitted to the end and restarted, one simulation at a time).",
             "", head, sep]
    lines += [_line(r) for r in rows]
    cpu = [r["cpu"] for r in rows]
    lines += ["", f"CPU per record: median {np.median(cpu):.2f} s, max {max(cpu):.2f} s"
              + (f"; before: median {np.median([r['base']['cpu'] for r in rows]):.2f} s, max "
                 f"{max(r['base']['cpu'] for r in rows):.2f} s." if base else ".")
              + f" Wall per record on the 2 cores: median {np.median([r['wall'] for r in rows]):.2f} s, max "
              f"{max(r['wall'] for r in rows):.2f} s (the fits prefetch the next simulation on a second thread, "
              "so CPU exceeds wall when a core is free).",
              "", f"The table-only path that remains, `estimate_from_features` (features measured elsewhere, nothing "
              f"simulated): {features_path() * 1e3:.0f} ms per call (best of 7, table loaded from disk each call). "
              "The speed and accuracy table at the top of this file is the earlier table-interpolant inversion of "
              "a record, which `estimate` no longer runs.", "", f"(benchmark ran {seconds:.0f} s)"]
    return "\n".join(lines)


def write_section(path, text):
    """Replace this benchmark's section of ``path`` (from its heading to the next ``## ``), leaving the rest."""
    doc = path.read_text(encoding="utf-8")
    pat = re.compile(r"^## Simulator-in-the-loop estimate \(multi-echo\)[^\n]*\n.*?(?=^## |\Z)", re.S | re.M)
    if pat.search(doc):
        doc = pat.sub(lambda _: text.rstrip() + "\n\n", doc, count=1)
    else:
        doc = doc.rstrip() + "\n\n" + text + "\n"
    path.write_text(doc, encoding="utf-8")


def cases(rng, table, n, lo, hi, masses=(0.3, 0.4, 0.5, 0.6, 0.7)):
    grid = set(int(d) for d in table.depth)
    lv = np.log(table.vi)
    out = []
    while len(out) < n:
        d = int(rng.integers(lo, hi + 1))
        if d in grid:
            continue
        k = int(rng.integers(0, lv.size - 1))
        vi = float(np.exp(lv[k] + rng.uniform(0.25, 0.75) * (lv[k + 1] - lv[k])))
        out.append((d, vi, float(rng.choice(masses))))
    return out


def accuracy(n_cases):
    """Depth errors on fresh single impurities (off the tables' grids), noiseless and at SNR 20."""
    rng = np.random.default_rng(31)
    rows = []
    for exponent in (2.5, 3.0):
        tab = load_default_table(exponent)
        groups = {"shallow (< 80)": cases(rng, tab, n_cases // 4, 20, 79),
                  "mid (80-900)": cases(rng, tab, n_cases // 2, 80, 900),
                  "near wall (900-945)": cases(rng, tab, n_cases // 4, 901, 945)}
        for group, cs in groups.items():
            err, err_noisy, cover = [], [], []
            for d, vi, m in cs:
                res = simulate(paper_scene(depth=None, velocity=vi, exponent=exponent).with_(
                    impurities=[Impurity(depth=d, count=5, mass=m)]))
                est = estimate(res, vi, table=tab)
                err.append(abs(est.depth - d) if est.detected else math.inf)
                f = echo_features(res.t, res.v - pristine_twin(res).v, t_max=0.97 * 2 * res.model.travel_time()[-1])
                noisy = res.v + rng.normal(0.0, abs(f.peak_velocity) / 20.0, res.v.size)
                en = estimate((res.t, noisy), vi, table=tab)
                err_noisy.append(abs(en.depth - d) if en.detected else math.inf)
                cover.append(bool(en.detected and en.depth_interval[0] <= d <= en.depth_interval[1]))
            rows.append(f"| {exponent:g} | {group} | {len(cs)} | {np.median(err):.3f} | {np.max(err):.3f} | "
                        f"{np.median(err_noisy):.3f} | {np.max(err_noisy):.3f} | {np.mean(cover):.0%} |")
    return ["| n | depths | cases | median | worst | noisy median | noisy worst | 90 % coverage |",
            "|---|---|---|---|---|---|---|---|"] + rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="replace the multi-echo section of this markdown file")
    ap.add_argument("--no-baseline", action="store_true", help="skip the same-run baseline (half the time)")
    ap.add_argument("--accuracy", type=int, default=0, metavar="N", help="also run the accuracy sweep")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = speed(not args.no_baseline)
    text = report(rows, time.perf_counter() - t0)
    print(text)
    if args.accuracy:
        print("\n".join(accuracy(args.accuracy)))
    if args.out:
        write_section(args.out, text)


if __name__ == "__main__":
    main()
