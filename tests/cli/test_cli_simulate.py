"""The simulate and demo commands, the import-time and numba-cache guarantees."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from minefinder.cli import run
from minefinder.io import read_signal

from tests.conftest import CLI_SCENE

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"



@pytest.fixture
def scene_file(tmp_path):
    p = tmp_path / "scene.toml"
    p.write_text(CLI_SCENE)
    return p


def test_simulate_writes_csv_and_json(scene_file, tmp_path, capsys):
    out = tmp_path / "signal.csv"
    snap = tmp_path / "snap.npz"
    rc = run(["simulate", str(scene_file), "--out", str(out), "--json", "--echo", "--snapshots", str(snap), "-q"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("grain_steps", "wall_time", "method", "dt", "first_echo"):
        assert key in summary
    assert summary["first_echo"]["polarity"] == -1
    sig = read_signal(out)
    assert sig.t[0] == 0.0 and sig.v[0] == -0.05
    assert list(sig.extra) == ["v60"]
    assert np.allclose(np.diff(sig.t), 0.002)
    lines = out.read_text().splitlines()
    assert [x for x in lines if not x.startswith("#")][0] == "t,v,v60"
    with np.load(snap, allow_pickle=False) as z:
        assert z["u"].shape == z["v"].shape and z["u"].shape[1] == 300


def test_simulate_shipped_example(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert run(["simulate", str(EXAMPLES / "paper_scene.toml"), "--out", str(out), "--json", "--echo", "-q"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert 13.5 < summary["first_echo"]["onset_time"] < 14.5


@pytest.mark.parametrize("args,needle", [
    (["simulate", "missing.toml", "--out", "x.csv"], "does not exist"),
    (["simulate", "{scene}", "--out", "/nonexistent-dir/x.csv"], "x.csv"),
    (["simulate", "{scene}"], "--out"),
    (["simulate", "{scene}", "--out", "x.csv", "--bogus"], "--bogus"),
    (["simulate", "{bad}", "--out", "x.csv"], "chain.mass"),
])
def test_simulate_errors_are_one_line_exit_2(args, needle, scene_file, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text("[chain]\nmass = -1.0\n")
    args = [a.format(scene=scene_file, bad=bad) for a in args]
    assert run(args) == 2
    errout = capsys.readouterr().err.strip()
    assert errout.startswith("error:") and "\n" not in errout and needle in errout
    assert not (tmp_path / "x.csv").exists()


def test_demo_end_to_end(tmp_path, capsys):
    assert run(["demo", "--seed", "3", "--out", str(tmp_path / "d"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    est = summary["estimate"]
    assert est["detected"] and est["reflector"] == "light"
    assert abs(est["depth"] - summary["depth_true"]) < 1.0
    assert (tmp_path / "d" / "signal.csv").exists()
    assert (tmp_path / "d" / "estimate.png").stat().st_size > 10_000


def test_import_compiles_nothing():
    """`import minefinder`, the CLI's module and the forward model's Python layer load neither numba nor the
    kernels."""
    code = ("import sys, minefinder, minefinder.cli, minefinder.forward, minefinder.simulate, minefinder.io.signal; "
            "print('numba' in sys.modules, 'minefinder.forward._kernels' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


@pytest.mark.slow   # 11 s idle: two fresh processes, one compiling into an empty cache
def test_second_cli_call_reuses_numba_cache(scene_file, tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    cmd = [sys.executable, "-m", "minefinder", "simulate", str(scene_file), "--out", str(tmp_path / "a.csv"),
           "-q"]
    first = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
    assert "compiling kernels (once" in first.stderr        # a cold cache is announced
    index = sorted((tmp_path / "cache").rglob("*.nbi"))
    assert index, "numba wrote no cache"
    stamp = {p: p.stat().st_mtime_ns for p in index}
    second = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
    assert "compiling" not in second.stderr
    assert sorted((tmp_path / "cache").rglob("*.nbi")) == index
    assert all(p.stat().st_mtime_ns == stamp[p] for p in index)   # nothing recompiled


def test_simulate_builds_its_chain_model_once_and_caches_its_stiffness(scene_file, monkeypatch):
    """The run's budget builds the model, the run reuses it; the dynamic stiffness is computed once, read-only."""
    from minefinder.physics import equilibrium as eq
    from minefinder.forward import model as M
    from minefinder.forward import simulate
    from minefinder.scene import Scene

    scene = Scene.from_toml(scene_file)
    built, real = [], M.ChainModel.from_scene.__func__

    def counting(cls, sc):
        built.append(sc)
        return real(cls, sc)

    monkeypatch.setattr(M.ChainModel, "from_scene", classmethod(counting))
    res = simulate(scene)
    assert len(built) == 1
    k = res.model.dynamic_stiffness()
    assert k is res.model.dynamic_stiffness() and not k.flags.writeable
    m = res.model
    f_imp = eq.impulse_force(m.impulse_velocity, m.grain_mass, float(m.contact_coefficients.max()), m.exponent)
    assert np.array_equal(k, eq.contact_stiffness(m.loads + f_imp, m.exponent * m.contact_coefficients, m.p))
    assert m.max_frequency() == eq.max_frequency(k, m.masses, bottom_wall=True)


def test_cold_kernel_cache_is_announced(scene_file, tmp_path, capsys, monkeypatch):
    import minefinder.forward as F

    monkeypatch.setattr(F, "kernels_ready", lambda: False)
    assert run(["simulate", str(scene_file), "--out", str(tmp_path / "s.csv"), "-q"]) == 0
    err = capsys.readouterr().err
    assert "compiling kernels (once, about 10 s)" in err and "compiling the kernels" in err


def test_commands_that_do_not_simulate_load_no_numba():
    """`--help`, `units` and building a chain model never import numba (it costs about a second of start-up)."""
    code = ("import sys; from minefinder.cli import run; from minefinder.scene import paper_scene; "
            "from minefinder.forward import ChainModel, resolve_solver; "
            f"rc = run(['units', {str(EXAMPLES / 'paper_scene.toml')!r}]); "
            "sc = paper_scene(depth=500); resolve_solver(sc, ChainModel.from_scene(sc)); "
            "print('NUMBA', 'numba' in sys.modules, rc, file=sys.stderr)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "NUMBA False 0" in p.stderr, p.stderr[-2000:]
    p = subprocess.run([sys.executable, "-X", "importtime", "-m", "minefinder", "--help"], capture_output=True,
                       text=True)
    assert p.returncode == 0 and "numba" not in p.stderr
