"""How the default ``estimate`` reads records with the bench effects of a real experiment, none of them modelled.

Run: ``python benchmarks/bench_effects.py [--records 8] [--seed 0] [--out benchmarks/results/effects.csv]``;
prints one line per record and writes a CSV and a per-family table (``effects.md`` beside the CSV).

Families (paper chain, N = 1000, vᵢ = 0.03–0.1 drawn, one object of 5 grains at depths 50–970 drawn, light
(mass 0.5) or heavy (2), and one pristine record per family): a striker of mass 0.25–8; a 2nd-order Butterworth
sensor attenuating the echo's leading peak by 3–40 %; a sensor delay of 0.05–0.5; an acceleration sensor;
viscoelastic contacts losing 2–30 % of the incident peak by grain 500 (η 0.38–8.1, forward/test_viscoelastic);
a layer from grain 200–900 with mass ×0.7–2 and stiffness ×0.5–2 below; an object whose contacts are ×0.02–×5
as stiff. Each record is one of four outcomes:

* ``right``: every object within 1 grain and covered by its interval (pristine: nothing reported);
* ``warned``: not right, and a severity-"warning" item says the answer may be wrong;
* ``refused``: the estimate raised a typed error (its first words are kept);
* ``silent``: wrong with no severity-"warning": the outcome this project must never give.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from minefinder.base.errors import MinefinderError
from minefinder.forward import simulate
from minefinder.inversion import estimate, estimate_record
from minefinder.scene import Impulse, Impurity, Layer, SensorResponse, paper_scene

A = 5657.0
#: η of the viscoelastic law for a 2 % and a 30 % loss of the leading peak by grain 500 (vᵢ = 0.1).
ETA_RANGE = (0.3805, 8.109)


def _object(rng, lo=50, hi=970):
    return int(rng.integers(lo, hi)), float(rng.choice([0.5, 2.0]))


def _draw(family, rng, pristine):
    """(scene, truth depths) of one record of ``family``."""
    vi = float(rng.uniform(0.03, 0.1))
    depth, mass = _object(rng)
    base = paper_scene(depth=None, velocity=vi)
    imps = [] if pristine else [Impurity(depth=depth, count=5, mass=mass)]
    if family == "layer":
        start = int(rng.integers(200, 900))
        layer = Layer(start=start, mass=float(rng.uniform(0.7, 2.0)), contact_coefficient=A * float(rng.uniform(0.5, 2.0)))
        if not pristine and abs(depth - start) < 10:          # an object apart from the interface
            imps = [Impurity(depth=start - 30 if start > 230 else start + 30, count=5, mass=mass)]
        return replace(base.with_(impurities=imps), layers=(layer,)), [i.depth for i in imps]
    if family == "object stiffness":
        if not pristine:
            ratio = float(math.exp(rng.uniform(math.log(0.02), math.log(5.0))))
            imps = [Impurity(depth=depth, count=5, mass=mass, contact_coefficient=A * ratio,
                             host_contact_coefficient=A * 2 * ratio / (1 + ratio))]
        return base.with_(impurities=imps), [i.depth for i in imps]
    sc = base.with_(impurities=imps)
    if family == "striker":
        sc = replace(sc, impulse=Impulse(striker_mass=float(math.exp(rng.uniform(math.log(0.25), math.log(8.0)))),
                                         striker_speed=vi))
    elif family == "low-pass sensor":
        sc = sc.with_(sensor={"response": SensorResponse(kind="butterworth", order=2,
                                                         cutoff=float(rng.uniform(0.6, 3.0)))})
    elif family == "sensor delay":
        sc = sc.with_(sensor={"delay": float(rng.uniform(0.05, 0.5))})
    elif family == "acceleration sensor":
        sc = sc.with_(sensor={"quantity": "acceleration"})
    elif family == "viscoelastic":
        eta = float(math.exp(rng.uniform(*np.log(ETA_RANGE))))
        sc = sc.with_(chain={"damping": eta, "damping_law": "viscoelastic"})
    return sc, [i.depth for i in sc.impurities]


FAMILIES = ("striker", "low-pass sensor", "sensor delay", "acceleration sensor", "viscoelastic", "layer",
            "object stiffness")


def _outcome(est, truth):
    warned = any(getattr(w, "severity", "warning") == "warning" for w in est.warnings)
    if not truth:
        right = not est.detected
    else:
        found = [e for e in est.echoes]
        right = len(found) == len(truth) and all(
            abs(e.depth - d) <= 1.0 and e.depth_interval[0] <= d <= e.depth_interval[1]
            for e, d in zip(sorted(found, key=lambda e: e.depth), sorted(truth)))
    return "right" if right else ("warned" if warned else "silent")


def run_one(family, rng, pristine, with_scene=False):
    sc, truth = _draw(family, rng, pristine)
    r = simulate(sc)
    clock = time.process_time()
    row = dict(family=family, truth=" ".join(map(str, truth)) or "pristine")
    try:
        # with_scene: the bench's striker and instrument are given (the scene without its objects)
        est = estimate_record((r.t, r.v), None, medium=sc.pristine()).estimate if with_scene else \
            estimate((r.t, r.v), None)
    except MinefinderError as exc:
        row.update(outcome="refused", found="", codes="", error=str(exc)[:90])
    else:
        row.update(outcome=_outcome(est, truth), found=" ".join(f"{e.depth:.2f}" for e in est.echoes),
                   codes=" ".join(sorted({f"{w.code}:{w.severity}" for w in est.warnings if hasattr(w, "code")})),
                   error="")
    row["cpu_s"] = round(time.process_time() - clock, 2)
    return row


def table(rows):
    lines = ["| family | records | right | warned | refused | silent | median CPU s |", "|---|---|---|---|---|---|---|"]
    for fam in FAMILIES:
        rs = [r for r in rows if r["family"] == fam]
        if not rs:
            continue
        count = {k: sum(r["outcome"] == k for r in rs) for k in ("right", "warned", "refused", "silent")}
        lines.append(f"| {fam} | {len(rs)} | {count['right']} | {count['warned']} | {count['refused']} | "
                     f"{count['silent']} | {np.median([r['cpu_s'] for r in rs]):.1f} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--records", type=int, default=8, help="records with an object per family (plus 1 pristine)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--families", default="all", help="comma-separated family names, or all")
    ap.add_argument("--with-scene", action="store_true", help="read each record with its bench's scene")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/effects.csv"))
    args = ap.parse_args(argv)
    fams = FAMILIES if args.families == "all" else tuple(f.strip() for f in args.families.split(","))
    rng = np.random.default_rng(args.seed)
    rows = []
    for fam in fams:
        for k in range(args.records + 1):
            row = run_one(fam, rng, pristine=(k == args.records), with_scene=args.with_scene)
            rows.append(row)
            print(json.dumps(row), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    text = table(rows)
    args.out.with_suffix(".md").write_text(f"# Bench effects read by the default estimate\n\n{text}\n", encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
