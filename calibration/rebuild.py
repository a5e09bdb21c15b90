"""Rebuild every shipped calibration table from its spec: ``python calibration/rebuild.py``.

Each ``paper-n*.toml`` beside this file becomes the ``.npz`` of the same name. Options: ``--n-jobs N``
(default: all cores), ``--backend`` (default loky), ``--only 2.5`` (one exponent), ``--out DIR`` (write
elsewhere, e.g. to compare with the shipped files).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from minefinder.calibrate import CalibrationSpec, calibrate

TABLE_DIR = Path(__file__).resolve().parent


def _report(done: int, total: int, fresh: int) -> None:
    if done == total or done % 100 == 0:
        print(f"  {done}/{total} runs", file=sys.stderr, flush=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python calibration/rebuild.py", description=__doc__.splitlines()[0])
    ap.add_argument("--n-jobs", type=int, default=-1)
    ap.add_argument("--backend", default="loky")
    ap.add_argument("--only", type=float, action="append", help="exponent(s) to rebuild")
    ap.add_argument("--out", type=Path, default=Path(TABLE_DIR))
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    total = time.perf_counter()
    specs = sorted(((CalibrationSpec.from_toml(p), p) for p in Path(TABLE_DIR).glob("paper-n*.toml")),
                   key=lambda sp: sp[0].exponent)
    for spec, spec_path in specs:
        if args.only and not any(abs(spec.exponent - n) < 1e-9 for n in args.only):
            continue
        t0 = time.perf_counter()
        out = args.out / (spec_path.stem + ".npz")
        table = calibrate(spec, out, backend=args.backend, n_jobs=args.n_jobs,
                          progress=None if args.quiet else _report)
        laws = table.laws
        print(f"{out.name}: {spec.n_runs} runs in {time.perf_counter() - t0:.1f} s; alpha {laws.alpha:.4f}, "
              f"beta {laws.beta:.4f}, alpha+beta {laws.alpha_plus_beta:.4f}; {out.stat().st_size / 1e6:.2f} MB",
              flush=True)
    print(f"total {time.perf_counter() - total:.1f} s")


if __name__ == "__main__":
    main()
