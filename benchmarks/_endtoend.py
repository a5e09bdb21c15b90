"""Whole-process measurements of ``benchmarks/bench_simulate.py``: the numba cache across processes, end to end
against the Verlet loop as a process, the in-process split of that difference, and start-up.

Every function takes the scenes it runs (the benchmark's and a 10-grain one of the same record length), so this
module does not import ``bench_simulate`` (the Verlet processes it starts do, by path).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from minefinder.bench.runs import best_process, process_seconds
from minefinder.scene import paper_scene

BENCH_DIR = Path(__file__).resolve().parent

#: The plain Verlet loop of bench_simulate.py as its own process: the benchmark scene (or the 10-grain scene),
#: the signal alone or with its pristine twin.
_VERLET_PROCESS = """
import sys
sys.path.insert(0, {bench_dir!r})
from bench_simulate import baseline, scene
from minefinder.scene import paper_scene
grains, twin = int(sys.argv[1]), sys.argv[2] == "twin"
sc = scene() if grains > 10 else paper_scene(depth=5, velocity={velocity!r}, grains=10).with_(
    sensor={{"duration": {duration!r}}})
baseline(sc)
if twin:
    baseline(sc.pristine())
"""


def small_scene(sc, grains=10):
    """A ``grains``-grain paper chain with ``sc``'s impulse, record length and solver: its process pays the
    same start-up, imports and kernel loading as ``sc``'s and almost no integration."""
    return paper_scene(depth=5, velocity=sc.impulse.velocity, grains=grains).with_(
        sensor={"duration": sc.sensor.duration}, solver={"echo_tolerance": sc.solver.echo_tolerance})


def cli_cache_check(sc, work: Path):
    """Run `minefinder simulate` twice in fresh processes sharing an empty NUMBA_CACHE_DIR."""
    exe = shutil.which("minefinder", path=str(Path(sys.executable).parent)) or shutil.which("minefinder")
    cache = work / "numba-cache"
    cache.mkdir()
    scene_path = work / "scene.toml"
    scene_path.write_text(sc.to_toml(), encoding="utf-8")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))

    def index_files():
        return {str(p.relative_to(cache)): (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
                for p in sorted(cache.rglob("*.nbi"))}

    # `import minefinder` (and the CLI module tree) must compile nothing.
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import minefinder, minefinder.cli, minefinder.simulate"], env=env,
                   check=True)
    runs = [{"what": "import minefinder.cli (fresh process, empty cache)", "seconds": time.perf_counter() - t0,
             "index_files": len(index_files()), "data_files": len(list(cache.rglob("*.nbc")))}]
    before = None
    for i in (1, 2):
        t0 = time.perf_counter()
        p = subprocess.run([exe, "simulate", str(scene_path), "--out", str(work / f"signal{i}.csv"), "--json",
                            "--quiet"], env=env, check=True, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        summary = json.loads(p.stdout)
        idx = index_files()
        runs.append({"what": f"minefinder simulate, process {i}", "seconds": wall,
                     "kernel_seconds": summary["wall_time"], "command_seconds": summary["total_seconds"],
                     "compile_seconds": summary["compile_seconds"],
                     "announced": "compiling kernels" in p.stderr,
                     "index_files": len(idx), "data_files": len(list(cache.rglob("*.nbc"))),
                     "index_unchanged": (idx == before) if before is not None else None})
        before = idx
    return runs


def _difference(big, small, repeats):
    """Median CPU (or wall) of ``big`` minus that of ``small``, and 1.25 × the standard error of the difference
    (1.25: the median's standard error over the mean's, for normal noise)."""
    big, small = np.asarray(big), np.asarray(small)
    return (float(np.median(big) - np.median(small)),
            float(1.25 * np.hypot(big.std(ddof=1), small.std(ddof=1)) / np.sqrt(repeats)))


def end_to_end(variants: dict, grains: int, work: Path, repeats: int) -> list[dict]:
    """Whole `minefinder simulate` processes on the benchmark scene minus the same on a 10-grain scene, against
    the plain Verlet loop run as a process the same way (the start-up both pay cancels in the difference).

    Parameters
    ----------
    variants : dict
        ``{name: benchmark scene}``, each run with its :func:`small_scene`; the first is the defaults.
    grains : int
        The benchmark scene's grains (the Verlet process builds it itself).
    work : Path
        A scratch directory.
    repeats : int
        Processes of each kind, interleaved so a burst of load hits every command alike.

    Returns
    -------
    list of dict
        One row per (signal only / with the echo) × variant, the Verlet processes shared between variants.
    """
    exe = [sys.executable, "-m", "minefinder"]
    paths = {}
    for i, (name, sc) in enumerate(variants.items()):
        for size, s in (("big", sc), ("small", small_scene(sc))):
            paths[name, size] = work / f"e2e-{i}-{size}.toml"
            paths[name, size].write_text(s.to_toml(), encoding="utf-8")
    first = next(iter(variants.values()))
    out = work / "e2e.csv"
    verlet = [sys.executable, "-c", _VERLET_PROCESS.format(bench_dir=str(BENCH_DIR), velocity=first.impulse.velocity,
                                                           duration=first.sensor.duration)]
    rows = []
    for label, flags, twin in (("signal only", [], "signal"), ("signal + echo (pristine twin)", ["--echo"], "twin")):
        mf = {name: {"big": [], "small": []} for name in variants}
        vl = {"big": [], "small": []}
        for _ in range(repeats):
            for size, g in (("big", grains), ("small", 10)):
                for name in variants:
                    mf[name][size].append(process_seconds(
                        exe + ["simulate", str(paths[name, size]), "--out", str(out), "-q", "--json"] + flags)[:2])
                vl[size].append(process_seconds(verlet + [str(g), twin])[:2])
        for name in variants:
            row = {"what": label if name == "defaults" else f"{label}, `{name}`", "variant": name,
                   "echo": bool(flags)}
            for k, i in (("wall", 0), ("cpu", 1)):
                for who, d in (("mf", mf[name]), ("verlet", vl)):
                    row[f"{who}_{k}"], row[f"{who}_{k}_err"] = _difference(
                        [r[i] for r in d["big"]], [r[i] for r in d["small"]], repeats)
                row[f"ratio_{k}"] = row[f"verlet_{k}"] / row[f"mf_{k}"]
            # the ratio's range from the standard errors of the two medians' differences
            lo = (row["verlet_cpu"] - row["verlet_cpu_err"]) / (row["mf_cpu"] + row["mf_cpu_err"])
            low_mf = row["mf_cpu"] - row["mf_cpu_err"]
            hi = (row["verlet_cpu"] + row["verlet_cpu_err"]) / low_mf if low_mf > 0 else float("inf")
            row["ratio_cpu_range"] = (lo, hi)
            # contention only ever adds CPU time: the fastest process of each kind is the least disturbed one
            fastest = {who: min(r[1] for r in d["big"]) - min(r[1] for r in d["small"])
                       for who, d in (("mf", mf[name]), ("verlet", vl))}
            row["mf_cpu_min"], row["ratio_cpu_min"] = fastest["mf"], fastest["verlet"] / fastest["mf"]
            row["mf_small_cpu"] = float(np.median([r[1] for r in mf[name]["small"]]))
            row["verlet_small_cpu"] = float(np.median([r[1] for r in vl["small"]]))
            rows.append(row)
    return rows


def in_process_split(variants: dict, work: Path, repeats: int) -> dict:
    """CPU seconds of the `simulate` command's work in one warm process (imports and kernel loading done), split
    into kernel and everything else, for each benchmark scene of ``variants`` and the 10-grain scene (fastest of
    ``repeats``): ``{name or "small": (total, kernel)}``."""
    from minefinder.cli.simulate import run_simulate
    from minefinder.forward import _kernels as K

    first = next(iter(variants.values()))
    paths = {}
    for i, (name, sc) in enumerate([*variants.items(), ("small", small_scene(first))]):
        paths[name] = work / f"split-{i}.toml"
        paths[name].write_text(sc.to_toml(), encoding="utf-8")
    kernel, real = [0.0], K.advance

    def timed(*a):
        t0 = time.thread_time()
        out = real(*a)
        kernel[0] += time.thread_time() - t0
        return out

    best = {}
    K.advance = timed
    try:
        for _ in range(repeats + 1):            # the first round loads what a new scene size needs
            for name, path in paths.items():
                kernel[0] = 0.0
                t0 = time.thread_time()
                run_simulate(path, work / "split.csv", progress=False)
                total = time.thread_time() - t0
                if name not in best or total < best[name][0]:
                    best[name] = (total, kernel[0])
    finally:
        K.advance = real
    return best


def startup(work: Path, repeats: int, velocity: float):
    """Process time of `simulate` on a 10-grain scene, `estimate` of its record and `--help`; whether each
    imported numba."""
    exe = [sys.executable, "-X", "importtime", "-m", "minefinder"]
    small = work / "tiny.toml"
    small.write_text(paper_scene(depth=5, velocity=velocity, grains=10).to_toml(), encoding="utf-8")
    sig = work / "paper.csv"
    paper = work / "paper.toml"
    paper.write_text(paper_scene(depth=500, velocity=0.1).to_toml(), encoding="utf-8")
    subprocess.run([sys.executable, "-m", "minefinder", "simulate", str(paper), "--out", str(sig), "-q"],
                   check=True)
    cmds = {"minefinder --help": ["--help"],
            "minefinder simulate (10 grains)": ["simulate", str(small), "--out", str(work / "t.csv"), "-q"],
            "minefinder estimate (paper chain record, vᵢ = 0.1)": ["estimate", str(sig), "--vi", "0.1"]}
    rows = []
    for name, args in cmds.items():
        wall, cpu, p = best_process(exe + args, repeats)
        rows.append({"what": name, "wall": wall, "cpu": cpu,
                     "numba": any(re.search(r"\|\s+numba$", line.rstrip()) for line in p.stderr.splitlines())})
    return rows


def _ratio(r) -> str:
    """A row's CPU ratio with its range, or its lower bound where minefinder's difference is not resolved."""
    lo, hi = r["ratio_cpu_range"]
    if r["mf_cpu"] - r["mf_cpu_err"] <= 0:
        return f"≥ {lo:.0f} (unresolved)"
    return f"{r['ratio_cpu']:.1f} ({lo:.0f}–{hi:.0f})".replace("inf", "∞")


def _ratio_text(r) -> str:
    """:func:`_ratio` in a sentence."""
    lo, hi = r["ratio_cpu_range"]
    if r["mf_cpu"] - r["mf_cpu_err"] <= 0:
        return f"at least {lo:.0f}× (minefinder's difference unresolved)"
    return f"{r['ratio_cpu']:.1f}× (range {lo:.0f}–{hi:.0f}×)".replace("inf", "∞")


def end_to_end_section(e2e, split, verlet_signal_seconds, *, grains, repeats, split_repeats, cores, load, aim,
                       md_table, g):
    """The report's "End to end: whole processes" section (markdown lines).

    ``split`` is :func:`in_process_split`'s result, ``verlet_signal_seconds`` the in-process CPU seconds of the
    Verlet loop on the benchmark scene's signal, ``load`` the load averages before and after.
    """
    L = ["## End to end: whole processes", "",
         f"Each command run as its own process {repeats} times, interleaved; medians of CPU time (user + system "
         f"of the child; wall time beside it), ± the standard error of the difference. Load average "
         f"{load[0]:.1f} before, {load[1]:.1f} after, on {cores} cores: wall times are inflated by other "
         f"processes, CPU times much less. Seconds are the {grains}-grain benchmark scene minus the same command "
         "on a 10-grain scene (start-up, imports and kernel loading cancel); the baseline is the plain Verlet "
         "loop above run as a process the same way (one set of Verlet processes serves every row).", "",
         md_table(["run", "minefinder CPU s", "Verlet CPU s", "× (CPU)", "× (CPU, fastest of each)",
                   "minefinder wall s", "Verlet wall s", "× (wall)", "10-grain process CPU s (minefinder / Verlet)"],
                  [[r["what"], f"{r['mf_cpu']:.3f} ± {r['mf_cpu_err']:.3f}",
                    f"{r['verlet_cpu']:.3f} ± {r['verlet_cpu_err']:.3f}", _ratio(r),
                    f"{r['ratio_cpu_min']:.1f}" if r["mf_cpu_min"] > 0 else "unresolved", g(r["mf_wall"]),
                    g(r["verlet_wall"]), f"{r['ratio_wall']:.1f}" if r["mf_wall"] > 0 else "unresolved",
                    f"{r['mf_small_cpu']:.2f} / {r['verlet_small_cpu']:.2f}"] for r in e2e]), "",
         "A ratio is *unresolved* where minefinder's difference is within its standard error of zero: then only "
         "its lower bound (Verlet's difference less its error over minefinder's plus its error) is given.", ""]
    by = {(r["variant"], r["echo"]): r for r in e2e}
    d_sig, d_echo = by["defaults", False], by["defaults", True]
    L.append(f"- End to end, `minefinder simulate` is **{_ratio_text(d_sig)}** (CPU) faster than the Verlet process "
             f"for the signal ({d_sig['ratio_cpu_min']:.1f}× between the fastest processes of each kind), "
             f"{_ratio_text(d_echo)} with `--echo` (aim ≥ {aim:g}×). A 10-grain process costs "
             f"{d_sig['mf_small_cpu']:.2f} s CPU: a difference of tens of milliseconds is near the resolution of "
             "whole-process timing on a shared machine.")
    for name in [n for n in split if n not in ("defaults", "small")]:
        t_sig, t_echo = by[name, False], by[name, True]
        L.append(f"- With `{name}`: **{_ratio_text(t_sig)}** for the signal, {_ratio_text(t_echo)} with `--echo` "
                 f"(minefinder's differences {t_sig['mf_cpu']:.3f} ± {t_sig['mf_cpu_err']:.3f} and "
                 f"{t_echo['mf_cpu']:.3f} ± {t_echo['mf_cpu_err']:.3f} s).")
    sm = split["small"]
    for name in [n for n in split if n != "small"]:
        big = split[name]
        diff = big[0] - sm[0]
        L.append(f"- Where the difference goes{'' if name == 'defaults' else f' with `{name}`'}, measured inside "
                 f"one warm process (the command's own work, fastest of {split_repeats}): the benchmark scene "
                 f"takes {big[0]:.3f} s CPU of which {big[1]:.3f} s in the kernel, the 10-grain scene {sm[0]:.3f} s "
                 f"of which {sm[1]:.4f} s; the non-kernel difference is {(big[0] - big[1]) - (sm[0] - sm[1]):.3f} s "
                 f"(model, budget, allocation; both write a CSV of 19 001 rows), and the Verlet loop's "
                 f"{verlet_signal_seconds:.3f} s over the whole difference is {verlet_signal_seconds / diff:.1f}×.")
    L += ["- End to end is therefore bounded by the in-process ratio; at the load of a shared machine the "
          "in-process split is the reliable figure.", ""]
    return L
