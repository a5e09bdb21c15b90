"""Never delete, replace or half-write what is not the tool's: checkpoint folders, outputs checked before any
work and written all or none, SIGTERM cleaned up like SIGINT, an SI echo run that writes nothing on error."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from minefinder.cli import run

TINY_SCENE = "[chain]\ngrains = 100\n"
#: A calibration of three short runs (one pristine, two impurity depths): a second or two.
TINY_GRID = ["--vi", "0.1", "--depths", "20,40", "--impurity-mass", "0.5", "--backend", "serial", "--quiet"]

SI_SCENE = """units = "si"
[chain]
grains = 200
material = "steel"
diameter = 0.001
gravity = 9.81
bottom = "wall"
[[impurity]]
depth = 80
count = 5
material = "ptfe"
[impulse]
velocity = 2e-4
[sensor]
grains = [1]
sample_interval = 4e-7
duration = "auto"
"""


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err, err
    return err


def _tree(folder: Path) -> dict:
    """Every entry under ``folder`` (links not followed) with its content, for "left as it was" checks."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        out[rel] = ("link", os.readlink(p)) if p.is_symlink() else ("dir",) if p.is_dir() else p.read_bytes()
    return out


def _user_folder(tmp_path: Path) -> Path:
    user = tmp_path / "thesis"
    (user / "figures").mkdir(parents=True)
    (user / "chapter1.tex").write_text("\\chapter{Granular chains}\n")
    (user / "figures" / "fig1.pdf").write_bytes(b"%PDF-1.4 fake")
    (user / "data.npz").write_bytes(b"PK not really")
    return user


def _calibrate(tmp_path: Path, *extra: str) -> int:
    (tmp_path / "base.toml").write_text(TINY_SCENE)
    return run(["calibrate", "--scene", str(tmp_path / "base.toml"), *TINY_GRID, "--out", str(tmp_path / "t.npz"),
                *extra])


# -- checkpoint folders: only this tool's are used, nothing else is followed or emptied ------------------------------
@pytest.mark.parametrize("resume", [False, True])
def test_parts_symlink_to_a_user_folder_is_refused_and_never_followed(tmp_path, capsys, resume):
    user = _user_folder(tmp_path)
    before = _tree(user)
    (tmp_path / "t.npz.parts").symlink_to(user, target_is_directory=True)
    assert _calibrate(tmp_path, *(["--resume"] if resume else [])) == 2
    err = _one_error_line(capsys)
    assert "t.npz.parts" in err and "symbolic link" in err and "--out" in err
    assert _tree(user) == before                       # no file removed, none added (not even a lock)
    assert (tmp_path / "t.npz.parts").is_symlink() and not (tmp_path / "t.npz").exists()


@pytest.mark.parametrize("resume", [False, True])
def test_existing_folder_that_is_no_checkpoint_folder_is_refused_not_emptied(tmp_path, capsys, resume):
    parts = _user_folder(tmp_path).rename(tmp_path / "t.npz.parts")
    before = _tree(parts)
    assert _calibrate(tmp_path, *(["--resume"] if resume else [])) == 2
    err = _one_error_line(capsys)
    assert "t.npz.parts" in err and "not a minefinder checkpoint folder" in err
    assert _tree(parts) == before
    assert not (tmp_path / "t.npz").exists()


@pytest.mark.parametrize("entries", [
    {"notes.txt": b"mine"},                                            # no manifest, one foreign file
    {},                                                                # an empty folder: no manifest
    {"manifest.json": b'{"name": "my web app", "icons": []}'},          # another tool's manifest
    {"manifest.json": b'{"format": "someone-else", "version": 1}'},
])
def test_folder_without_this_tools_manifest_is_refused_and_left_as_it_was(tmp_path, capsys, entries):
    parts = tmp_path / "t.npz.parts"
    parts.mkdir()
    for name, data in entries.items():
        (parts / name).write_bytes(data)
    before = _tree(parts)
    assert _calibrate(tmp_path) == 2
    err = _one_error_line(capsys)
    assert "t.npz.parts" in err and "not a minefinder checkpoint folder" in err
    assert _tree(parts) == before


def test_foreign_file_beside_this_tools_manifest_is_refused(tmp_path, capsys):
    from minefinder.calibrate import sweep

    parts = tmp_path / "t.npz.parts"
    sweep.Checkpoint(parts, "a" * 64).release()          # a genuine (empty) checkpoint folder
    (parts / "keep-me.txt").write_text("the user's")
    before = _tree(parts)
    assert _calibrate(tmp_path) == 2
    err = _one_error_line(capsys)
    assert "keep-me.txt" in err and "not a minefinder checkpoint folder" in err
    assert _tree(parts) == before


# -- every output checked before any work; several outputs written all or none ---------------------------------------
def _forbid(monkeypatch, module, name):
    def called(*args, **kwargs):
        raise AssertionError(f"{name} ran although an output was refused")
    monkeypatch.setattr(module, name, called)


def test_bench_refuses_a_bad_output_before_running_the_study(tmp_path, capsys, monkeypatch):
    import minefinder.bench as bench

    _forbid(monkeypatch, bench, "run_accuracy_cost")
    out = tmp_path / "results"
    out.mkdir()
    (tmp_path / "elsewhere.md").write_text("not the bench's")
    (out / "README.md").symlink_to(tmp_path / "elsewhere.md")
    assert run(["bench", "accuracy-cost", "--tiny", "--out", str(out), "--quiet"]) == 2
    err = _one_error_line(capsys)
    assert "README.md" in err and "symbolic link" in err
    assert sorted(p.name for p in out.iterdir()) == ["README.md"]


def test_bench_writes_its_three_files_all_or_none(tmp_path, capsys, monkeypatch):
    import minefinder.bench as bench
    import minefinder.bench.report as report

    def write_csv(rows, path):
        Path(path).write_text("a,b\n1,2\n")

    def write_figure(summary, path):
        Path(path).write_bytes(b"\x89PNG fake")

    def write_readme(summary, path, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(bench, "run_accuracy_cost", lambda profile, log=None: {"rows": []})
    for module in (bench, report):
        monkeypatch.setattr(module, "write_csv", write_csv)
        monkeypatch.setattr(module, "write_figure", write_figure)
        monkeypatch.setattr(module, "write_readme", write_readme)
    out = tmp_path / "results"
    assert run(["bench", "accuracy-cost", "--tiny", "--out", str(out), "--quiet"]) == 2
    assert "No space left" in _one_error_line(capsys)
    assert list(out.iterdir()) == []                     # neither the CSV nor the figure, no temporary file


def test_demo_refuses_a_bad_output_before_simulating(tmp_path, capsys, monkeypatch):
    import minefinder.forward as forward

    _forbid(monkeypatch, forward, "simulate")
    out = tmp_path / "demo"
    out.mkdir()
    (out / "estimate.png").mkdir()                      # a folder where the picture would go
    assert run(["demo", "--out", str(out), "--seed", "3"]) == 2
    err = _one_error_line(capsys)
    assert "estimate.png" in err and "--out" in err
    assert sorted(p.name for p in out.iterdir()) == ["estimate.png"]     # no signal.csv written first


def test_estimate_refuses_a_plot_onto_its_input(tmp_path, capsys):
    from minefinder.io import write_signal

    record = tmp_path / "record.csv"
    write_signal(record, [0.0, 0.1, 0.2, 0.3], [-0.1, 0.0, 0.01, 0.0])
    before = record.read_bytes()
    assert run(["estimate", str(record), "--plot", str(record)]) == 2
    err = _one_error_line(capsys)
    assert "--plot" in err and "same file" in err
    assert record.read_bytes() == before


# -- simulate: SIGTERM like SIGINT, the SI echo run, nothing written when a later part fails --------------------------
#: Twenty sensor columns of 200 001 samples: the CSV takes a few seconds to write, the run a fraction of one.
LONG_WRITE_SCENE = """[chain]
grains = 100
[sensor]
grains = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
sample_interval = 0.002
duration = 400.0
"""


def test_sigterm_while_simulate_writes_leaves_no_temporary_file(tmp_path):
    scene = tmp_path / "long.toml"
    scene.write_text(LONG_WRITE_SCENE)
    out = tmp_path / "s.csv"
    code = "import sys; from minefinder.cli import main; sys.argv = ['minefinder'] + sys.argv[1:]; main()"
    proc = subprocess.Popen([sys.executable, "-c", code, "simulate", str(scene), "-o", str(out), "-q"],
                            cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and not list(tmp_path.glob(".s.*tmp*")):
            time.sleep(0.005)
        assert proc.poll() is None, "finished before its output was being written: " + proc.stderr.read().decode()
        proc.send_signal(signal.SIGTERM)                 # mid-write: the temporary file exists now
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.returncode == 130, err                  # as ^C: exit code 130
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.toml"]     # no temporary file, no output


def test_si_echo_run_finds_the_echo_in_seconds(tmp_path, capsys):
    """The search window's guard is in program time units: in an SI run it used to be subtracted from seconds,
    making the twin's duration negative after the signal had been written."""
    from minefinder.physics.units import PROGRAM
    from minefinder.scene import Scene

    (tmp_path / "si.toml").write_text(SI_SCENE)
    program = Scene.from_toml(tmp_path / "si.toml").converted("program")
    (tmp_path / "program.toml").write_text(program.to_toml())
    echoes = {}
    for name in ("si", "program"):
        rc = run(["simulate", str(tmp_path / f"{name}.toml"), "-o", str(tmp_path / f"{name}.csv"), "--echo",
                  "--json", "-q"])
        cap = capsys.readouterr()
        assert rc == 0, cap.err
        echoes[name] = json.loads(cap.out)["first_echo"]
    si, prog = echoes["si"], echoes["program"]
    assert si is not None and si["polarity"] == prog["polarity"] == -1
    per_second = PROGRAM.from_si(1.0, "time")
    # the same physical run: the same onset within two samples, the same peak time within one
    assert abs(si["onset_time"] * per_second - prog["onset_time"]) <= 2 * program.sensor.sample_interval
    assert si["peak_time"] * per_second == pytest.approx(prog["peak_time"], abs=program.sensor.sample_interval)


def test_shipped_si_example_echo_run_succeeds(tmp_path, capsys):
    example = Path(__file__).resolve().parents[2] / "examples" / "steel_ptfe.toml"
    rc = run(["simulate", str(example), "-o", str(tmp_path / "s.csv"), "--echo", "--json", "-q"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    found = json.loads(cap.out)["first_echo"]
    assert found is not None and found["polarity"] == -1 and 0 < found["onset_time"] < 0.004


def test_simulate_writes_nothing_when_the_echo_search_fails(tmp_path, capsys, monkeypatch):
    import minefinder.echo.features as features
    from minefinder.base.errors import SignalError

    from tests.conftest import CLI_SCENE

    def broken(*args, **kwargs):
        raise SignalError("the echo search failed")

    monkeypatch.setattr(features, "first_echo", broken)
    (tmp_path / "scene.toml").write_text(CLI_SCENE)
    out, snap = tmp_path / "s.csv", tmp_path / "snap.npz"
    rc = run(["simulate", str(tmp_path / "scene.toml"), "-o", str(out), "--snapshots", str(snap), "--echo", "-q"])
    assert rc == 2 and "echo search failed" in _one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_atomic_paths_replaces_all_outputs_or_none(tmp_path):
    from minefinder.base.atomic import atomic_paths

    a, b = tmp_path / "a.csv", tmp_path / "b.png"
    a.write_text("old a")
    with pytest.raises(OSError) as info:
        with atomic_paths(a, None, b) as (ta, none, tb):
            assert none is None
            ta.write_text("new a")
            raise OSError(errno.ENOSPC, "No space left on device", str(b))
    assert info.value.filename == str(b)               # the block's own error, not renamed after another output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"] and a.read_text() == "old a"
    with atomic_paths(a, b) as (ta, tb):
        ta.write_text("new a")
        tb.write_bytes(b"png")
    assert a.read_text() == "new a" and b.read_bytes() == b"png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.png"]
