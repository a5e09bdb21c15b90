"""CPU seconds of the default ``minefinder estimate`` (``--medium fit``) per 1000-grain record, by integrator.

Run: ``python benchmarks/bench_estimate_speed.py [--baseline TREE] [--repeats 1] [--in-process]
[--out benchmarks/results/estimate_speed.md] [--json-dir DIR]``.

Records (made once per run, seeded): the paper's chain (N = 1000), vᵢ drawn in 0.03–0.1, one object of 5 grains
(light, mass 0.5, or heavy, mass 2) at a drawn depth in 100–900, and one pristine chain; simulated by the
project's own srkn4 step (``auto``), by velocity Verlet at dt = 2e-4 and 1e-3 and by Gear's predictor-corrector at
dt = 5e-4 ("records from another integrator": their own echo errors are 1e-4–1e-3 · vᵢ).

Each record is estimated by a whole process, ``python -m minefinder estimate REC.npz --json --quiet``, with the
code tree of this checkout and, with ``--baseline TREE``, with another checkout (e.g. ``git worktree add
--detach /tmp/base main``) in the same run, record by record, so both meet the same machine load. A process's
time is user + system CPU seconds of the child (``resource.getrusage(RUSAGE_CHILDREN)``), not wall: the
machines are shared. ``--in-process`` also times ``estimate_record`` in this process (kernels loaded, tables
cached, the simulation cache cleared before each record). The report gives each record's CPU seconds, the
median, the ratio against the baseline tree (or, without one, against the median srkn4 record), whether the
depths and intervals agree between the two trees to 1e-6 grain, and the machine's ``uptime``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from minefinder.forward import simulate  # noqa: E402
from minefinder.io.signal import Signal, write_signal  # noqa: E402
from minefinder.scene import Impurity, paper_scene  # noqa: E402

#: name, solver section, object kind ("light", "heavy" or None: pristine)
RECORDS = [
    ("srkn4 auto, light", {}, "light"),
    ("srkn4 auto, heavy", {}, "heavy"),
    ("verlet 2e-4, light", {"method": "verlet", "dt": 2e-4}, "light"),
    ("verlet 2e-4, heavy", {"method": "verlet", "dt": 2e-4}, "heavy"),
    ("verlet 1e-3, light", {"method": "verlet", "dt": 1e-3}, "light"),
    ("gear3 5e-4, light", {"method": "gear3", "dt": 5e-4}, "light"),
    ("gear3 5e-4, heavy", {"method": "gear3", "dt": 5e-4}, "heavy"),
    ("verlet 2e-4, pristine", {"method": "verlet", "dt": 2e-4}, None),
]
MASS = {"light": 0.5, "heavy": 2.0}


def make_records(folder: Path, seed: int = 19) -> list[dict]:
    """Simulate :data:`RECORDS` into ``folder`` (``.npz``); one dict per record (name, path, truth)."""
    rng = np.random.default_rng(seed)
    out = []
    for i, (name, solver, kind) in enumerate(RECORDS):
        vi = float(rng.uniform(0.03, 0.1))
        depth = int(rng.integers(100, 900))
        sc = paper_scene(depth=None, velocity=vi)
        if kind is not None:
            sc = sc.with_(impurities=(Impurity(depth=depth, count=5, mass=MASS[kind]),))
        if solver:
            sc = sc.with_(solver=solver)
        r = simulate(sc)
        path = folder / f"rec{i}.npz"
        write_signal(path, Signal(r.t, r.v, units="program"))
        out.append({"name": name, "path": path, "vi": vi, "depth": depth if kind else None, "kind": kind})
    return out


def run_process(tree: Path, record: Path) -> tuple[dict, float, float]:
    """(JSON of ``estimate``, CPU seconds user + sys, wall seconds) of one whole CLI process on ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "minefinder", "estimate", str(record), "--json", "--quiet"],
                       env=env, capture_output=True, text=True, cwd=str(tree))
    wall = time.perf_counter() - w0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if p.returncode != 0:
        return {"error": p.stderr.strip().splitlines()[-1:]}, cpu, wall
    return json.loads(p.stdout), cpu, wall


def run_in_process(record: Path) -> tuple[dict, float]:
    """(record dict, CPU seconds of this process) of ``estimate_record`` on ``record``, simulation cache cleared."""
    from minefinder.inversion import estimate_record, simmodel
    from minefinder.io.signal import read_signal

    simmodel.clear_cache()
    sig = read_signal(record)
    c0 = time.process_time()
    res = estimate_record(sig, None, medium_model="fit")
    return res.record, time.process_time() - c0


def depths(js: dict) -> list[tuple]:
    """(depth, interval) of every echo of an ``estimate --json`` object, and the bottom's depth."""
    if "error" in js:
        return [("error", tuple(js["error"]))]
    rows = [(e.get("depth"), tuple(e.get("depth_interval") or ())) for e in js.get("echoes") or []]
    bottom = js.get("bottom") or {}
    return rows + [("bottom", bottom.get("depth") if isinstance(bottom, dict) else bottom)]


def same_depths(a: dict, b: dict, tol: float = 1e-6) -> bool:
    """Whether two estimates give the same depths and intervals to ``tol`` grains."""
    da, db = depths(a), depths(b)
    if len(da) != len(db):
        return False
    for x, y in zip(da, db):
        fx, fy = list(_flat(x)), list(_flat(y))
        if len(fx) != len(fy):
            return False
        for u, v in zip(fx, fy):
            if isinstance(u, (int, float)) and isinstance(v, (int, float)):
                if abs(u - v) > tol:
                    return False
            elif u != v:
                return False
    return True


def _flat(x):
    for item in x:
        if isinstance(item, tuple):
            yield from item
        else:
            yield item


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, help="another code tree (a checkout) timed in the same run")
    ap.add_argument("--repeats", type=int, default=1, help="processes per record and tree (median kept)")
    ap.add_argument("--in-process", action="store_true", help="also time estimate_record in this process")
    ap.add_argument("--only", type=int, nargs="*", help="indices of RECORDS to run")
    ap.add_argument("--out", type=Path, help="write the Markdown report here too")
    ap.add_argument("--json-dir", type=Path, help="keep each estimate's JSON here (tree_rec.json)")
    a = ap.parse_args(argv)
    trees = [("this", ROOT)] + ([("baseline", a.baseline.resolve())] if a.baseline else [])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        records = make_records(Path(tmp))
        if a.only is not None:
            records = [records[i] for i in a.only]
        if a.in_process:       # kernels loaded and the scikit-learn import paid before the first timing
            run_in_process(records[0]["path"])
        for rec in records:
            row = {"name": rec["name"], "depth": rec["depth"], "vi": rec["vi"]}
            for label, tree in trees:
                cpus, walls = [], []
                for _ in range(a.repeats):
                    js, cpu, wall = run_process(tree, rec["path"])
                    cpus.append(cpu)
                    walls.append(wall)
                row[label] = statistics.median(cpus)
                row[label + "_wall"] = statistics.median(walls)
                row[label + "_json"] = js
                if a.json_dir:
                    a.json_dir.mkdir(parents=True, exist_ok=True)
                    (a.json_dir / f"{label}_{rec['path'].stem}.json").write_text(json.dumps(js, indent=1))
            if a.in_process:
                js, cpu = run_in_process(rec["path"])
                row["in_process"] = cpu
                row["in_process_same"] = same_depths(js, row["this_json"])
            if a.baseline:
                row["same"] = same_depths(row["this_json"], row["baseline_json"])
            print(_line(row), flush=True)
            rows.append(row)
    report = _report(rows, a)
    print(report)
    if a.out:
        a.out.write_text(report, encoding="utf-8")


def _line(row) -> str:
    bits = [f"{row['name']:<22} depth {row['depth']}  this {row['this']:.2f} s CPU ({row['this_wall']:.2f} wall)"]
    if "baseline" in row:
        bits.append(f"baseline {row['baseline']:.2f} s CPU  same {row['same']}")
    if "in_process" in row:
        bits.append(f"in-process {row['in_process']:.2f} s")
    bits.append(str(depths(row["this_json"])))
    return "  ".join(bits)


def _report(rows, a) -> str:
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    head = "| record | true depth | estimate (this) | CPU s (this) |"
    sep = "|---|---|---|---|"
    if a.baseline:
        head += " CPU s (baseline) | ratio | same depths |"
        sep += "---|---|---|"
    if a.in_process:
        head += " CPU s in process |"
        sep += "---|"
    lines = [f"machine: `{uptime}`", "", head, sep]
    for r in rows:
        d = depths(r["this_json"])
        line = f"| {r['name']} | {r['depth']} | {d[0][0] if len(d) > 1 else '—'} | {r['this']:.2f} |"
        if a.baseline:
            line += f" {r['baseline']:.2f} | {r['this'] / r['baseline']:.2f} | {r['same']} |"
        if a.in_process:
            line += f" {r['in_process']:.2f} |"
        lines.append(line)
    med = statistics.median(r["this"] for r in rows)
    lines += ["", f"median CPU s per record (this): {med:.2f}"]
    if a.baseline:
        base = statistics.median(r["baseline"] for r in rows)
        lines.append(f"median CPU s per record (baseline): {base:.2f}; ratio of medians {med / base:.2f}")
    own = [r["this"] for r in rows if r["name"].startswith("srkn4")]
    if own:
        lines.append(f"median over the srkn4 records (this): {statistics.median(own):.2f}; median / that "
                     f"{med / statistics.median(own):.2f}")
    if a.in_process:
        lines.append(f"median in process: {statistics.median(r['in_process'] for r in rows):.2f}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
