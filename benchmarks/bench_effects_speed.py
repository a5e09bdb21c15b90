"""Seconds of the default ``minefinder estimate`` per record with each bench effect, against a kick's record
timed in the same run.

Run: ``python benchmarks/bench_effects_speed.py [--records 5] [--repeats 1] [--effects kick,striker,...]
[--write] [--quick]``. ``--write`` writes the report to ``benchmarks/results/effects_speed.md``; ``--quick``
(at most 2 records per effect) writes it, and keeps the records, in a new temporary directory only, never over a
committed file (``--records 1`` makes it one). Without either, the report is printed only.

Records (seeded, made once per run, each until the wall's echo has returned): the paper's chain (N = 1000),
one 5-grain object per record at a drawn depth in 50–970, light and heavy in turn (mass ×0.5 and ×2 of the
grains around it), vᵢ or the striker's speed drawn in 0.03–0.1, and the effect of :data:`EFFECTS` drawn over
the range its inversion family uses. Each record is made twice, by two integrators: the project's own
(``simulate``, srkn4 at its automatic step) and a plain velocity-Verlet loop independent of the project's
kernels (``bench_simulate._verlet_loop`` at dt = 2e-4, with a striker body added here for the striker's
records; the chain's masses, overlaps and contact coefficients come from ``ChainModel``). An effect the
independent loop cannot make (a sensor's response, a damping law) has records from the project's integrator
only.

Each record is estimated by a whole process, ``python -m minefinder estimate REC.npz --json --quiet`` (plus
``--scene BENCH.toml`` for an effect read with its bench's scene), timed in wall seconds and in the child's
user + system CPU seconds (``resource.getrusage(RUSAGE_CHILDREN)``), and by ``estimate_record`` in this
process (kernels loaded, tables cached, the simulation cache cleared before each record). The report gives
each effect's median per integrator and its ratio to the kick's median of the same integrator in the same run
(the issue's bar: one effect at most doubles it), each record's reading, and the machine's load.

An effect is one entry of :data:`EFFECTS`: its name, how it changes a scene, whether the estimate is given the
bench's scene, whether the independent loop can make its records, and whether the inversion models it yet
(an effect it does not, ``supported=False``, runs only when named in ``--effects``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numba
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_simulate import _verlet_loop  # noqa: E402
from minefinder.forward import ChainModel, simulate  # noqa: E402
from minefinder.io.signal import Signal, write_signal  # noqa: E402
from minefinder.scene import Impulse, Impurity, Layer, SensorResponse, paper_scene  # noqa: E402

GRAINS = 1000
VERLET_DT = 2e-4
#: Objects stay this far from an interface (grains), as in the inversion's layered families.
APART = 30
OUT = ROOT / "benchmarks" / "results" / "effects_speed.md"


# -- the effects ----------------------------------------------------------------------------------------------

def _striker(sc, rng):
    mass = float(math.exp(rng.uniform(math.log(0.25), math.log(8.0))))
    return replace(sc, impulse=Impulse(striker_mass=mass, striker_speed=sc.impulse.velocity))


def _layer(sc, rng):
    depths = [i.depth for i in sc.impurities]
    while True:
        start = int(rng.integers(200, 901))
        if all(abs(d - start) >= APART and abs(d + 4 - start) >= APART for d in depths):
            break
    mass = float(rng.uniform(0.7, 2.0))
    layer = Layer(start=start, mass=mass, contact_coefficient=sc.chain.contact_coefficient * rng.uniform(0.5, 2.0))
    # an object's mass stays a ratio to the grains around it (an object of the layer's mass is none)
    imps = [replace(i, mass=i.mass * mass) if i.depth >= start else i for i in sc.impurities]
    return replace(sc.with_(impurities=imps), layers=(layer,))


def _low_pass(sc, rng):
    # cutoffs 0.6–3: the echo's leading peak attenuated by 3–40 % (benchmarks/bench_effects.py)
    return sc.with_(sensor={"response": SensorResponse(kind="butterworth", order=2,
                                                       cutoff=float(rng.uniform(0.6, 3.0)))})


def _viscoelastic(sc, rng):
    # η 0.38–8.1: 2–30 % of the incident peak lost by grain 500 (benchmarks/bench_effects.py)
    return sc.with_(chain={"damping": float(math.exp(rng.uniform(math.log(0.3805), math.log(8.109)))),
                           "damping_law": "viscoelastic"})


def _object_stiffness(sc, rng):
    ratio = float(math.exp(rng.uniform(math.log(0.02), math.log(5.0))))
    a = sc.chain.contact_coefficient
    return sc.with_(impurities=[replace(i, contact_coefficient=a * ratio, host_contact_coefficient=a * 2 * ratio
                                        / (1 + ratio)) for i in sc.impurities])


@dataclass(frozen=True)
class Effect:
    """One bench effect of the benchmark.

    Attributes
    ----------
    name : str
    add : callable
        ``add(scene, rng) -> scene``: the effect, drawn with ``rng``, on a scene that already holds its object.
    scene_given : bool
        The estimate is given the bench's scene without its objects (``--scene``): the inversion reads the
        effect only so.
    independent : bool
        The independent Verlet loop can make its records (only masses, contacts and the source differ).
    supported : bool
        The inversion models the effect; an unsupported one runs only when named.
    """

    name: str
    add: Callable
    scene_given: bool = False
    independent: bool = True
    supported: bool = True


EFFECTS = (
    Effect("kick", lambda sc, rng: sc),
    Effect("striker", _striker),
    Effect("layer", _layer),
    Effect("low-pass sensor (scene given)", _low_pass, scene_given=True, independent=False),
    Effect("low-pass sensor (fitted)", _low_pass, independent=False),
    Effect("viscoelastic", _viscoelastic, independent=False),
    Effect("object stiffness", _object_stiffness),
)
BASELINE = "kick"


# -- the records ----------------------------------------------------------------------------------------------

def _scene(effect, k, seed):
    """(scene, object depth) of record ``k`` of ``effect``: its own seeded draw."""
    rng = np.random.default_rng([seed, EFFECTS.index(effect), k])
    vi = float(rng.uniform(0.03, 0.1))
    depth = int(rng.integers(50, GRAINS - 29))
    sc = paper_scene(depth=None, velocity=vi).with_(
        impurities=[Impurity(depth=depth, count=5, mass=0.5 if k % 2 == 0 else 2.0)])
    return effect.add(sc, rng), depth


def verlet_record(sc, duration, dt=VERLET_DT):
    """``(t, v)`` of grain 1 by plain velocity Verlet at ``dt`` (the kick by ``bench_simulate``'s loop; a
    striker by :func:`_verlet_striker_loop`), sampled at the scene's sensor interval to ``duration``."""
    kick = replace(sc, impulse=Impulse(velocity=sc.impulse.striker_speed)) if sc.impulse.has_striker else sc
    m = ChainModel.from_scene(kick)
    n = sc.chain.grains
    stride = int(round(sc.sensor.sample_interval / dt))
    n_steps = int(round(duration / dt))
    u, v, a = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n)
    trace = np.zeros(n_steps // stride + 1)
    if sc.impulse.has_striker:
        # the striker touches grain 1 unloaded at t = 0 and has the chain's contact law with it (V = a·δ^2.5)
        coefficient = 2.5 * (sc.impulse.striker_contact_coefficient or sc.chain.contact_coefficient)
        _verlet_striker_loop(u, v, a, 1.0 / m.masses, m.overlaps, m.force_coefficient, m.static_force, dt, n_steps,
                             stride, trace, sc.impulse.striker_mass, sc.impulse.striker_speed, coefficient,
                             sc.chain.gravity)
    else:
        v[0] = -sc.impulse.velocity
        trace[0] = v[0]
        _verlet_loop(u, v, a, 1.0 / m.masses, m.overlaps, m.force_coefficient, m.static_force, dt, n_steps, stride,
                     trace)
    return np.arange(trace.size) * sc.sensor.sample_interval, trace


@numba.njit(cache=True)
def _verlet_striker_loop(u, v, a, invm, d0, c, f0, dt, n_steps, stride, trace, ms, vs, cs, g):
    """Plain velocity Verlet of a striker (mass ``ms``, speed ``vs`` down, weight ``ms·g``) on the chain of
    ``_verlet_loop``: its displacement ``x`` from the unloaded touch, overlap ``max(u[0] − x, 0)``."""
    n = invm.shape[0]
    x, xv, xa = 0.0, -vs, -g
    for step in range(n_steps):
        xv += 0.5 * dt * xa
        x += dt * xv
        for k in range(n):
            v[k] += 0.5 * dt * a[k]
            u[k] += dt * v[k]
        ds = max(u[0] - x, 0.0)
        above = cs * ds * np.sqrt(ds)
        xa = above / ms - g
        for k in range(n):
            d = max(d0[k] + u[k + 1] - u[k], 0.0)
            f = c[k] * d * np.sqrt(d) - f0[k]
            a[k] = (f - above) * invm[k]
            above = f
        xv += 0.5 * dt * xa
        for k in range(n):
            v[k] += 0.5 * dt * a[k]
        if (step + 1) % stride == 0:
            trace[(step + 1) // stride] = v[0]



def make_records(folder: Path, effects, records: int, seed: int) -> list[dict]:
    """Simulate every record of ``effects`` into ``folder`` by each integrator; one dict per record."""
    out = []
    for effect in effects:
        for k in range(records):
            sc, depth = _scene(effect, k, seed)
            # every record runs until the wall's echo has returned (an interface below the object is in it)
            own = simulate(sc.with_(sensor={"duration": float(simulate(sc.pristine()).t[-1])}))
            made = [("own", (own.t, own.v))]
            if effect.independent:
                made.append(("verlet", verlet_record(sc, float(own.t[-1]))))
            bench = None
            if effect.scene_given:
                bench = folder / f"bench_{EFFECTS.index(effect)}_{k}.toml"
                bench.write_text(sc.pristine().to_toml(), encoding="utf-8")
            for integrator, (t, v) in made:
                path = folder / f"{integrator}_{EFFECTS.index(effect)}_{k}.npz"
                write_signal(path, Signal(t, v, units="program"))
                out.append(dict(effect=effect.name, integrator=integrator, k=k, depth=depth, path=path,
                                scene=bench, bench=sc.pristine() if bench else None))
    return out


# -- the timings ----------------------------------------------------------------------------------------------

def run_process(rec: dict) -> tuple[dict, float, float]:
    """(JSON of ``estimate``, wall seconds, CPU seconds user + sys) of one whole CLI process."""
    cmd = [sys.executable, "-m", "minefinder", "estimate", str(rec["path"]), "--json", "--quiet"]
    if rec["scene"] is not None:
        cmd += ["--scene", str(rec["scene"])]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=str(ROOT))
    wall = time.perf_counter() - w0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if p.returncode != 0:
        return {"error": (p.stderr.strip().splitlines() or ["(no message)"])[-1]}, wall, cpu
    return json.loads(p.stdout), wall, cpu


def run_in_process(rec: dict) -> tuple[dict, float, float]:
    """(record dict, wall seconds, CPU seconds of this process) of ``estimate_record``, simulation cache cleared."""
    from minefinder.base.errors import MinefinderError
    from minefinder.inversion import estimate_record, simmodel
    from minefinder.io.signal import read_signal

    simmodel.clear_cache()
    sig = read_signal(rec["path"])
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        if rec["bench"] is not None:
            out = estimate_record(sig, None, medium=rec["bench"]).record
        else:
            out = estimate_record(sig, None, medium_model="fit").record
    except MinefinderError as exc:
        out = {"error": str(exc)}
    return out, time.perf_counter() - w0, time.process_time() - c0


def reading(js: dict) -> str:
    """Depths of the objects and interfaces an ``estimate --json`` object reports (or its error)."""
    if "error" in js:
        return f"error: {js['error'][:80]}"
    bits = [f"{e['depth']:.2f}" for e in js.get("echoes") or []]
    bits += [f"interface {i['depth']:.2f}" for i in js.get("interfaces") or []]
    return ", ".join(bits) or "nothing"


def _median(rows, key):
    return statistics.median(r[key] for r in rows)


def report(rows, args) -> str:
    """The Markdown report: per effect and integrator, then per record."""
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    head = (f"`python benchmarks/bench_effects_speed.py --records {args.records} --repeats {args.repeats} "
            f"--seed {args.seed}`; machine: `{uptime}`; {os.cpu_count()} CPUs.\n\n"
            "Whole `minefinder estimate` processes (wall and child CPU seconds) and `estimate_record` in this "
            f"process; ratio: the effect's median over the median {BASELINE!r} record of the same integrator "
            "in this run (the bar: ≤ 2).\n")
    lines = [head, "| effect | integrator | records | CLI wall s | CLI CPU s | CPU ratio | in-process wall s | "
             "in-process CPU s | CPU ratio | ≤ 2× |", "|---|---|---|---|---|---|---|---|---|---|"]
    groups = {}
    for r in rows:
        groups.setdefault((r["effect"], r["integrator"]), []).append(r)
    for (effect, integrator), rs in groups.items():
        base = groups.get((BASELINE, integrator))
        cli_ratio = _median(rs, "cli_cpu") / _median(base, "cli_cpu") if base else math.nan
        in_ratio = _median(rs, "in_cpu") / _median(base, "in_cpu") if base else math.nan
        verdict = "—" if effect == BASELINE or not base else ("yes" if max(cli_ratio, in_ratio) <= 2.0 else "NO")
        lines.append(f"| {effect} | {integrator} | {len(rs)} | {_median(rs, 'cli_wall'):.2f} | "
                     f"{_median(rs, 'cli_cpu'):.2f} | {cli_ratio:.2f} | {_median(rs, 'in_wall'):.2f} | "
                     f"{_median(rs, 'in_cpu'):.2f} | {in_ratio:.2f} | {verdict} |")
    lines += ["", "| effect | integrator | record | true depth | CLI reading | CLI wall s | CLI CPU s | "
              "in-process CPU s | load (1 min) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['effect']} | {r['integrator']} | {r['k']} | {r['depth']} | {r['reading']} | "
                     f"{r['cli_wall']:.2f} | {r['cli_cpu']:.2f} | {r['in_cpu']:.2f} | {r['load']:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=5, help="records per effect (and per integrator)")
    ap.add_argument("--repeats", type=int, default=1, help="timings per record (median kept)")
    ap.add_argument("--seed", type=int, default=21)
    ap.add_argument("--effects", default="supported",
                    help="comma-separated effect names, 'supported' (default) or 'all'")
    ap.add_argument("--write", action="store_true", help=f"write the report to {OUT.relative_to(ROOT)}")
    ap.add_argument("--quick", action="store_true",
                    help="at most 2 records per effect; the report and records go to a new temporary directory")
    args = ap.parse_args(argv)
    if args.quick:
        args.records = min(args.records, 2)
    names = {e.name: e for e in EFFECTS}
    if args.effects == "supported":
        effects = [e for e in EFFECTS if e.supported]
    elif args.effects == "all":
        effects = list(EFFECTS)
    else:
        unknown = [n for n in args.effects.split(",") if n.strip() not in names]
        if unknown:
            ap.error(f"unknown effects {unknown}; known: {list(names)}")
        effects = [names[n.strip()] for n in args.effects.split(",")]
    if names[BASELINE] not in effects:
        effects.insert(0, names[BASELINE])
    keep = Path(tempfile.mkdtemp(prefix="bench_effects_speed_")) if args.quick else None
    with tempfile.TemporaryDirectory() as tmp:
        folder = keep or Path(tmp)
        records = make_records(folder, effects, args.records, args.seed)
        run_in_process(records[0])        # kernels loaded and tables read before the first timing
        rows = []
        for rec in records:
            cli = [run_process(rec) for _ in range(args.repeats)]
            inp = [run_in_process(rec) for _ in range(args.repeats)]
            row = dict(effect=rec["effect"], integrator=rec["integrator"], k=rec["k"], depth=rec["depth"],
                       reading=reading(cli[-1][0]), cli_wall=statistics.median(c[1] for c in cli),
                       cli_cpu=statistics.median(c[2] for c in cli), in_wall=statistics.median(c[1] for c in inp),
                       in_cpu=statistics.median(c[2] for c in inp), load=os.getloadavg()[0])
            print(json.dumps(row), flush=True)
            rows.append(row)
    text = report(rows, args)
    print(text)
    if keep is not None:
        (keep / OUT.name).write_text(text, encoding="utf-8")
        print(f"quick run: report and records in {keep}")
    elif args.write:
        OUT.write_text(f"# Speed of `estimate` per bench effect\n\n{text}", encoding="utf-8")


if __name__ == "__main__":
    main()
