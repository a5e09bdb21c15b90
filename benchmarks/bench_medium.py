"""Estimate in a fitted medium (``medium="fit"``) on the medium families: stiffness, damping, disorder, wrong vᵢ.

Run: ``python benchmarks/bench_medium.py [--families all] [--jsonl out.jsonl]``; prints one line per record and
a table per family (max |depth error|, interval coverage, warned records, pristine records detected, fit time).

Families (paper chain, vᵢ = 0.1, n = 2.5 told, depths 157, 463, 788 and a pristine record each):
``a × 0.8, 0.9, 1.1, 1.25, 2.0``; dashpot losing 5 % / 20 % of the leading peak over 500 grains (simulated at
srkn4, dt = 5e-4, the fitted model's step); mass spread 1 / 3 / 10 % and diameter spread 3 % (seeds 11–13); told
vᵢ 5 % low / high. A record is *silently wrong* when it is detected, carries no warning, and its interval misses
the truth or its error exceeds the family's tolerance (1 grain; 0.5 for damping and vᵢ); *warned* counts
the medium's own warnings (a head wave no ordered medium explains, echoes hidden by scattering, an echo within
the clutter), not the routine ones (record length, unconverged fits). Each row also carries the depth σ of the
``σ_ln s`` rule and, for a disordered medium, its disorder ensemble's RMS reading error and mass spread.
"""

from __future__ import annotations

import argparse
import json
import time

from minefinder.forward.simulate import simulate
from minefinder.inversion.medium_estimate import estimate_in_medium
from minefinder.scene import paper_scene

VI = 0.1
#: Codes of the medium's own warnings (fit_medium's disorder note and the clutter scan's).
MEDIUM_WARNINGS = ("medium_disordered", "clutter_floor", "echo_in_clutter")
GAMMA_5, GAMMA_20 = 0.19723, 0.94048
#: Seeds of the disordered chains (seed 11 unnamed in the family's name).
SEEDS = (11, 12, 13)
DEPTHS = (157, 463, 788, None)


def _seed(sd):
    return "" if sd == 11 else f" (seed {sd})"


FAMILIES = {
    **{f"a x {f:g}": (dict(contact_coefficient=5657 * f), VI, 1.0, (f, 0.0)) for f in (0.8, 0.9, 1.1, 1.25, 2.0)},
    "damping 5 %": (dict(damping=GAMMA_5), VI, 0.5, (1.0, GAMMA_5)),
    "damping 20 %": (dict(damping=GAMMA_20), VI, 0.5, (1.0, GAMMA_20)),
    "vi told -5 %": ({}, 0.95 * VI, 0.5, (1.0, 0.0)),
    "vi told +5 %": ({}, 1.05 * VI, 0.5, (1.0, 0.0)),
    **{f"mass spread {p:g} %{_seed(sd)}": (dict(mass_spread=p / 100, seed=sd), VI, 1.0, (1.0, None))
       for sd in SEEDS for p in (1, 3, 10)},
    **{f"diameter spread 3 %{_seed(sd)}": (dict(diameter_spread=0.03, seed=sd), VI, 1.0, (1.0, None)) for sd in SEEDS},
}


def record(chain, depth):
    sc = paper_scene(depth=depth, velocity=VI, **chain)
    if depth is None:
        sc = sc.with_(sensor={"duration": 25.0})
    if chain.get("damping"):
        sc = sc.with_(solver={"method": "srkn4", "dt": 5e-4})
    r = simulate(sc)
    return r.t, r.v


def run_one(name, depth):
    chain, told, tol, (s_true, g_true) = FAMILIES[name]
    t, v = record(chain, depth)
    clock = time.perf_counter()
    res = estimate_in_medium((t, v), told, exponent=2.5)
    total = time.perf_counter() - clock
    est, fit = res.estimate, res.medium
    row = dict(family=name, depth=depth, detected=bool(est.detected), est_depth=est.depth,
               interval=list(est.depth_interval) if est.depth_interval else None,
               warnings=list(est.warnings), warning_codes=list(est.warning_codes),
               s=fit.stiffness_scale, s_interval=list(fit.stiffness_scale_interval), gamma=fit.damping,
               gamma_interval=list(fit.damping_interval), vi=fit.vi, vi_interval=list(fit.vi_interval),
               clutter_z=res.clutter.z, clutter_threshold=res.clutter.threshold, fit_seconds=fit.wall_time,
               total_seconds=total, tol=tol,
               rule_sigma=fit.depth_sigma(depth) if depth else None,
               ensemble_sigma=res.ensemble.sigma(depth) if (depth and res.ensemble is not None) else None,
               ensemble_spread=res.ensemble.mass_spread if res.ensemble is not None else None,
               clutter_level=fit.clutter_level, basis=fit.stiffness_basis)
    row["medium_covered"] = bool((s_true is None or fit.stiffness_scale_interval[0] <= s_true
                                  <= fit.stiffness_scale_interval[1])
                                 and (g_true is None or fit.damping_interval[0] <= g_true
                                      <= fit.damping_interval[1] + 1e-12)
                                 and fit.vi_interval[0] <= VI <= fit.vi_interval[1])
    _judge(row)
    return row


def _judge(row):
    """Add ``warned`` (a medium warning), ``error``, ``covered`` and ``silently_wrong`` to a record's row."""
    codes = row.get("warning_codes")
    # a row saved before warnings had codes: any warning counts
    row["warned"] = bool(row["warnings"]) if codes is None else bool(set(codes) & set(MEDIUM_WARNINGS))
    depth, tol = row["depth"], row["tol"]
    if depth is not None and row["detected"]:
        lo, hi = row["interval"]
        row["error"] = row["est_depth"] - depth
        row["covered"] = bool(lo <= depth <= hi)
        row["silently_wrong"] = (not row["warned"]) and (not row["covered"] or abs(row["error"]) > tol)


def summarise(rows):
    lines = ["| family | max abs depth error (grains) | interval covers | warned | pristine detected "
             "| medium truth in interval | fit s (median, max) | silently wrong |", "|---|---|---|---|---|---|---|---|"]
    for name in FAMILIES:
        rs = [r for r in rows if r["family"] == name]
        if not rs:
            continue
        buried = [r for r in rs if r["depth"] is not None]
        det = [r for r in buried if r["detected"]]
        prist = [r for r in rs if r["depth"] is None]
        err = max((abs(r["error"]) for r in det), default=float("nan"))
        fs = sorted(r["fit_seconds"] for r in rs)
        med_cov = sum(r["medium_covered"] for r in rs)
        lines.append(f"| {name} | {err:.2f} ({len(det)}/{len(buried)} detected) | "
                     f"{sum(r['covered'] for r in det)}/{len(det)} | {sum(r['warned'] for r in buried)}/{len(buried)} | "
                     f"{sum(r['detected'] for r in prist)}/{len(prist)} | {med_cov}/{len(rs)} | "
                     f"{fs[len(fs) // 2]:.1f}, {fs[-1]:.1f} | {sum(r.get('silently_wrong', False) for r in det)} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default="all", help="comma-separated family names, or all")
    ap.add_argument("--jsonl", default=None, help="append one JSON line per record here")
    ap.add_argument("--summarise", nargs="+", default=None, metavar="JSONL",
                    help="only print the table of rows saved by earlier runs (later files win per record)")
    a = ap.parse_args(argv)
    if a.summarise:
        saved = {}
        for path in a.summarise:
            with open(path) as fh:
                for line in fh:
                    row = json.loads(line)
                    saved[row["family"], row["depth"]] = row
        rows = list(saved.values())
        for row in rows:
            _judge(row)
        print(summarise(rows))
        return
    names = list(FAMILIES) if a.families == "all" else [x.strip() for x in a.families.split(",")]
    rows, clock = [], time.perf_counter()
    for name in names:
        for depth in DEPTHS:
            row = run_one(name, depth)
            rows.append(row)
            print(json.dumps(row), flush=True)
            if a.jsonl:
                with open(a.jsonl, "a") as fh:
                    fh.write(json.dumps(row) + "\n")
    print(summarise(rows))
    print(f"({len(rows)} records, {time.perf_counter() - clock:.0f} s)")


if __name__ == "__main__":
    main()
