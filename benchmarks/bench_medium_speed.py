"""Seconds of the estimate in a fitted medium (``medium="fit"``) and of the full-waveform refinement, per record.

Run: ``python benchmarks/bench_medium_speed.py [--repeats 3]``; prints a Markdown table (wall and CPU seconds of
the calling process, both threads; median and best of the repeats), each figure beside the machine's load.

Every record is timed in a warm process (kernel loaded, scikit-learn imported, worker thread started by a
warm-up record of another medium) with the simulation cache cleared first, so no record reuses another's
simulations; the refinement is timed after its record's estimate, on that estimate (it reuses nothing the
estimate simulated: its own runs are at the fine step). Records: the paper's chain, vᵢ = 0.1 told exactly,
``exponent=2.5``; the noisy two-object record is the one the medium issue names (objects of mass 0.5 at 300 and
520, a × 1.25, white noise σ = 2e-5).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from minefinder.forward.simulate import simulate
from minefinder.inversion import simmodel
from minefinder.inversion.medium_estimate import estimate_in_medium
from minefinder.inversion.refine import refine
from minefinder.scene import Impurity, paper_scene

VI = 0.1
GAMMA_20 = 0.94048       # 20 % leading-peak loss over 500 grains at vᵢ = 0.1


def _record(depth, *, extra=None, noise=0.0, noise_seed=0, **chain):
    sc = paper_scene(depth=depth, velocity=VI, **chain)
    if extra is not None:
        sc = sc.with_(impurities=sc.impurities + (Impurity(depth=extra, count=5, mass=0.5),))
    if depth is None:
        sc = sc.with_(sensor={"duration": 25.0})
    if chain.get("damping"):
        sc = sc.with_(solver={"method": "srkn4", "dt": 5e-4})
    r = simulate(sc)
    v = r.v + (np.random.default_rng(noise_seed).normal(0.0, noise, r.v.size) if noise else 0.0)
    return r.t, v


#: name, record arguments, white-noise σ told to the estimate, whether to time the refinement too
CASES = [
    ("a × 1.25 @ 463", dict(depth=463, contact_coefficient=5657 * 1.25), None, False),
    ("a × 0.9 @ 788", dict(depth=788, contact_coefficient=5657 * 0.9), None, False),
    ("damping 20 % @ 463", dict(depth=463, damping=GAMMA_20), None, False),
    ("pristine", dict(depth=None), None, False),
    ("mass spread 3 % @ 463", dict(depth=463, mass_spread=0.03, seed=11), None, False),
    ("diameter spread 3 % @ 463, seed 12", dict(depth=463, diameter_spread=0.03, seed=12), None, False),
    ("300 + 520, a × 1.25, σ = 2e-5", dict(depth=300, extra=520, noise=2e-5, noise_seed=3,
                                           contact_coefficient=5657 * 1.25), 2e-5, True),
]


def _timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    warm = _record(400, contact_coefficient=5657 * 0.9)
    estimate_in_medium(warm, VI, exponent=2.5)
    rows = []
    for name, kw, noise, do_refine in CASES:
        rec = _record(**kw)
        est_w, est_c, ref_w, ref_c = [], [], [], []
        for _ in range(a.repeats):
            simmodel.clear_cache()
            res, w, c = _timed(lambda: estimate_in_medium(rec, VI, exponent=2.5, noise=noise))
            est_w.append(w)
            est_c.append(c)
            if do_refine:
                ref, w, c = _timed(lambda: refine(rec, res.estimate, res.medium, noise=noise))
                ref_w.append(w)
                ref_c.append(c)
        e = res.estimate
        depths = ", ".join(f"{x.depth:.2f}" for x in e.echoes) or "not detected"
        refined = (f"{statistics.median(ref_w):.2f} ({min(ref_w):.2f}) / {statistics.median(ref_c):.2f}"
                   if ref_w else "—")
        rows.append(f"| {name} | {statistics.median(est_w):.2f} ({min(est_w):.2f}) | {statistics.median(est_c):.2f} "
                    f"| {refined} | {depths} | {os.getloadavg()[0]:.1f} |")
        print(rows[-1], flush=True)
    print("\n| record | estimate wall s, median (best) | estimate CPU s | refine wall s, median (best) / CPU s "
          "| depths | load (1 min) |\n|---|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
