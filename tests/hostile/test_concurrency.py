"""Concurrency, ``kill -9`` and ``--resume``: two ``calibrate`` runs on one ``--out``, a ``--resume`` of a live
run, and (``-m slow``) the race of two specs killed mid-sweep and resumed with each."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from tests.hostile.harness import run_cli, start_cli, suppress_gone
from tests.hostile.inputs import cal


CONC_SPEC = """\
[calibration]
vi = [0.02, 0.05, 0.1]
depths = "20:180:8"
mass_ratios = [{masses}]

[scene.chain]
grains = 200
"""


def _spec_file(d: Path, name: str, masses: str) -> Path:
    p = d / name
    p.write_text(CONC_SPEC.format(masses=masses))
    return p


def _points(parts: Path) -> int:
    try:
        return len([p for p in parts.iterdir() if p.suffix == ".npz" and not p.name.startswith(".")])
    except OSError:
        return 0


def _wait(proc, timeout):
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate()
        return None, err.decode("utf-8", "replace")
    return proc.returncode, err.decode("utf-8", "replace")


def _arrays(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        out = {k: z[k] for k in z.files if k not in ("meta", "fits")}
        meta = json.loads(str(z["meta"][()]))
    out["_grids"] = json.dumps(meta.get("grids"), sort_keys=True)
    return out


def _same_table(a: Path, b: Path) -> bool:
    x, y = _arrays(a), _arrays(b)
    return set(x) == set(y) and all(np.array_equal(x[k], y[k], equal_nan=True) if isinstance(x[k], np.ndarray)
                                    else x[k] == y[k] for k in x)


def test_concurrent_calibrate_same_out(tmp_path):
    """Two `calibrate` runs with different specs on one --out: never both exit 0; the second is refused
    naming the first run's process (a live run is "running", not "interrupted")."""
    a, b = _spec_file(tmp_path, "a.toml", "0.5, 2.0"), _spec_file(tmp_path, "b.toml", "0.5, 3.0")
    out = tmp_path / "t.npz"
    parts = tmp_path / "t.npz.parts"
    pa = start_cli(cal("--spec", a, "--out", out), tmp_path)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and pa.poll() is None and not parts.exists():
        time.sleep(0.005)
    pb = start_cli(cal("--spec", b, "--out", out), tmp_path)
    rb, eb = _wait(pb, 120)
    ra, ea = _wait(pa, 120)
    assert not (ra == 0 and rb == 0), "both runs exited 0 with different specs on one --out"
    assert ra == 0, f"the first run failed: rc={ra} {ea[-500:]}"
    assert rb == 2, f"the second run: rc={rb} {eb[-500:]}"
    lines = eb.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in eb, eb[-1000:]
    assert str(pa.pid) in lines[0], f"the refusal does not name the running process {pa.pid}: {lines[0]}"
    assert "interrupted" not in lines[0], f"a live run is called interrupted: {lines[0]}"
    with np.load(out) as z:
        assert json.loads(str(z["meta"][()]))["grids"]["mass_ratio"] == [0.5, 2.0]
    assert not parts.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_concurrent_resume_of_a_live_run_is_refused(tmp_path):
    """`--resume` of the same spec while the first run is still working must be refused, not join in."""
    # six mass ratios (378 points): the first run must outlive the second's start-up on a fast idle machine
    a = _spec_file(tmp_path, "a.toml", "0.3, 0.5, 0.7, 1.5, 2.0, 3.0")
    out = tmp_path / "t.npz"
    parts = tmp_path / "t.npz.parts"
    pa = start_cli(cal("--spec", a, "--out", out), tmp_path)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and pa.poll() is None and _points(parts) < 5:
        time.sleep(0.005)
    pb = start_cli(cal("--spec", a, "--out", out, "--resume"), tmp_path)
    rb, eb = _wait(pb, 120)
    ra, ea = _wait(pa, 120)
    assert ra == 0, f"the first run: rc={ra} {ea[-500:]}"
    assert rb == 2, f"a --resume of a live run was not refused: rc={rb} {eb[-500:]}"
    assert str(pa.pid) in eb, f"the refusal does not name the running process {pa.pid}: {eb.strip()}"


SLOW_SPEC = """\
[calibration]
vi = [0.1]
depths = [20, 40]
mass_ratios = [0.5]
solver = { method = "srkn4", dt = 2e-5 }

[scene.chain]
grains = 200
"""


@pytest.mark.slow
def test_kill9_then_resume_with_two_specs(tmp_path):
    """The race of the issue, then kill -9 and --resume with each spec.

    A (a slow spec: ~1.4 s per run) starts; B (another, fast spec) starts on the same --out while A has made its
    checkpoint directory but not yet finished its first run. Both are killed with SIGKILL mid-sweep. Then
    `--resume` with B and with A: each resume must either refuse (exit 2, one line) or produce exactly the table of
    an uninterrupted run of its own spec — never load the other spec's checkpoints."""
    a = tmp_path / "a.toml"
    a.write_text(SLOW_SPEC)
    b = _spec_file(tmp_path, "b.toml", "0.5, 2.0, 3.0, 4.0")
    out = tmp_path / "t.npz"
    parts = tmp_path / "t.npz.parts"
    for offset in (0.5, 0.2, 0.9):
        shutil.rmtree(parts, ignore_errors=True)
        if out.exists():
            out.unlink()
        t0 = time.monotonic()
        pa = start_cli(cal("--spec", a, "--out", out), tmp_path)
        time.sleep(offset)
        pb = start_cli(cal("--spec", b, "--out", out), tmp_path)
        while time.monotonic() - t0 < 60 and pa.poll() is None and pb.poll() is None and (
                time.monotonic() - t0 < 4.0 or _points(parts) < 3):
            time.sleep(0.005)
        both_alive = pa.poll() is None and pb.poll() is None
        for p in (pa, pb):
            with suppress_gone():
                os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
        if both_alive:                 # both were writing into one directory when they were killed
            break
    straight = {}
    for name, spec in (("a", a), ("b", b)):
        r = run_cli(cal("--spec", spec, "--out", tmp_path / f"straight-{name}.npz"), tmp_path, timeout=120)
        assert r.rc == 0, r.describe()
        straight[name] = tmp_path / f"straight-{name}.npz"
    outcomes = []
    for name, spec in (("b", b), ("a", a)):
        if out.exists():
            out.unlink()
        r = run_cli(cal("--spec", spec, "--out", out, "--resume"), tmp_path, timeout=120)
        if r.rc == 2:
            lines = r.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in r.stderr, r.describe()
            outcomes.append(f"{name}: refused ({lines[0]})")
            continue
        assert r.rc == 0, r.describe()
        assert _same_table(out, straight[name]), (
            f"--resume with spec {name} exited 0 but its table differs from an uninterrupted run of spec {name}: "
            f"checkpoints of the other spec were loaded ({outcomes})")
        outcomes.append(f"{name}: resumed, identical")
