"""Full-waveform refinement: accuracy, coverage and seconds per record on media the table does not serve.

    PYTHONPATH=. python benchmarks/bench_refine.py [--depths 157 463 788] [--jsonl out.jsonl]

Each record is simulated by minefinder (vᵢ = 0.1, object mass 0.5), estimated with
``estimate_in_medium(record, told_vi, exponent=2.5)`` and refined with :func:`minefinder.inversion.refine`.
Times are process CPU seconds (the machine is shared); the estimate's CPU time in the same run is the yardstick.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from minefinder.forward.simulate import simulate
from minefinder.inversion.medium_estimate import estimate_in_medium
from minefinder.inversion.refine import refine
from minefinder.inversion.simmodel import clear_cache
from minefinder.scene import paper_scene

VI = 0.1
FAMILIES = {"a x 1.25": (dict(contact_coefficient=5657 * 1.25), VI, 1.25, 0.0),
            "damping 20 %": (dict(damping=0.94048), VI, 1.0, 0.94048),
            "vi told +5 %": ({}, 1.05 * VI, 1.0, 0.0)}


def _covers(iv, x):
    return bool(iv is not None and iv[0] <= x <= iv[1])


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--depths", type=int, nargs="+", default=[157, 463, 788])
    ap.add_argument("--families", nargs="+", default=list(FAMILIES))
    ap.add_argument("--jsonl")
    args = ap.parse_args(argv)
    simulate(paper_scene(depth=None).with_(sensor={"duration": 1.0}))      # numba warm
    rows = []
    for fam in args.families:
        chain, told, s_true, g_true = FAMILIES[fam]
        for depth in args.depths:
            sc = paper_scene(depth=depth, velocity=VI, **chain)
            if chain.get("damping"):
                sc = sc.with_(solver={"method": "srkn4", "dt": 5e-4})
            r = simulate(sc)
            clear_cache()
            c0, w0 = time.process_time(), time.perf_counter()
            res = estimate_in_medium((r.t, r.v), told, exponent=2.5)
            c_est, w_est = time.process_time() - c0, time.perf_counter() - w0
            if not res.estimate.echoes:
                rows.append(dict(family=fam, depth=depth, detected=False))
                continue
            ref = refine((r.t, r.v), res.estimate, res.medium)
            row = dict(family=fam, depth=depth, detected=True, est_depth=res.estimate.echoes[0].depth,
                       refined=ref.depths[0], err=ref.depths[0] - depth,
                       depth_covers=_covers(ref.depth_intervals and ref.depth_intervals[0], depth),
                       s=ref.stiffness_scale, s_covers=_covers(ref.stiffness_scale_interval, s_true),
                       gamma=ref.damping, gamma_covers=_covers(ref.damping_interval, g_true),
                       vi=ref.vi, vi_covers=_covers(ref.vi_interval, VI),
                       mass=ref.mass_ratios[0], mass_covers=_covers(ref.mass_ratio_intervals and
                                                                    ref.mass_ratio_intervals[0], 0.5),
                       rchi2=ref.rchi2, converged=ref.converged, n_forward=ref.n_forward,
                       cpu_refine=ref.cpu_time, wall_refine=ref.wall_time, cpu_estimate=c_est,
                       wall_estimate=w_est)
            rows.append(row)
            print(json.dumps(row), flush=True)
            if args.jsonl:
                with open(args.jsonl, "a", encoding="utf-8") as fh:
                    fh.write(json.dumps(row) + "\n")
    done = [r for r in rows if r.get("detected")]
    if done:
        cpu = np.array([r["cpu_refine"] for r in done])
        print(f"refine CPU s per record: median {np.median(cpu):.1f}, max {cpu.max():.1f}; "
              f"refine/estimate CPU ratio median {np.median(cpu / [r['cpu_estimate'] for r in done]):.2f}")


if __name__ == "__main__":
    main()
