"""Throughput of a survey (records per second) on 1 and 2 workers, and its per-record overhead above a bare
estimate call in the same process.

The records are a line of probes on the short chain of the survey tests (N = 700, objects at 300 and 620 and a
pristine probe, noise σ = 1e-5, ``--medium table``). Each timing is a fresh survey folder; kernels and worker
pools are warmed by an untimed run first. No assertions: timings depend on the machine and its load (printed).

    PYTHONPATH=. python benchmarks/bench_survey.py [--records 8]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from minefinder import survey
from minefinder.forward import simulate
from minefinder.io import read_signal, write_signal
from minefinder.scene import Impurity, paper_scene
from minefinder.survey.task import estimate_signal

OPTIONS = {"vi": 0.05, "exponent": 2.5, "medium": "table", "false_alarm": 1e-3}


def write_records(folder: Path, n: int):
    sims = {}
    for depth in (300, None, 620):
        imp = [] if depth is None else [Impurity(depth=depth, count=5, mass=0.5)]
        sims[depth] = simulate(paper_scene(depth=None, velocity=0.05).with_(
            chain={"grains": 700}, impurities=imp, sensor={"duration": 20.5}))
    paths, positions = [], {}
    for i in range(n):
        r = sims[(300, None, 620)[i % 3]]
        p = folder / f"probe{i:03d}.csv"
        write_signal(p, r.t, r.v + np.random.default_rng(i).normal(0, 1e-5, r.v.size))
        paths.append(p)
        positions[p.name] = (0.5 * i, 0.0)
    return paths, positions


def timed_survey(paths, positions, tmp: Path, name: str, **kw):
    t0 = time.perf_counter()
    res = survey.run(paths, positions, tmp / name, estimate_options=OPTIONS, draw_map=False, **kw)
    return time.perf_counter() - t0, res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=8)
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs "
          "(other processes on the machine skew every number)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        paths, positions = write_records(tmp, args.records)
        for p in paths:                                             # warm: kernels, table, the estimate's caches
            estimate_signal(read_signal(p), OPTIONS)
        stamps = []
        serial, res = timed_survey(paths, positions, tmp, "serial",
                                   progress=lambda done, total, fresh: stamps.append(time.perf_counter()))
        task = np.array([r["seconds"] for r in res.records])       # time inside each record's task
        # serial: between two reports one task and the parent's work for it (the first gap also holds the
        # survey's start-up, counted once per survey)
        gaps = np.diff(stamps)[1:]
        parent = gaps - task[1:]
        task = task[1:]
        fixed = serial - gaps.sum() - task.mean() - np.median(parent)
        t0 = time.perf_counter()
        for p in paths:
            estimate_signal(read_signal(p), OPTIONS)
        bare = time.perf_counter() - t0
        t0 = time.perf_counter()
        for p in paths:                                             # what a task adds to the bare call
            hashlib.sha256(p.read_bytes()).hexdigest()
        digest = (time.perf_counter() - t0) / len(paths)
        print(f"{args.records} records: bare estimate calls {bare:.2f} s ({bare / args.records:.2f} s/record)")
        print(f"  survey serial: {serial:.2f} s ({serial / args.records:.2f} s/record): "
              f"{100 * (serial - bare) / bare:+.1f} % above the bare calls (the load changes between the runs)")
        print(f"  the survey's own work per record (between two records, outside the estimate): median "
              f"{np.median(parent) * 1e3:.1f} ms = {100 * np.median(parent / task):.2f} % of the record's estimate "
              f"(max {100 * np.max(parent / task):.2f} %, records 2.. together {100 * parent.sum() / task.sum():.2f} "
              f"%); once per survey (plan, folder, last summary) "
              f"{fixed:.2f} s; inside the task, the record's digest {digest * 1e3:.2f} ms")
        rates = {}
        for jobs in (1, 2):
            timed_survey(paths[:2], {p.name: positions[p.name] for p in paths[:2]}, tmp, f"warm{jobs}",
                         backend="loky", n_jobs=jobs)
            s, _ = timed_survey(paths, positions, tmp, f"loky{jobs}", backend="loky", n_jobs=jobs)
            rates[jobs] = args.records / s
            print(f"  loky n_jobs={jobs}: {s:.2f} s, {rates[jobs]:.3f} records/s", flush=True)
        eff = rates[2] / (2 * rates[1])
        print(f"  scaling efficiency on 2 workers: {100 * eff:.0f} % (2 workers / 1 worker = {rates[2] / rates[1]:.2f}x)")
        print(f"  a 200-record survey at this rate on 2 workers: {200 / rates[2]:.0f} s (extrapolated)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
