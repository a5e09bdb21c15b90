"""Speed benchmark: `minefinder simulate` against a plain full-chain velocity-Verlet loop.

Scene: the paper's Hertz chain (a = 5657, g = 1, grain mass 1) scaled to N = 3000 grains, 5 grains of mass 0.5
from grain 1500, impulse vᵢ = 0.05, surface signal (grain 1's velocity) to t = 38, sampled every 0.002.

Runs, all in this process after a JIT warm-up; compute seconds are CPU seconds of the running thread (the
numba kernels run in it; unlike wall time this ignores other processes on a shared machine), best of several
repeats:

* **baseline** — velocity Verlet written here in the plainest way (integrate displacements from equilibrium,
  every grain every step, dt = 2e-4), once for the chain and once for its pristine twin;
* **reference** — minefinder's srkn4 at dt = 5e-4 on the full chain (shortcuts off), converged far below the
  accuracies compared here;
* **minefinder** — ``simulate(scene)`` with its defaults and ``pristine_twin``, timed around the whole call
  (setup included; the baseline is timed around its loop only, which favours the baseline);
* **minefinder at the baseline's accuracy** — the same with ``[solver] echo_tolerance`` set to the baseline's
  echo error measured in this run (so minefinder is at least as accurate as the baseline);
* **other steps**: srkn4 at other fractions of its stability limit, for the trade-off around the default.

Echo error: ``max_t |echo(t) - echo_ref(t)| / vᵢ`` over the record, the echo being the signal minus the pristine
signal of the *same* solver setting; the signal error ``max_t |v(t) - v_ref(t)| / vᵢ`` is shown beside it (the
two differ: most of an integrator's phase error is common to signal and twin and cancels in the echo).

Also: ns per grain force evaluation of the kernel against an exact-sqrt loop measured in the same run; two
``minefinder simulate`` processes with a fresh ``NUMBA_CACHE_DIR`` (the second must load, not compile); whole
processes end to end (the benchmark scene minus a 10-grain scene, against the Verlet loop as a process; for the
defaults and at the baseline's accuracy); the start-up of ``simulate``, ``estimate`` and ``--help``
(these whole-process measurements live in ``_endtoend.py``); the per-run overhead of a calibration sweep.

Run: ``python benchmarks/bench_simulate.py [--repeats 3] [--out benchmarks/results/simulate.md]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from _endtoend import cli_cache_check, end_to_end, end_to_end_section, in_process_split, startup
from minefinder import bench
from minefinder.scene import paper_scene
from minefinder.forward import AUTO_METHOD, AUTO_SAFETY, ChainModel, pristine_twin, resolve_solver, simulate

GRAINS, DEPTH, VELOCITY, DURATION = 3000, 1500, 0.05, 38.0
BASELINE_DT = 2e-4
REFERENCE_DT = 5e-4
#: Step fractions from `minefinder bench accuracy-cost` (benchmarks/results/README.md): the recommended default
#: for ordinary impulses, and a more cautious one.
RECOMMENDED_SAFETIES = (0.3, 0.25)
ACCURACY_BAR = 2.5e-3      # the echo must stay within 2.5e-3 of a converged run
SPEEDUP_BAR, SPEEDUP_AIM = 10.0, 20.0
KERNEL_BAR = 1.5           # the kernel must stay within 1.5x of the sqrt-throughput floor


def scene():
    return paper_scene(depth=DEPTH, velocity=VELOCITY, grains=GRAINS).with_(sensor={"duration": DURATION})


# -- the baseline -----------------------------------------------------------------------------------------

@numba.njit(cache=True)
def _verlet_loop(u, v, a, invm, d0, c, f0, dt, n_steps, stride, trace):
    """Plain velocity Verlet on displacements from equilibrium, Hertz force c·δ^1.5, every grain every step."""
    n = invm.shape[0]
    for step in range(n_steps):
        for k in range(n):
            v[k] += 0.5 * dt * a[k]
            u[k] += dt * v[k]
        above = 0.0
        for k in range(n):      # contact k below grain k; u[n] is the wall (0)
            d = max(d0[k] + u[k + 1] - u[k], 0.0)
            f = c[k] * d * np.sqrt(d) - f0[k]
            a[k] = (f - above) * invm[k]
            above = f
        for k in range(n):
            v[k] += 0.5 * dt * a[k]
        if (step + 1) % stride == 0:
            trace[(step + 1) // stride] = v[0]


def baseline(sc, dt=BASELINE_DT):
    """(seconds of the loop, top-grain velocity every sample interval) of the plain Verlet baseline."""
    m = ChainModel.from_scene(sc)
    n = sc.chain.grains
    ds = sc.sensor.sample_interval
    stride = int(round(ds / dt))
    n_steps = int(round(sc.sensor.duration / dt))
    u, v, a = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n)
    v[0] = -sc.impulse.velocity
    trace = np.zeros(n_steps // stride + 1)
    trace[0] = v[0]
    t0 = time.thread_time()
    _verlet_loop(u, v, a, 1.0 / m.masses, m.overlaps, m.force_coefficient, m.static_force, dt, n_steps, stride,
                 trace)
    return time.thread_time() - t0, trace


# -- measurement helpers -------------------------------------------------------------------------------------

def best_simulate(sc, repeats):
    """Fastest of ``repeats`` simulate + pristine_twin calls, CPU-timed around the calls (setup included)."""
    best = None
    for _ in range(repeats):
        t0 = time.thread_time()
        r = simulate(sc)
        t1 = time.thread_time()
        p = pristine_twin(r)
        t2 = time.thread_time()
        if best is None or (t2 - t0) < best[0]:
            best = (t2 - t0, t1 - t0, r, p)
    return best


def calibration_overhead(repeats):
    """CPU time of a serial calibration sweep against its kernel CPU time (the kernel entry timed in place)."""
    import dataclasses

    from minefinder.calibrate import CalibrationSpec, calibrate
    from minefinder.forward import _kernels as K
    from minefinder.tables import shipped_table_dir

    full = CalibrationSpec.from_toml(shipped_table_dir() / "paper-n2.5.toml")
    spec = dataclasses.replace(full, vi=(0.05,), depths=full.depths[::2])
    kernel = [0.0]
    real = K.advance

    def timed(*a):
        t0 = time.thread_time()
        r = real(*a)
        kernel[0] += time.thread_time() - t0
        return r

    best = None
    load = os.getloadavg()[0]
    K.advance = timed
    try:
        with tempfile.TemporaryDirectory(prefix="mf-cal-") as tmp:
            calibrate(spec, Path(tmp) / "warm.npz", backend="serial", n_jobs=1, progress=False)
            for i in range(repeats):
                kernel[0] = 0.0
                t0, w0 = time.thread_time(), time.perf_counter()
                calibrate(spec, Path(tmp) / f"t{i}.npz", backend="serial", n_jobs=1, progress=False)
                cpu, wall = time.thread_time() - t0, time.perf_counter() - w0
                if best is None or cpu < best["cpu"]:
                    best = {"runs": spec.n_runs, "cpu": cpu, "wall": wall, "kernel": kernel[0]}
    finally:
        K.advance = real
    best["load"] = load
    best["overhead"] = (best["cpu"] - best["kernel"]) / best["kernel"]
    best["per_run_ms"] = 1e3 * (best["cpu"] - best["kernel"]) / best["runs"]
    return best


def md_table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def g(x, d=3):
    return "—" if x is None else (f"{x:.{d}g}" if isinstance(x, float) else str(x))


# -- main -----------------------------------------------------------------------------------------------------

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="repeats per timed run (best kept)")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "simulate.md")
    args = ap.parse_args(argv)
    R = args.repeats

    t_start = time.perf_counter()
    machine = bench.machine_info()
    print(f"# warm-up ({machine['cpu']})", file=sys.stderr)
    bench.warm_up()
    small = paper_scene(depth=5, velocity=0.05, grains=20).with_(sensor={"duration": 0.1})
    baseline(small)

    sc = scene()
    pristine = sc.pristine()
    vi = VELOCITY

    print("# baseline: plain full-chain velocity Verlet, dt = 2e-4", file=sys.stderr)
    b_sig = min((baseline(sc) for _ in range(R)), key=lambda x: x[0])
    b_pri = min((baseline(pristine) for _ in range(R)), key=lambda x: x[0])
    n_b = int(round(DURATION / BASELINE_DT))

    print("# converged reference: srkn4, dt = 5e-4, full chain", file=sys.stderr)
    ref_s, ref = bench.cpu_timed(simulate, sc.with_(solver={"method": "srkn4", "dt": REFERENCE_DT}),
                                 active_window=False, light_cone=False)
    ref_ps, ref_p = bench.cpu_timed(simulate, pristine.with_(solver={"method": "srkn4", "dt": REFERENCE_DT}),
                                    active_window=False, light_cone=False)
    half = simulate(sc.with_(solver={"method": "srkn4", "dt": REFERENCE_DT / 2}))
    half_p = simulate(pristine.with_(solver={"method": "srkn4", "dt": REFERENCE_DT / 2}))
    echo_ref = ref.v - ref_p.v
    ref_floor = float(np.max(np.abs((half.v - half_p.v) - echo_ref)) / vi)

    def errors(sig, pri):
        m = min(sig.size, echo_ref.size)
        return (float(np.max(np.abs((sig[:m] - pri[:m]) - echo_ref[:m])) / vi),
                float(np.max(np.abs(sig[:m] - ref.v[:m])) / vi))

    rows = []

    def add(name, method, dt, seconds, signal_seconds, grain_steps, evals, sig, pri, note=""):
        e_echo, e_sig = errors(sig, pri)
        rows.append(dict(name=name, method=method, dt=dt, seconds=seconds, signal_seconds=signal_seconds,
                         grain_steps=grain_steps, evals=evals, echo_error=e_echo, signal_error=e_sig, note=note))

    add("baseline: plain Verlet, full chain", "verlet", BASELINE_DT, b_sig[0] + b_pri[0], b_sig[0],
        n_b * GRAINS, n_b * GRAINS, b_sig[1], b_pri[1], "loop time only")
    add("reference: srkn4, full chain", "srkn4", REFERENCE_DT, ref_s + ref_ps, ref_s,
        ref.grain_steps, ref.force_evaluations, ref.v, ref_p.v, f"own echo error ≤ {ref_floor:.1g} (vs dt/2)")

    print("# minefinder simulate, defaults", file=sys.stderr)
    s, s1, r, p = best_simulate(sc, R)
    add("**minefinder `simulate` (defaults)**", r.method, r.dt, s, s1, r.grain_steps, r.force_evaluations, r.v,
        p.v, f"{AUTO_METHOD} at {AUTO_SAFETY[AUTO_METHOD]:g} × limit; window + light cone; deepest grain "
        f"{r.max_window}")
    default_kernel_ns = 1e9 * s1 / r.force_evaluations

    method, dt_auto, lim_full = resolve_solver(sc)
    # minefinder asked for the baseline's own accuracy: echo_tolerance = the baseline's measured echo error
    tol = rows[0]["echo_error"]
    sc_tol = sc.with_(solver={"echo_tolerance": tol})
    tol_name = f"echo_tolerance = {tol:.3g}"
    print(f"# minefinder simulate, {tol_name} (the baseline's echo error)", file=sys.stderr)
    s, s1, r_t, p_t = best_simulate(sc_tol, R)
    add(f"**minefinder `simulate`, `{tol_name}`** (the baseline's echo error)", r_t.method, r_t.dt, s, s1,
        r_t.grain_steps, r_t.force_evaluations, r_t.v, p_t.v,
        f"{AUTO_METHOD} at {r_t.dt / lim_full:.3g} × limit; window + light cone; deepest grain {r_t.max_window}")
    for safety in RECOMMENDED_SAFETIES:
        name = f"other step: {AUTO_METHOD} at {safety:g} × limit"
        print(f"# {name}", file=sys.stderr)
        s, s1, r2, p2 = best_simulate(sc.with_(solver={"method": AUTO_METHOD, "dt": safety * lim_full}), R)
        add(name, r2.method, r2.dt, s, s1, r2.grain_steps, r2.force_evaluations, r2.v, p2.v,
            "for comparison")

    base_seconds = rows[0]["seconds"]
    for row in rows:
        row["speedup"] = base_seconds / row["seconds"]

    print("# kernel speed", file=sys.stderr)
    kdt = dt_auto
    k_steps = int(round(10.0 / kdt))
    k_sc = sc.with_(solver={"method": AUTO_METHOD, "dt": kdt},
                    sensor={"duration": k_steps * kdt, "sample_interval": kdt})
    lin_sc = k_sc.with_(chain={"exponent": 2.0})        # force linear in the overlap: no sqrt at all
    simulate(lin_sc.with_(sensor={"duration": 10 * kdt}))
    pairs = []
    for _ in range(max(R, 5)):       # interleaved, so a burst of load hits the floor and the kernel alike
        f_ns = bench.sqrt_floor_ns(n=GRAINS, repeats=1)
        k_sec, kr = bench.cpu_timed(simulate, k_sc, active_window=False, light_cone=False)
        l_sec, lr = bench.cpu_timed(simulate, lin_sc, active_window=False, light_cone=False)
        pairs.append((f_ns, 1e9 * k_sec / kr.force_evaluations, 1e9 * l_sec / lr.force_evaluations))
    floor_ns, kernel_ns, linear_ns = (float(min(x)) for x in zip(*pairs))
    pair_ratio = float(np.median([k / f for f, k, _ in pairs]))
    verlet_ns = 1e9 * b_sig[0] / (n_b * GRAINS)

    print("# CLI processes with a fresh NUMBA_CACHE_DIR", file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="mf-bench-") as work:
        cli = cli_cache_check(sc, Path(work))
    print("# whole processes: end to end, start-up", file=sys.stderr)
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="mf-bench-") as work:
        variants = {"defaults": sc, tol_name: sc_tol}
        e2e = end_to_end(variants, GRAINS, Path(work), max(R, 7))   # differences of ~1 s processes: more repeats
        split = in_process_split(variants, Path(work), max(R, 5))
        boot = startup(Path(work), R, VELOCITY)
    load_after = os.getloadavg()
    print("# calibration overhead", file=sys.stderr)
    cal = calibration_overhead(R)

    # -- report -------------------------------------------------------------------------------------------
    d, t = rows[2], rows[3]
    ok_speed = d["speedup"] >= SPEEDUP_BAR
    ok_acc = d["echo_error"] <= ACCURACY_BAR and rows[0]["echo_error"] <= ACCURACY_BAR
    ok_kernel = kernel_ns <= KERNEL_BAR * floor_ns
    ok_cache = cli[2]["index_unchanged"] and cli[2]["seconds"] < cli[1]["seconds"]
    L = ["# `minefinder simulate` against a plain full-chain Verlet loop", "",
         f"Machine: {machine['cpu']}, {machine['usable_cores']} usable cores; Python {machine['python']}, numpy "
         f"{machine['numpy']}, numba {machine['numba']}. Generated by `benchmarks/bench_simulate.py` "
         f"(best of {R} repeats after a JIT warm-up; whole run {time.perf_counter() - t_start:.0f} s).", "",
         f"Scene: the paper's Hertz chain scaled to N = {GRAINS}, 5 grains of mass 0.5 from grain {DEPTH}, "
         f"vᵢ = {VELOCITY}, surface signal to t = {DURATION:g} (sampled every 0.002). Seconds: signal + pristine "
         "twin (the echo needs both), CPU seconds of the running thread (the machine is shared; wall time would "
         "count other processes' time-slices); the baseline is timed around its loop only, minefinder around "
         "the whole `simulate` + `pristine_twin` calls. Echo error: max |echo − echo_ref| / vᵢ over the record, the echo "
         "being signal − pristine of the same setting; signal error: max |v − v_ref| / vᵢ.", "",
         md_table(["run", "method", "dt", "grain-steps", "force evaluations", "seconds", "signal run only (s)",
                   "× faster than baseline", "echo error", "signal error", "note"],
                  [[r["name"], r["method"], g(r["dt"]), g(r["grain_steps"]), g(r["evals"]), g(r["seconds"]),
                    g(r["signal_seconds"]), f"{r['speedup']:.1f}", g(r["echo_error"]), g(r["signal_error"]),
                    r["note"]] for r in rows]), "",
         f"- **Speed**: minefinder's defaults are **{d['speedup']:.1f}×** faster than the baseline "
         f"({'meets' if ok_speed else 'MISSES'} the ≥ {SPEEDUP_BAR:g}× bar; aim {SPEEDUP_AIM:g}×), at echo error "
         f"{d['echo_error']:.2g} against the baseline's {rows[0]['echo_error']:.2g} "
         f"({'both within' if ok_acc else 'NOT within'} {ACCURACY_BAR:g}).",
         f"- **At the baseline's accuracy** (`{tol_name}`, the baseline's own echo error): **{t['speedup']:.1f}×** "
         f"faster than the baseline ({t['speedup'] / d['speedup']:.2f}× the defaults' speed-up) at echo error "
         f"{t['echo_error']:.2g} ({'within' if t['echo_error'] <= tol else 'NOT within'} the tolerance), "
         f"{t['grain_steps'] / d['grain_steps']:.2f}× the defaults' grain-steps.",
         "- Other steps: " + "; ".join(
             f"{r['name'].split(': ')[1]}: {r['speedup']:.1f}× at echo error {r['echo_error']:.2g}" for r in rows[4:])
         + ".", "",
         "## Kernel speed", "",
         md_table(["kernel", "ns per grain force evaluation", "× sqrt floor", "note"], [
             ["exact-sqrt loop over 3000 doubles (the floor)", g(floor_ns), "1", "measured in this run"],
             [f"minefinder {AUTO_METHOD}, full chain", g(kernel_ns), f"{kernel_ns / floor_ns:.2f}",
              f"dt = {kdt:.4g}, {kr.n_steps} steps; median of the {len(pairs)} interleaved pairs {pair_ratio:.2f}×"],
             [f"minefinder {AUTO_METHOD}, full chain, linear force (n = 2)", g(linear_ns),
              f"{linear_ns / floor_ns:.2f}", "the same pass without any sqrt"],
             [f"minefinder {AUTO_METHOD}, default run above (window + cone)", g(default_kernel_ns),
              f"{default_kernel_ns / floor_ns:.2f}", "includes window bookkeeping and Hermite sampling"],
             ["baseline Verlet loop", g(verlet_ns), f"{verlet_ns / floor_ns:.2f}", "one force pass per step"]]), "",
         f"- minefinder's kernel runs at **{kernel_ns / floor_ns:.2f}×** the sqrt floor "
         f"({'within' if ok_kernel else 'NOT within'} the bar of {KERNEL_BAR:g}×): one fused kick-drift-force "
         f"pass per srkn4 stage. Without any sqrt (a linear force) the same pass takes {linear_ns:.2g} ns: the "
         "sqrt is not what bounds it, but the rest of the pass (seven loads, three stores and the carry from one "
         "grain to the next); the floor is a plain sqrt loop over one array, which the compiler vectorises as it does the fused pass. Best of each of the interleaved pairs, CPU time; load average "
         f"{os.getloadavg()[0]:.1f}.", "",
         "## A second CLI process reuses the numba cache", "",
         md_table(["process", "wall seconds", "kernel seconds", "compile (or load) seconds", "command seconds",
                   "announced 'compiling kernels'", "cache index files", "cache data files", "index files unchanged"],
                  [[c["what"], g(c["seconds"]), g(c.get("kernel_seconds")), g(c.get("compile_seconds")),
                    g(c.get("command_seconds")), g(c.get("announced")), c["index_files"], c["data_files"],
                    g(c.get("index_unchanged"))] for c in cli]), "",
         f"- `import minefinder` compiles nothing ({cli[0]['index_files']} cache files after the import); the first "
         f"`simulate` process compiles and writes the cache ({cli[1]['seconds']:.1f} s), the second loads it "
         f"({cli[2]['seconds']:.1f} s; index files {'unchanged' if cli[2]['index_unchanged'] else 'CHANGED'}): "
         f"{'reused' if ok_cache else 'NOT reused'}.", "",
         *end_to_end_section(e2e, split, b_sig[0], grains=GRAINS, repeats=max(R, 7), split_repeats=max(R, 5),
                             cores=machine["usable_cores"], load=(load_before[0], load_after[0]), aim=SPEEDUP_AIM,
                             md_table=md_table, g=g),
         "## Start-up", "",
         md_table(["command", "CPU seconds", "wall seconds", "imports numba"],
                  [[b["what"], g(b["cpu"]), g(b["wall"]), g(b["numba"])] for b in boot]), "",
         "## Calibration: per-run overhead", "",
         f"A serial sweep of {cal['runs']} runs (the shipped n = 2.5 spec at vᵢ = 0.05, every other depth), "
         f"CPU seconds of the sweep against CPU seconds inside the kernel entry (timed in place), best of {R}:", "",
         md_table(["runs", "sweep CPU s", "kernel CPU s", "overhead / kernel", "overhead per run (ms)",
                   "sweep wall s"],
                  [[cal["runs"], g(cal["cpu"]), g(cal["kernel"]), f"{100 * cal['overhead']:.1f} %",
                    f"{cal['per_run_ms']:.2f}", g(cal["wall"])]]), "",
         f"- Per-run Python overhead is **{100 * cal['overhead']:.1f} %** of kernel time (aim ≤ 10 %); the "
         "checkpoints are written in batches (one file per run, renamed into place, no fsync per run). Load "
         f"average {cal['load']:.1f} at the start of the sweeps.", ""]
    text = "\n".join(L)
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    print(f"# wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
