"""Throughput of a survey (records per second) on 1 and 2 workers, and its per-record overhead above a bare
estimate call in the same process.

The records are a line of probes on the short chain of the survey tests (N = 700, objects at 300 and 620 and a
pristine probe, noise σ = 1e-5, ``--medium table``). Each timing is a fresh survey folder; kernels and worker
pools are warmed by an untimed run first. No assertions: timings depend on the machine and its load (printed).

    PYTHONPATH=. python benchmarks/bench_survey.py [--records 8]
"""

from __future__ import annotations

import argparse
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
        estimate_signal(read_signal(paths[0]), OPTIONS)               # warm: kernels, table
        t0 = time.perf_counter()
        for p in paths:
            estimate_signal(read_signal(p), OPTIONS)
        bare = time.perf_counter() - t0
        serial, res = timed_survey(paths, positions, tmp, "serial")
        inside = sum(r["seconds"] for r in res.records)           # time inside the record tasks
        print(f"{args.records} records: bare estimate calls {bare:.2f} s ({bare / args.records:.2f} s/record)")
        print(f"  survey serial: {serial:.2f} s; overhead above the bare calls {100 * (serial - bare) / bare:+.1f} % "
              f"({(serial - bare) / args.records * 1e3:+.0f} ms/record); outside the record tasks "
              f"{(serial - inside) / args.records * 1e3:.0f} ms/record = {100 * (serial - inside) / inside:.1f} %")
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
