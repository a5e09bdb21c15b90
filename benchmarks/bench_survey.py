"""Throughput of a survey (records per second) on 1 and 2 workers, its per-record overhead above a bare estimate
call in the same process, and the wall time of whole ``minefinder survey`` processes.

Records: a line of probes on the short chain of the survey tests (N = 700, noise σ = 1e-5, ``--medium table``),
every one distinct -- its own object depth (or none, every sixth probe), mass ratio and noise seed -- so that no
record is served from another's simulations: the numbers measure work, not the run cache.

Parts (``--parts``, default all):

``overhead``
    Serial, in this process, the same records: bare ``read_signal`` + ``estimate`` calls against
    ``survey.run(backend="serial")``, alternated ``--repeats`` times, each pass on an empty run cache. The
    survey's overhead is given two ways: the difference of the passes (wall and CPU seconds; both move with
    the machine's load between passes) and, within the survey pass, its wall time outside the reading and
    estimating of the records (what the bare calls do), which load between passes does not move.
``scaling``
    ``backend="loky"`` with 1 worker × 1 simulation thread (one core: the baseline; joblib runs a single
    worker in this process, whose BLAS is then limited to the same threads), 2 workers × 1 thread, and
    1 worker × 2 threads (what ``n_jobs=1`` chooses on 2 cores). Each on a fresh pool and an empty run cache,
    warmed by an untimed survey of other records (worker start-up, the kernels loaded from numba's disk cache,
    the medium's shared simulations), then timed on all records. Scaling efficiency = (2-worker rate) /
    (2 × baseline rate). The CPU seconds per record of this process and its workers are given too: under load
    they move less than the wall times.
``cli``
    Whole processes: ``python -m minefinder survey ... --backend loky --n-jobs 1 --threads-per-worker 1`` and
    ``--n-jobs 2 --threads-per-worker 1`` (start-up, imports, worker spawn included).

The results go to ``benchmarks/results/survey.md`` (``--out``), with the load average before and after every
part: other processes on the machine skew every number, ratios least.

    PYTHONPATH=. python benchmarks/bench_survey.py [--records 24] [--parts overhead,scaling,cli] [--repeats 1]
    PYTHONPATH=. python benchmarks/bench_survey.py --records 200 --parts scaling --configs 2x1   # 200 records
"""

from __future__ import annotations

import argparse
import os
import pickle
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

OPTIONS = {"vi": 0.05, "exponent": 2.5, "medium": "table", "false_alarm": 1e-3}
GRAINS, NOISE = 700, 1e-5
PARTS = ("overhead", "scaling", "cli")
#: (workers, simulation threads per worker) of the scaling part; the first is the baseline.
CONFIGS = ((1, 1), (2, 1), (1, 2))


def truth(i: int) -> tuple[int | None, float]:
    """Object depth (None: pristine) and mass ratio under probe ``i``: all different, spread over the chain."""
    if i % 6 == 5:
        return None, 0.0
    return 150 + (i * 97) % 450, (0.3, 0.5, 0.8, 1.5)[i % 4]


def simulate_probe(i: int, folder: str) -> str:
    from minefinder.forward import simulate
    from minefinder.io import write_signal
    from minefinder.scene import Impurity, paper_scene

    depth, mass = truth(i)
    imp = [] if depth is None else [Impurity(depth=depth, count=5, mass=mass)]
    r = simulate(paper_scene(depth=None, velocity=OPTIONS["vi"]).with_(
        chain={"grains": GRAINS}, impurities=imp, sensor={"duration": 20.5}))
    path = Path(folder) / f"probe{i:04d}.csv"
    write_signal(path, r.t, r.v + np.random.default_rng(7000 + i).normal(0, NOISE, r.v.size))
    return str(path)


def write_records(folder: Path, indices) -> tuple[list[Path], dict]:
    import joblib

    folder.mkdir(parents=True, exist_ok=True)
    paths = joblib.Parallel(n_jobs=2)(joblib.delayed(simulate_probe)(i, str(folder)) for i in indices)
    paths = [Path(p) for p in paths]
    return paths, {p.name: (0.5 * i, 0.0) for i, p in zip(indices, paths)}


def autogroup_note() -> list[str]:
    """Why wall-time ratios mean little on a machine other sessions keep busy (Linux autogroup scheduling)."""
    try:
        enabled = Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1"
    except OSError:
        return []
    if not enabled:
        return []
    return ["The kernel shares the CPU between sessions (`sched_autogroup_enabled = 1`), not between processes: "
            "while other sessions keep the cores busy, a second worker does not get this session more CPU, and "
            "the wall-time ratios below measure the other sessions. The CPU seconds per record do not depend on "
            "that; the wall-time ratios mean something only on an otherwise idle machine."]


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"{one:.2f}, {five:.2f}, {fifteen:.2f}"


def workers_cpu() -> dict[int, float]:
    """CPU seconds (user + system) each live worker of joblib's loky pool has used (Linux ``/proc``; else {})."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for pid in list(getattr(pool(), "_processes", None) or {}):
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[pid] = (int(fields[11]) + int(fields[12])) / tick
    return out


def pool():
    """joblib's reusable loky pool (None before the first parallel call); asking loky for it would replace it."""
    from joblib.externals.loky import reusable_executor

    return reusable_executor._executor


def fresh_pool() -> None:
    """Stop joblib's reusable loky pool, so the next configuration starts its own workers."""
    if pool() is not None:
        pool().shutdown(wait=True)


def part_overhead(paths, positions, tmp: Path, repeats: int, lines: list) -> None:
    from minefinder import survey
    from minefinder.inversion.runcache import RUN_CACHE
    from minefinder.survey import task

    inner = {"wall": 0.0}
    originals = {"estimate_signal": task.estimate_signal, "read_probe": task.read_probe}

    def timed(func):
        def call(*args, **kw):
            t0 = time.perf_counter()
            try:
                return func(*args, **kw)
            finally:
                inner["wall"] += time.perf_counter() - t0
        return call

    bare_w, bare_c, surv_w, surv_c, outside = [], [], [], [], []
    for k in range(repeats):
        RUN_CACHE.clear()
        w, c = time.perf_counter(), time.process_time()
        for p in paths:
            task.estimate_signal(task.read_probe(str(p), OPTIONS), OPTIONS)
        bare_w.append(time.perf_counter() - w)
        bare_c.append(time.process_time() - c)
        RUN_CACHE.clear()
        inner["wall"] = 0.0
        for name, func in originals.items():       # the bare call's work: reading and estimating
            setattr(task, name, timed(func))
        try:
            w, c = time.perf_counter(), time.process_time()
            survey.run(paths, positions, tmp / f"overhead{k}", estimate_options=OPTIONS, draw_map=False)
            surv_w.append(time.perf_counter() - w)
            surv_c.append(time.process_time() - c)
        finally:
            for name, func in originals.items():
                setattr(task, name, func)
        outside.append((surv_w[-1] - inner["wall"]) / inner["wall"])
    n = len(paths)
    bw, bc, sw, sc = (float(np.median(a)) for a in (bare_w, bare_c, surv_w, surv_c))
    lines += [f"- bare read + estimate: {bw:.2f} s wall ({bw / n:.3f} s/record), {bc:.2f} s CPU "
              f"(median of {repeats})",
              f"- `survey.run(backend=\"serial\")`: {sw:.2f} s wall ({sw / n:.3f} s/record), {sc:.2f} s CPU",
              f"- **overhead: wall {100 * (sw - bw) / bw:+.1f} %, CPU {100 * (sc - bc) / bc:+.1f} %** (difference of "
              "the passes); within the survey pass, its wall time outside reading and estimating the records: "
              f"**{100 * float(np.median(outside)):.2f} %** of theirs (every pass: "
              + ", ".join(f"{100 * o:.2f} %" for o in outside) + ")"]


def part_scaling(paths, positions, warm, tmp: Path, repeats: int, configs, lines: list) -> dict:
    from threadpoolctl import threadpool_limits

    from minefinder import survey
    from minefinder.inversion.runcache import RUN_CACHE
    from minefinder.survey.inputs import file_digest
    from minefinder.survey.task import estimate_probe

    rates: dict = {c: [] for c in configs}
    cpu: dict = {c: [] for c in configs}
    n = len(paths)
    for k in range(repeats):
        for workers, threads in configs:
            fresh_pool()
            RUN_CACHE.clear()       # joblib runs one worker in this process: forget the other parts' runs
            w_paths = warm[:2 * workers]
            t0 = time.perf_counter()
            survey.run(w_paths, {p.name: (0.0, float(i)) for i, p in enumerate(w_paths)},
                       tmp / f"warm{workers}x{threads}.{k}", estimate_options=OPTIONS, backend="loky",
                       n_jobs=workers, threads_per_worker=threads, draw_map=False)
            warm_s = time.perf_counter() - t0
            before, parent = workers_cpu(), time.process_time()
            t0 = time.perf_counter()
            # a lone worker runs in this process: its BLAS gets the threads joblib gives a pool's workers
            # (cores / workers), as its simulations do
            with threadpool_limits(limits=threads if workers == 1 else None):
                res = survey.run(paths, positions, tmp / f"loky{workers}x{threads}.{k}", estimate_options=OPTIONS,
                                 backend="loky", n_jobs=workers, threads_per_worker=threads, draw_map=False)
            s = time.perf_counter() - t0
            used = time.process_time() - parent + sum(c - before.get(pid, 0.0) for pid, c in workers_cpu().items())
            task = float(np.mean([r["seconds"] for r in res.records]))
            rates[(workers, threads)].append(n / s)
            cpu[(workers, threads)].append(used / n)
            lines.append(f"- loky {workers} worker(s) × {threads} thread(s): {s:.1f} s, {n / s:.3f} records/s; "
                         f"CPU {used / n:.2f} s/record, task wall {task:.2f} s/record (warm-up survey of "
                         f"{len(w_paths)} records on the fresh pool: {warm_s:.1f} s; load {load()})")
            print(lines[-1], flush=True)
    fresh_pool()
    med = {c: float(np.median(r)) for c, r in rates.items() if r}
    cpu = {c: float(np.median(r)) for c, r in cpu.items() if r}
    two = med.get((2, 1))
    if (1, 1) in med and two:
        base = med[(1, 1)]
        lines += [f"- **2 workers / 1 worker (1 thread each) = {two / base:.2f}×: scaling efficiency "
                  f"{100 * two / (2 * base):.0f} %**",
                  "- CPU seconds per record (this process and its workers), 1 worker / 2 workers (1 thread each) = "
                  f"{cpu[(1, 1)] / cpu[(2, 1)]:.2f} (1: running two adds no work; on an idle machine the 2-worker "
                  "rate is then about this × 2 × the 1-worker rate, less the start-up and the last record's tail)"]
    if (1, 1) in med and (1, 2) in med:
        lines.append(f"- 1 worker × 2 threads / 1 worker × 1 thread = {med[(1, 2)] / med[(1, 1)]:.2f}× (what one "
                     "estimate gains from running two simulations at once)")
    if (1, 2) in med and two:
        lines.append(f"- 2 workers × 1 thread / 1 worker × 2 threads = {two / med[(1, 2)]:.2f}× (`--n-jobs 2` "
                     "against `--n-jobs 1`, each with its default threads)")
    if two:
        lines.append(f"- **a {n}-record survey on 2 workers: {n / two:.0f} s**; 200 records at this rate: "
                     f"{200 / two:.0f} s")
    result = estimate_probe(str(paths[0]), file_digest(paths[0]), OPTIONS, None, 1)
    lines.append(f"- bytes pickled per record: task result {len(pickle.dumps(result))}")
    return med


def part_cli(paths, positions, tmp: Path, lines: list) -> None:
    pos = tmp / "positions.csv"
    pos.write_text("record,x,y\n" + "".join(f"{k},{x},{y}\n" for k, (x, y) in positions.items()))
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    walls = {}
    for jobs, threads in ((1, 1), (2, 1)):
        cmd = [sys.executable, "-m", "minefinder", "survey", *map(str, paths), "--positions", str(pos),
               "--out", str(tmp / f"cli{jobs}"), "--vi", str(OPTIONS["vi"]), "--exponent", "2.5", "--medium",
               "table", "--backend", "loky", "--n-jobs", str(jobs), "--threads-per-worker", str(threads),
               "--quiet"]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
        walls[jobs] = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
        lines.append(f"- `minefinder survey --backend loky --n-jobs {jobs} --threads-per-worker {threads}`: "
                     f"{walls[jobs]:.1f} s ({len(paths) / walls[jobs]:.3f} records/s; CPU of the process and the "
                     f"workers it waited for {cpu:.1f} s; load {load()})")
        print(lines[-1], flush=True)
    lines.append(f"- **whole processes, 2 workers / 1 worker = {walls[1] / walls[2]:.2f}×: efficiency "
                 f"{100 * walls[1] / (2 * walls[2]):.0f} %**")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=24)
    ap.add_argument("--parts", default=",".join(PARTS), help="comma-separated: " + ", ".join(PARTS))
    ap.add_argument("--repeats", type=int, default=1, help="passes of the overhead and scaling parts (median)")
    ap.add_argument("--configs", default=",".join(f"{w}x{t}" for w, t in CONFIGS),
                    help="the scaling part's WORKERSxTHREADS configurations")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results" / "survey.md")
    args = ap.parse_args()
    parts = [p for p in args.parts.split(",") if p]
    try:
        configs = [tuple(int(v) for v in c.split("x")) for c in args.configs.split(",") if c]
    except ValueError:
        configs = []
    if (set(parts) - set(PARTS) or args.records < 2 or args.repeats < 1 or not configs
            or any(len(c) != 2 or min(c) < 1 for c in configs)):
        ap.error(f"--parts from {', '.join(PARTS)}; --records >= 2; --repeats >= 1; --configs like 1x1,2x1")
    from minefinder.calibrate.sweep import usable_cores, warm_kernels
    from minefinder.io import read_signal
    from minefinder.survey.task import estimate_signal

    lines = [f"# Survey speed — `python benchmarks/bench_survey.py --records {args.records} --parts "
             f"{','.join(parts)} --repeats {args.repeats}`", "",
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; {usable_cores()} usable cores, Python "
             f"{platform.python_version()}; load average (1, 5, 15 min) at the start: {load()}.", "",
             *autogroup_note(), ""]
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        paths, positions = write_records(tmp / "records", range(args.records))
        warm, _ = write_records(tmp / "warm", range(10_000, 10_004))
        warm_kernels()
        estimate_signal(read_signal(warm[0]), OPTIONS)       # the kernels, the table and its medium in this process
        lines.append(f"{args.records} distinct records made in {time.perf_counter() - started:.0f} s.")
        for part in parts:
            lines += ["", f"## {part} (load before: {load()})", ""]
            if part == "overhead":
                part_overhead(paths, positions, tmp, args.repeats, lines)
            elif part == "scaling":
                part_scaling(paths, positions, warm, tmp, args.repeats, configs, lines)
            else:
                part_cli(paths, positions, tmp, lines)
            lines.append(f"- load after: {load()}")
            print("\n".join(lines[-4:]), flush=True)
    lines += ["", f"Whole run {time.perf_counter() - started:.0f} s; load at the end: {load()}."]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
