"""Throughput of a calibration sweep (runs per second) for 1 and 2 workers, per backend.

The sweep is a slice of the shipped Hertz spec (paper chain, N = 1000): 3 vᵢ x 13 depths x 7 masses + 3 = 276 runs.
Kernels are warmed (and the worker pools started) by an untimed sweep first. Prints runs/s and the speed-up of
2 workers over 1; no assertions (timings depend on the machine and its load).

    /work/venv/bin/python benchmarks/bench_calibrate.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time
from pathlib import Path

from minefinder.calibrate import CalibrationSpec, calibrate
from minefinder.tables import shipped_table_dir


def sweep_seconds(spec, backend, n_jobs, repeat):
    best = float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeat):
            t0 = time.perf_counter()
            calibrate(spec, Path(tmp) / f"t{i}.npz", backend=backend, n_jobs=n_jobs, progress=False)
            best = min(best, time.perf_counter() - t0)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    full = CalibrationSpec.from_toml(shipped_table_dir() / "paper-n2.5.toml")
    spec = dataclasses.replace(full, vi=(0.01, 0.05, 0.1), depths=full.depths[::2])
    print(f"load average before: {os.getloadavg()[0]:.2f} (other processes on the machine skew the ratios)")
    print(f"sweep: {spec.n_runs} runs (paper chain N = {spec.base_scene.chain.grains}, n = {spec.exponent:g})")
    sweep_seconds(spec, "serial", 1, 1)                          # warm the numba cache
    results = {}
    for backend, jobs in (("serial", 1), ("loky", 1), ("loky", 2), ("threads", 1), ("threads", 2)):
        sweep_seconds(spec, backend, jobs, 1)                    # start pools, load kernels in workers
        s = sweep_seconds(spec, backend, jobs, args.repeat)
        results[(backend, jobs)] = spec.n_runs / s
        print(f"  {backend:8s} n_jobs={jobs}: {s:6.2f} s  {spec.n_runs / s:6.1f} runs/s", flush=True)
    for backend in ("loky", "threads"):
        print(f"  {backend}: 2 workers / 1 worker = {results[(backend, 2)] / results[(backend, 1)]:.2f}x")


if __name__ == "__main__":
    main()
