"""Accuracy and speed of `estimate` on fresh synthetic cases, beside the paper's power-law inversion.

Run: ``python benchmarks/bench_estimate.py [--cases 40] [--out benchmarks/results/estimate.md]``.

Accuracy: for both shipped tables (n = 2.5, 3) it simulates buried impurities off the calibration grids (depth,
vᵢ and mass between grid points; shallow, mid and near-wall depths), estimates their depth noiselessly and with
white noise at SNR 20 (σ = |leading peak| / 20), and compares with the paper's amplitude-only power law
``d = (|v_r| / (vᵢ R(vᵢ)))^(-1/(α+β))`` evaluated with the table's own fits and our measured v_r.
Speed: the Python call on a 15 000-sample record (best of 7, warm) and one CLI process on the same record
(best of 3), each against the time to load the table and against `import numpy` in a fresh process (the same-run
baselines the machine's noise cancels from).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from minefinder.inversion import estimate
from minefinder.scene import Impurity, paper_scene
from minefinder.signal_io import write_signal
from minefinder.echo import echo_features
from minefinder.forward import pristine_twin, simulate
from minefinder.tables import load_default_table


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
    rng = np.random.default_rng(31)
    rows = []
    for exponent in (2.5, 3.0):
        tab = load_default_table(exponent)
        groups = {"shallow (< 80)": cases(rng, tab, n_cases // 4, 20, 79),
                  "mid (80-900)": cases(rng, tab, n_cases // 2, 80, 900),
                  "near wall (900-945)": cases(rng, tab, n_cases // 4, 901, 945),
                  # the power law is the paper's for its reflector, mass 0.5: compare it there fairly
                  "all, mass 0.5 only": cases(rng, tab, n_cases // 2, 20, 945, masses=(0.5,))}
        for group, cs in groups.items():
            err, err_noisy, cover, pl = [], [], [], []
            for d, vi, m in cs:
                res = simulate(paper_scene(depth=None, velocity=vi, exponent=exponent).with_(
                    impurities=[Impurity(depth=d, count=5, mass=m)]))
                est = estimate(res, vi, table=tab)
                err.append(abs(est.depth - d))
                if est.depth_powerlaw is not None:
                    pl.append(abs(est.depth_powerlaw - d))
                f = echo_features(res.t, res.v - pristine_twin(res).v, t_max=0.97 * 2 * res.model.travel_time()[-1])
                noisy = res.v + rng.normal(0.0, abs(f.peak_velocity) / 20.0, res.v.size)
                en = estimate((res.t, noisy), vi, table=tab)
                err_noisy.append(abs(en.depth - d))
                cover.append(en.depth_interval[0] <= d <= en.depth_interval[1])
            rows.append(dict(exponent=exponent, group=group, cases=len(cs), median=np.median(err), worst=np.max(err),
                             noisy_median=np.median(err_noisy), noisy_worst=np.max(err_noisy),
                             coverage=np.mean(cover), powerlaw_median=np.median(pl), powerlaw_worst=np.max(pl)))
    return rows


def speed():
    tab = load_default_table(2.5)
    res = simulate(paper_scene(depth=700, velocity=0.05).with_(sensor={"duration": 29.998}))
    assert res.t.size == 15000
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "record.csv"
        write_signal(path, res.t, res.v)
        t_load = min(_timed(lambda: load_default_table(2.5)) for _ in range(7))
        estimate(res, 0.05, table=tab)
        t_py = min(_timed(lambda: estimate(res, 0.05, table=tab)) for _ in range(7))
        cli = [sys.executable, "-m", "minefinder", "estimate", str(path), "--vi", "0.05", "--json"]
        subprocess.run(cli, capture_output=True, check=True)
        t_cli = min(_timed(lambda: subprocess.run(cli, capture_output=True, check=True)) for _ in range(3))
        t_np = min(_timed(lambda: subprocess.run([sys.executable, "-c", "import numpy"], check=True))
                   for _ in range(3))
    return dict(samples=res.t.size, load=t_load, python=t_py, cli=t_cli, numpy_process=t_np)


def _timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=40, help="cases per exponent (noiseless and noisy each)")
    ap.add_argument("--out", type=Path, default=None, help="also write the markdown report here")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = accuracy(args.cases)
    sp = speed()
    lines = ["# estimate: accuracy on fresh synthetic cases and speed", "",
             "Depth errors in grains (|estimate − truth|); noisy: σ = |leading peak| / 20; coverage of the 90 % "
             "intervals under that noise; power law: the paper's amplitude-only inversion (its law is for mass "
             "0.5: the rows with other masses show what it does to a reflector it was not fitted for).", "",
             "| n | depths | cases | median | worst | noisy median | noisy worst | 90 % coverage | power law median "
             "| power law worst |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['exponent']:g} | {r['group']} | {r['cases']} | {r['median']:.3f} | {r['worst']:.3f} | "
                     f"{r['noisy_median']:.3f} | {r['noisy_worst']:.3f} | {r['coverage']:.0%} | "
                     f"{r['powerlaw_median']:.1f} | {r['powerlaw_worst']:.1f} |")
    lines += ["", f"Speed on a {sp['samples']}-sample record (warm): Python `estimate` {sp['python'] * 1e3:.0f} ms "
              f"(table load {sp['load'] * 1e3:.0f} ms, once per process); one CLI process "
              f"`minefinder estimate --json` {sp['cli']:.2f} s, against {sp['numpy_process']:.2f} s for a process "
              f"that only imports numpy ({sp['cli'] / sp['numpy_process']:.1f}×).",
              "", f"(benchmark ran {time.perf_counter() - t0:.0f} s)"]
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
