"""``minefinder survey`` and ``minefinder plot survey``: one-line errors, a resumed survey after kill -9."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from minefinder.cli import run
from minefinder import survey

from .conftest import OPTIONS

ROOT = Path(__file__).resolve().parents[2]


def _garbage(tmp_path):
    bad = tmp_path / "garbage.csv"
    bad.write_text("not,a\nsignal,at all\n")
    pos = tmp_path / "positions.csv"
    pos.write_text("record,x,y\ngarbage.csv,0,0\n")
    return bad, pos


def test_cli_survey_writes_the_folder_and_plot_survey_redraws_it(tmp_path, capsys):
    bad, pos = _garbage(tmp_path)
    out = tmp_path / "survey"
    assert run(["survey", str(bad), "--positions", str(pos), "--out", str(out), "--backend", "serial", "-q",
                "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["failed"] == ["garbage.csv"] and summary["objects"] == []
    assert {p.name for p in out.iterdir()} >= {"results.csv", "results.jsonl", "objects.csv", "map.png",
                                               "survey.json"}
    assert run(["plot", "survey", str(out), "-o", str(tmp_path / "again.png")]) == 0
    assert (tmp_path / "again.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args, flag", [
    (["--positions", "{missing}"], "--positions"),
    (["--positions", "{pos}", "--vi", "-1"], "--vi"),
    (["--positions", "{pos}", "--backend", "serial", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
    (["--positions", "{pos}", "--manifest", "{pos}"], "--manifest"),
    (["--positions", "{pos}", "--threads-per-worker", "0"], "--threads-per-worker"),
])
def test_cli_bad_inputs_are_one_line(tmp_path, capsys, args, flag):
    bad, pos = _garbage(tmp_path)
    (tmp_path / "man.csv").write_text("record,depth\ngarbage.csv,3\n")
    fill = {"missing": str(tmp_path / "nope.csv"), "pos": str(pos)}
    args = [a.format(**fill) for a in args]
    if "--manifest" in args:
        args[args.index("--manifest") + 1] = str(tmp_path / "man.csv")
    code = run(["survey", str(bad), "--out", str(tmp_path / "out"), "-q", *args])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: ") and flag in lines[0], lines


def _finished(out):
    """The finished records' files (not a temporary file of one being written)."""
    folder = out / "records"
    return [p for p in folder.glob("*.json") if not p.name.startswith(".")] if folder.is_dir() else []


@pytest.mark.slow
def test_kill_9_mid_survey_then_a_rerun_redoes_only_the_unfinished_records(line3, tmp_path):
    paths, positions = line3
    out = tmp_path / "survey"
    cmd = [sys.executable, "-m", "minefinder", "survey", *map(str, paths), "--positions", str(positions), "--out",
           str(out), "--vi", "0.05", "--exponent", "2.5", "--medium", "table", "--backend", "serial", "-q"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300
        while not _finished(out):
            assert proc.poll() is None and time.monotonic() < deadline, "the survey ended before it was killed"
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    finished = {p.name: p.stat().st_mtime_ns for p in _finished(out)}
    assert 1 <= len(finished) < 3
    res = survey.run(paths, positions, out, estimate_options=OPTIONS, draw_map=False)
    assert res.fresh == 3 - len(finished) and res.missing == 0
    for name, mtime in finished.items():        # the finished records were not redone
        assert (out / "records" / name).stat().st_mtime_ns == mtime
    assert len({r["record"] for r in res.rows}) == 3


@pytest.mark.slow
def test_twelve_probes_over_two_objects_on_serial_loky_and_a_dask_cluster(line12, tmp_path):
    from dask.distributed import LocalCluster

    from .test_survey import _check_line, _estimates

    paths, positions = line12
    serial = survey.run(paths, positions, tmp_path / "serial", estimate_options=OPTIONS)
    _check_line(serial, range(12))
    assert len(serial.objects) == 2
    loky = survey.run(paths, positions, tmp_path / "loky", estimate_options=OPTIONS, backend="loky", n_jobs=2)
    assert _estimates(loky) == _estimates(serial)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        dask = survey.run(paths, positions, tmp_path / "dask", estimate_options=OPTIONS, backend="dask",
                          scheduler=cluster.scheduler_address)
    assert _estimates(dask) == _estimates(serial)
    assert dask.objects == loky.objects == serial.objects
    for name in ("results.csv", "objects.csv"):
        assert (tmp_path / "dask" / name).read_text() == (tmp_path / "serial" / name).read_text()
    # a changed option runs again only the record it changes
    again = survey.run(paths, positions, tmp_path / "serial", estimate_options=OPTIONS, draw_map=False,
                       manifest={"probe07.csv": {"noise": 1e-5}})
    assert again.fresh == 1 and again.records[0]["estimate"] == serial.records[0]["estimate"]


@pytest.mark.parametrize("args, flag", [
    (["--mass", "1"], "--mass:"),
    (["--mass", "0.5", "--depths", "299"], "--depths:"),
    (["--mass", "0.5", "--trials", "0"], "--trials:"),
])
def test_cli_pod_bad_inputs_name_their_flag(tmp_path, capsys, args, flag):
    scene = tmp_path / "medium.toml"
    scene.write_text("[chain]\ngrains = 300\n[impulse]\nvelocity = 0.05\n")
    base = ["pod", "--scene", str(scene), "--noise", "1e-3", "--depths", "150", "--trials", "1", "--out",
            str(tmp_path / "pod"), "-q"]
    code = run(base + args)
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: " + flag), lines
    assert not (tmp_path / "pod").exists()


def test_cli_a_record_given_twice_is_one_line_without_a_flag(tmp_path, capsys):
    bad, pos = _garbage(tmp_path)
    code = run(["survey", str(bad), str(bad), "--positions", str(pos), "--out", str(tmp_path / "o"), "-q"])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and lines == [lines[0]] and lines[0].startswith("error: record 'garbage.csv' is given twice")
