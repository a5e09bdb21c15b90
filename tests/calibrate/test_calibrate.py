"""Tests of minefinder.calibrate and minefinder.sweep: specs, fits, backends, checkpoints and the CLI."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from minefinder.calibrate import sweep
from minefinder.calibrate import (CalibrationSpec, calibrate, fit_common_exponent, fit_power_law, local_slope,
                                  make_plan, parse_grid, parts_directory, run_point, run_pristine)
from minefinder.cli import run
from minefinder.cli.app import error_line
from minefinder.base.errors import CalibrationError
from minefinder.scene import Chain, Impurity, Scene
from minefinder.echo import echo_features
from minefinder.forward import simulate
from minefinder.tables import load_table, tables_equal

SMALL_SCENE = """
[chain]
grains = 200
"""


def small_spec(**kw) -> CalibrationSpec:
    base = dict(base_scene=Scene(chain=Chain(grains=200)), vi=(0.02, 0.1), depths=(20, 40, 80, 150),
                mass_ratios=(0.5, 3.0))
    base.update(kw)
    return CalibrationSpec(**base)


# -- grids and specs ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("text, integer, expected", [
    ("0.01,0.05,0.1", False, (0.01, 0.05, 0.1)),
    ("0.1, 0.01 ,0.05", False, (0.01, 0.05, 0.1)),
    ("50:200:50", True, (50, 100, 150, 200)),
    ("50:210:50", True, (50, 100, 150, 200)),
    ("10:1000:3g", True, (10, 100, 1000)),
    ([3, 1, 2, 2], True, (1, 2, 3)),
    (0.5, False, (0.5,)),
])
def test_parse_grid(text, integer, expected):
    assert parse_grid(text, "x", integer=integer) == pytest.approx(expected)


@pytest.mark.parametrize("text", ["", " ", "a,b", "1:2", "5:1:1", "1:5:0", "1:5:-1", "0:5:3g", [], "nan", [1.5]])
def test_parse_grid_errors(text):
    with pytest.raises(CalibrationError):
        parse_grid(text, "depths", integer=True)


@pytest.mark.parametrize("kw, match", [
    (dict(vi=()), "empty"),
    (dict(vi="0,0.1"), "vi must be > 0"),
    (dict(vi=(-0.1,)), "vi must be > 0"),
    (dict(depths=(50, 197)), "beyond the chain"),
    (dict(depths=(0, 50)), ">= 1"),
    (dict(mass_ratios=(1.0,)), "no impurity"),
    (dict(mass_ratios=(0.0,)), "> 0"),
    (dict(count=0), r"calibration.count \(impurity grains\) must be >= 1"),
    (dict(template_dt=0.003), "multiple of the sample"),
    (dict(method="rk4"), "method"),
    (dict(fit_depth_min=900, fit_depth_max=40), "depth range"),
])
def test_spec_validation(kw, match):
    with pytest.raises(CalibrationError, match=match):
        small_spec(**kw)


def test_spec_toml_round_trip_and_digest(tmp_path):
    spec = small_spec()
    again = CalibrationSpec.from_toml_string(spec.to_toml())
    assert again == spec and again.digest() == spec.digest()
    assert small_spec(vi=(0.02, 0.1001)).digest() != spec.digest()
    # file with a relative scene path, and flags overriding it
    (tmp_path / "base.toml").write_text(SMALL_SCENE)
    (tmp_path / "spec.toml").write_text('[calibration]\nscene = "base.toml"\nexponent = 3\nvi = "0.01:0.1:3g"\n'
                                        'depths = "20:100:40"\n')
    s = CalibrationSpec.from_toml(tmp_path / "spec.toml")
    assert s.base_scene.chain.grains == 200 and s.exponent == 3.0
    assert s.vi == pytest.approx((0.01, 0.1 ** 1.5, 0.1))
    assert s.depths == (20, 60, 100)
    s2 = CalibrationSpec.from_toml(tmp_path / "spec.toml", exponent=2.5, depths="30,60", impurity_mass="0.25,2")
    assert s2.exponent == 2.5 and s2.depths == (30, 60) and s2.mass_ratios == (0.25, 2.0)


@pytest.mark.parametrize("text, match", [
    ("[calibration]\nfoo = 1\n", "unknown key calibration.foo"),
    ("[other]\n", "unknown spec section"),
    ("[calibration]\ntemplate = { width = 1 }\n", "unknown key calibration.template.width"),
    ("[calibration\n", "not valid TOML"),
    ("[calibration]\nvi = [0.1, 'x']\n", "vi value must be a number"),
    ("[scene.chain]\ngrains = -5\n", "base scene"),
])
def test_spec_file_errors(text, match):
    with pytest.raises(CalibrationError, match=match):
        CalibrationSpec.from_toml_string(text)


def test_plan_shares_one_commensurate_step():
    spec = small_spec(mass_ratios=(0.25, 3.0))
    plan = make_plan(spec)
    ratio = spec.sample_interval / plan.dt
    assert abs(ratio - round(ratio)) < 1e-9 or abs(plan.dt / spec.sample_interval
                                                    - round(plan.dt / spec.sample_interval)) < 1e-9
    from minefinder.forward import resolve_solver

    for m in spec.mass_ratios:     # stable for every grid point
        sc = spec.base_scene.with_(impulse={"velocity": spec.vi[-1]},
                                   impurities=[Impurity(depth=spec.depths[-1], count=5, mass=m)],
                                   solver={"method": "srkn4", "dt": plan.dt})
        resolve_solver(sc)
    assert plan.pristine_duration > 2 * plan.travel_time[-1] + 3


# -- what one grid point computes ------------------------------------------------------------------------------
def test_point_features_match_a_direct_simulation():
    spec = small_spec()
    plan = make_plan(spec)
    p = run_pristine(spec, plan, 1)
    depth, imass = 80, 0
    probe_index = plan.probes.index(spec.probe(depth))
    r = run_point(spec, plan, 1, 2, imass, p["top"], p["probes"][probe_index], float(p["leading_peak"][depth - 1]),
                  float(p["bottom_echo_time"]))
    # the same echo by hand: impurity run minus its pristine twin with the same step
    scene = spec.base_scene.with_(impurities=[Impurity(depth=depth, count=5, mass=0.5)], impulse={"velocity": 0.1},
                                  solver={"method": "srkn4", "dt": plan.dt},
                                  sensor={"duration": plan.run_duration(spec, depth), "sample_interval": 0.002})
    res = simulate(scene)
    twin = simulate(scene.pristine())
    f = echo_features(res.t, res.v - twin.v, t_max=float(p["bottom_echo_time"]) - 0.1)
    assert r["onset_time"] == pytest.approx(f.onset_time, abs=1e-12)
    assert r["peak_velocity"] == pytest.approx(f.peak_velocity, rel=1e-9)
    assert r["peak_velocity"] < 0 and r["backscatter_ratio"] < 0     # light: first pushes the top grain down
    assert r["template"].dtype == np.float32 and r["template_valid"] == r["template"].size
    # the echo arrives about one linear round trip after the impulse
    assert r["onset_time"] == pytest.approx(2 * plan.travel_time[depth - 1], rel=0.05)


def test_backscatter_ratio_is_robust_to_the_probe_offset():
    """v_b/v(dᵢ) moves by < 2 % between 5 and 10 grains above the impurity (the documented definition)."""
    got = []
    for k in (5, 10):
        spec = small_spec(depths=(150,), vi=(0.1,), mass_ratios=(0.5,), backscatter_offset=k)
        plan = make_plan(spec)
        p = run_pristine(spec, plan, 0)
        r = run_point(spec, plan, 0, 0, 0, p["top"], p["probes"][0], float(p["leading_peak"][149]),
                      float(p["bottom_echo_time"]))
        got.append(r["backscatter_ratio"])
    assert got[0] == pytest.approx(got[1], rel=0.02)


# -- fits -----------------------------------------------------------------------------------------------------
def test_fit_power_law_recovers_exponent_and_covers_truth():
    d = np.geomspace(40, 900, 15)
    exact = fit_power_law(d, 0.7 * d ** -0.25)
    assert exact.exponent == pytest.approx(0.25, abs=1e-12) and exact.prefactor == pytest.approx(0.7)
    assert exact.exponent_ci[1] - exact.exponent_ci[0] < 1e-9
    rng = np.random.default_rng(7)
    covered = 0
    for _ in range(400):
        y = 0.7 * d ** -0.25 * np.exp(rng.normal(0, 0.05, d.size))
        f = fit_power_law(d, -y)                          # sign is ignored
        covered += f.exponent_ci[0] <= 0.25 <= f.exponent_ci[1]
    assert 0.92 <= covered / 400 <= 0.98                   # a 95 % interval
    with pytest.raises(CalibrationError):
        fit_power_law([1.0], [1.0])


def test_fit_common_exponent_and_local_slope():
    d = np.geomspace(40, 900, 12)
    R = np.array([0.5, 0.55, 0.6])
    ys = R[:, None] * d[None, :] ** -0.417
    f = fit_common_exponent(d, ys)
    assert f["exponent"] == pytest.approx(0.417, abs=1e-10)
    np.testing.assert_allclose(f["prefactors"], R, rtol=1e-10)
    mids, s = local_slope(d, d ** -0.3)
    np.testing.assert_allclose(s, 0.3)
    np.testing.assert_allclose(mids, np.sqrt(d[1:] * d[:-1]))


# -- sweeps: backends, checkpoints, resume -------------------------------------------------------------------
@pytest.fixture(scope="module")
def serial_table(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "t.npz"
    return calibrate(small_spec(), out, backend="serial", progress=False)


def test_serial_loky_threads_and_dask_give_identical_tables(serial_table, tmp_path):
    pytest.importorskip("dask.distributed")
    for backend in ("loky", "threads", "dask"):
        out = tmp_path / f"{backend}.npz"
        t = calibrate(small_spec(), out, backend=backend, n_jobs=2, progress=False)
        assert tables_equal(serial_table, t), backend
        assert tables_equal(serial_table, load_table(out)), backend
        assert not parts_directory(out).exists()         # checkpoints removed once the table is written


def test_checkpoints_are_reused_and_guarded(serial_table, tmp_path):
    out = tmp_path / "t.npz"
    spec = small_spec()
    calibrate(spec, out, backend="serial", progress=False, keep_parts=True)
    parts = parts_directory(out)
    assert len(list(parts.glob("*.npz"))) == spec.n_runs
    # without resume an existing parts directory is refused (it may hold hours of work); the CLI names --resume
    with pytest.raises(CalibrationError, match="resume") as info:
        calibrate(spec, out, backend="serial", progress=False)
    assert info.value.parameter == "resume" and error_line(info.value).startswith("--resume: ")
    # a damaged part is rerun, all others are reused
    victim = sorted(parts.glob("point-*.npz"))[3]
    victim.write_bytes(b"garbage")
    (parts / ".point-x.abc.tmp.npz").write_bytes(b"half-written")
    t = calibrate(spec, out, resume=True, backend="serial", progress=False)
    assert t.meta["build"]["runs_this_session"] == 1
    assert tables_equal(serial_table, t)
    # a parts directory without any finished run (killed during its first run) does not block a fresh start
    parts_directory(tmp_path / "e.npz").mkdir()
    (parts_directory(tmp_path / "e.npz") / "manifest.json").write_text("{}")
    calibrate(small_spec(vi=(0.1,), depths=(20,), mass_ratios=(0.5,)), tmp_path / "e.npz", backend="serial",
              progress=False)
    # parts of another spec are never mixed in
    calibrate(spec, out, backend="serial", progress=False, keep_parts=True)
    with pytest.raises(CalibrationError, match="different calibration spec") as info:
        calibrate(small_spec(vi=(0.03, 0.1)), out, resume=True, backend="serial", progress=False)
    assert error_line(info.value).startswith("--out: ")


def test_kill_minus_nine_then_resume_gives_the_same_table(tmp_path):
    """A real interruption: SIGKILL a `minefinder calibrate` child mid-sweep, then `--resume`."""
    (tmp_path / "base.toml").write_text(SMALL_SCENE)
    args = ["calibrate", "--scene", str(tmp_path / "base.toml"), "--vi", "0.02,0.05,0.1",
            "--depths", "20:180:8", "--impurity-mass", "0.5,2", "--backend", "serial", "--quiet"]
    n_runs = 3 + 3 * 21 * 2
    killed = tmp_path / "killed.npz"
    parts = parts_directory(killed)
    code = "import sys; from minefinder.cli import main; sys.argv = ['minefinder'] + sys.argv[1:]; main()"
    proc = subprocess.Popen([sys.executable, "-c", code, *args, "--out", str(killed)], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if parts.is_dir() and len(list(parts.glob("point-*.npz"))) >= 16:
                break
            time.sleep(0.01)
        assert proc.poll() is None, "the child finished before it could be killed: " + proc.stderr.read().decode()
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    assert not killed.exists()
    done = len([p for p in parts.glob("*.npz") if not p.name.startswith(".")])   # not a half-written temp file
    assert 15 <= done < n_runs
    assert run([*args, "--out", str(killed), "--resume"]) == 0
    resumed = load_table(killed)
    assert resumed.meta["build"]["runs_this_session"] == n_runs - done     # nothing finished was redone
    straight = tmp_path / "straight.npz"
    assert run([*args, "--out", str(straight)]) == 0
    assert tables_equal(resumed, load_table(straight))


# -- command line -----------------------------------------------------------------------------------------------
def test_cli_calibrate_small_spec(tmp_path, capsys):
    (tmp_path / "base.toml").write_text(SMALL_SCENE)
    out = tmp_path / "t.npz"
    rc = run(["calibrate", "--scene", str(tmp_path / "base.toml"), "--exponent", "3", "--vi", "0.05,0.1",
              "--depths", "30:150:40", "--impurity-mass", "0.5", "--impurity-count", "3", "--out", str(out),
              "--backend", "threads", "--n-jobs", "2", "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    summary = json.loads(cap.out)
    assert summary["exponent"] == 3.0 and summary["grids"]["count"] == 3
    assert summary["grids"]["depth"] == {"min": 30, "max": 150, "count": 4}
    assert "calibrating" in cap.err and "runs" in cap.err
    t = load_table(out)
    assert t.count == 3 and t.exponent == 3.0 and list(t.depth) == [30, 70, 110, 150]


def test_cli_text_summary(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text("[calibration]\nvi = [0.1]\ndepths = [20, 40, 60, 100]\n[scene.chain]\ngrains = 150\n")
    assert run(["calibrate", "--spec", str(spec), "--out", str(tmp_path / "t.npz"), "--backend", "serial",
                "--quiet"]) == 0
    cap = capsys.readouterr()
    assert "alpha+beta" in cap.out and cap.err == ""


@pytest.mark.parametrize("flags, match", [
    (["--vi", ""], "empty grid"),
    (["--vi", "0,0.1"], "vi must be > 0"),
    (["--vi", "-0.1"], "vi must be > 0"),
    (["--depths", "50:100:-5"], "step"),
    (["--depths", "50:300:50"], "beyond the chain"),
    (["--backend", "mpi"], "'mpi' is not one of 'serial', 'loky', 'threads', 'dask'"),
    (["--n-jobs", "0"], "n_jobs"),
    (["--scheduler", "tcp://127.0.0.1:9"], "--scheduler: a scheduler address needs backend='dask'"),
    (["--spec", "missing.toml"], "does not exist"),
    (["--scene", "missing.toml"], "base scene"),
    (["--impurity-mass", "1"], "no impurity"),
    (["--exponent", "1"], "exponent"),
])
def test_cli_bad_flags_exit_2_with_one_line(flags, match, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "base.toml").write_text(SMALL_SCENE)
    base = ["calibrate", "--out", str(tmp_path / "t.npz"), "--quiet"]
    if "--scene" not in flags:
        base += ["--scene", str(tmp_path / "base.toml")]
    assert run(base + flags) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err and match in err
    assert not (tmp_path / "t.npz").exists()


def test_cli_unreachable_scheduler(tmp_path, capsys, monkeypatch):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr(sweep, "SCHEDULER_TIMEOUT", 1.0)
    (tmp_path / "base.toml").write_text(SMALL_SCENE)
    rc = run(["calibrate", "--scene", str(tmp_path / "base.toml"), "--depths", "20,40", "--vi", "0.1",
              "--out", str(tmp_path / "t.npz"), "--backend", "dask", "--scheduler", "tcp://127.0.0.1:9", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("error: cannot reach dask scheduler") and "\n" not in err
    assert not parts_directory(tmp_path / "t.npz").exists()      # nothing left to block the next attempt


def test_cli_out_directory_missing(tmp_path, capsys):
    rc = run(["calibrate", "--out", str(tmp_path / "nope" / "t.npz"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "does not exist" in err and "--out: " in err
    rc = run(["calibrate", "--out", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("error: --out: ") and "is a directory" in err and "\n" not in err


# -- the checkpoint directory: locked by its run, every result stamped with its spec -----------------------------
def test_checkpoint_lock_refuses_a_second_sweep_naming_the_first(tmp_path):
    parts = tmp_path / "t.npz.parts"
    first = sweep.Checkpoint(parts, "a" * 64)
    try:
        for resume in (False, True):      # neither a fresh start nor a resume may join a live sweep
            with pytest.raises(CalibrationError) as exc:
                sweep.Checkpoint(parts, "b" * 64 if not resume else "a" * 64, resume=resume)
            msg = str(exc.value)
            assert f"pid {os.getpid()}" in msg and "running" in msg and "interrupted" not in msg
        assert parts.is_dir() and (parts / "manifest.json").is_file()      # the refusals removed nothing
    finally:
        first.release()


def test_checkpoint_lock_of_a_dead_process_is_taken_over(tmp_path):
    parts = tmp_path / "t.npz.parts"
    code = ("import sys, os; from minefinder.calibrate import sweep; c = sweep.Checkpoint(sys.argv[1], 'a' * 64); "
            "c.save('pristine-000', {'x': [1.0]}); os.kill(os.getpid(), 9)")
    subprocess.run([sys.executable, "-c", code, str(parts)], check=False)     # killed with the lock held
    assert (parts / "lock").is_file() and json.loads((parts / "lock").read_text())["pid"] != os.getpid()
    ck = sweep.Checkpoint(parts, "a" * 64, resume=True)
    try:
        assert ck.load("pristine-000")["x"].tolist() == [1.0]
    finally:
        ck.release()


def test_checkpoints_of_another_spec_are_never_loaded(tmp_path):
    parts = tmp_path / "t.npz.parts"
    ck = sweep.Checkpoint(parts, "a" * 64)
    ck.save("point-000-0000-000", {"x": [1.0]})
    ck.release()
    # a foreign result slipped in under this spec's manifest (two runs raced on one directory)
    foreign = sweep.Checkpoint(tmp_path / "other.parts", "b" * 64)
    foreign.save("point-000-0001-000", {"x": [2.0]})
    foreign.release()
    os.replace(foreign.path("point-000-0001-000"), parts / "point-000-0001-000.npz")
    ck = sweep.Checkpoint(parts, "a" * 64, resume=True)
    try:
        assert ck.load("point-000-0000-000")["x"].tolist() == [1.0]
        with pytest.raises(CalibrationError, match="another calibration spec"):
            ck.load("point-000-0001-000")
    finally:
        ck.release()
    with pytest.raises(CalibrationError, match="different calibration spec"):
        sweep.Checkpoint(parts, "b" * 64, resume=True)


def test_checkpoint_writes_in_batches_and_a_kill_loses_only_the_pending_ones(tmp_path):
    parts = tmp_path / "t.npz.parts"
    code = ("import sys, os; from minefinder.calibrate import sweep; sweep.FLUSH_SECONDS = 1e9; "
            "c = sweep.Checkpoint(sys.argv[1], 'a' * 64); "
            "[c.add(f'point-000-{i:04d}-000', {'x': [float(i)], 'n': i}) for i in range(sweep.FLUSH_RUNS + 3)]; "
            "assert len(list(c.directory.glob('point-*.npz'))) == sweep.FLUSH_RUNS; os.kill(os.getpid(), 9)")
    p = subprocess.run([sys.executable, "-c", code, str(parts)], check=False, capture_output=True, text=True)
    assert p.returncode == -signal.SIGKILL, p.stderr
    ck = sweep.Checkpoint(parts, "a" * 64, resume=True)
    try:   # the full batch is there, the 3 results after it are gone, and no temporary file is left
        assert ck.keys() == {f"point-000-{i:04d}-000" for i in range(sweep.FLUSH_RUNS)}
        assert not list(parts.glob(".*"))
        r = ck.load("point-000-0005-000")
        assert r["x"].tolist() == [5.0] and r["n"] == 5 and r["n"].dtype == np.int64
    finally:
        ck.release()


def test_checkpoint_flushes_when_due_and_on_release(tmp_path, monkeypatch):
    parts = tmp_path / "t.npz.parts"
    ck = sweep.Checkpoint(parts, "a" * 64)
    monkeypatch.setattr(sweep, "FLUSH_SECONDS", 1e9)
    ck.add("point-000-0000-000", {"x": np.arange(3)})
    assert ck.keys() == set()                                    # pending, not yet written
    monkeypatch.setattr(sweep, "FLUSH_SECONDS", 0.0)
    ck.add("point-000-0001-000", {"x": np.arange(4)})           # due: both written
    assert ck.keys() == {"point-000-0000-000", "point-000-0001-000"}
    monkeypatch.setattr(sweep, "FLUSH_SECONDS", 1e9)
    ck.add("point-000-0002-000", {"x": np.zeros((0, 5)), "s": "text", "f": 1.5, "b": True})
    ck.release()                                                 # an interrupted sweep keeps what finished
    ck = sweep.Checkpoint(parts, "a" * 64, resume=True)
    try:
        r = ck.load("point-000-0002-000")
        assert r["x"].shape == (0, 5) and r["s"] == "text" and r["f"] == 1.5 and r["b"]
        assert ck.load("point-000-0001-000")["x"].tolist() == [0, 1, 2, 3]
    finally:
        ck.release()


def test_checkpoint_damaged_byte_is_rerun_and_earlier_layout_is_read(tmp_path):
    parts = tmp_path / "t.npz.parts"
    ck = sweep.Checkpoint(parts, "a" * 64)
    try:
        ck.save("point-000-0000-000", {"x": np.arange(1000, 1010)})
        path = ck.path("point-000-0000-000")
        raw = bytearray(path.read_bytes())
        raw[raw.find(np.int64(1004).tobytes())] ^= 1             # one flipped bit in the data: the CRC fails
        path.write_bytes(bytes(raw))
        assert ck.load("point-000-0000-000") is None and not path.exists()
        # one member per entry, as earlier versions wrote it
        np.savez(ck.path("point-000-0001-000"), __digest__=np.array("a" * 64), x=np.arange(3), f=np.float64(2.5))
        r = ck.load("point-000-0001-000")
        assert r["x"].tolist() == [0, 1, 2] and r["f"] == 2.5
    finally:
        ck.release()


def test_interrupted_sweep_keeps_every_finished_run(serial_table, tmp_path, monkeypatch):
    from minefinder.calibrate import build

    out = tmp_path / "t.npz"
    spec = small_spec()
    calls = [0]
    real = build.run_point

    def interrupted(*args):
        calls[0] += 1
        if calls[0] > 5:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(sweep, "FLUSH_SECONDS", 1e9)            # nothing would be written before the end
    monkeypatch.setattr(build, "run_point", interrupted)
    with pytest.raises(KeyboardInterrupt):
        calibrate(spec, out, backend="serial", progress=False)
    assert len(list(parts_directory(out).glob("point-*.npz"))) == 5
    assert len(list(parts_directory(out).glob("pristine-*.npz"))) == len(spec.vi)
    monkeypatch.setattr(build, "run_point", real)
    t = calibrate(spec, out, resume=True, backend="serial", progress=False)
    assert t.meta["build"]["runs_this_session"] == spec.n_runs - 5 - len(spec.vi)
    assert tables_equal(serial_table, t)


@pytest.mark.parametrize("manifest,match", [(None, "no manifest.json"), ("{not json", "corrupt"),
                                            ("[1, 2]", "corrupt")])
def test_damaged_manifest_is_named_as_such(tmp_path, manifest, match):
    parts = tmp_path / "t.npz.parts"
    parts.mkdir()
    np.savez(parts / "pristine-000.npz", x=np.zeros(3))
    if manifest is not None:
        (parts / "manifest.json").write_text(manifest)
    with pytest.raises(CalibrationError, match=match):
        sweep.Checkpoint(parts, "a" * 64, resume=True)


def test_grids_above_the_limit_are_refused_before_they_are_built():
    import time as _time

    t0 = _time.perf_counter()
    for text in ("0.01:0.1:1000000000g", "1:1e12:1", "20:180:1e-9"):
        with pytest.raises(CalibrationError, match="limit"):
            parse_grid(text, "vi")
    assert _time.perf_counter() - t0 < 1.0
    for text in ("10.5", "20.5,40.5", "20:60:7.5"):      # depths are whole grains: never rounded silently
        with pytest.raises(CalibrationError, match="not an integer"):
            parse_grid(text, "depths", integer=True)
    assert parse_grid("20:950:5g", "depths", integer=True)[0] == 20     # the documented geometric rounding


@pytest.mark.parametrize("line,field", [('fit = { depth_min = "a" }', "calibration.fit.depth_min"),
                                        ('fit = { mass_ratio = "a" }', "calibration.fit.mass_ratio"),
                                        ('template = { dt = "a" }', "calibration.template.dt"),
                                        ("count = 10000000000000000000000000000000000000000", "calibration.count"),
                                        ("solver = { dt = 1e-300 }", "solver.dt"),
                                        ("template = { dt = 1e-300 }", "template"),
                                        ("mass_ratios = [1e308]", "mass"),
                                        ("vi = [5e-324]", "velocity")])
def test_spec_values_are_checked_with_their_names(line, field):
    text = f"[calibration]\ndepths = [20, 40]\n{line}\n[scene.chain]\ngrains = 100\n"
    with pytest.raises(CalibrationError, match=field.replace(".", r"\.")):
        CalibrationSpec.from_toml_string(text)


@pytest.mark.parametrize("text", ["calibration = [1, 2]\n", "scene = 5\n", "[calibration]\nscene = 5\n"])
def test_spec_of_the_wrong_shape_is_one_error(text):
    with pytest.raises(CalibrationError):
        CalibrationSpec.from_toml_string(text)
