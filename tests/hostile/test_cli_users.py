"""What a new user and a hostile one hit on the command line: short records, early echoes, "-" as an output,
a negative seed, matplotlib's folder messages. Each case answers or ends in one line ``error: …`` (exit 2)."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from minefinder.base.errors import EstimateError
from minefinder.cli import run
from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.inversion.multiecho import multiple_times
from minefinder.scene import Impurity, paper_scene

ROOT = Path(__file__).resolve().parents[2]


def _one_error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


@pytest.fixture(scope="module")
def head_record():
    """The first time unit of the paper's chain (vᵢ = 0.1), sampled every 0.002 and every 0.0001."""
    coarse = simulate(paper_scene(depth=None, velocity=0.1).with_(sensor={"duration": 1.0}))
    fine = simulate(paper_scene(depth=None, velocity=0.1).with_(sensor={"duration": 0.01,
                                                                          "sample_interval": 1e-4}))
    return {0.002: (coarse.t, coarse.v), 1e-4: (fine.t, fine.v)}


@pytest.mark.parametrize("samples,step", [(16, 0.002), (100, 0.002), (500, 0.002), (16, 1e-4)])
def test_a_short_record_is_answered_in_the_fitted_medium(head_record, samples, step):
    # 16–500 samples end before the shallowest calibrated echo: nothing can be found, and the estimate says
    # so (the clutter's one-time-unit window was longer than the record: a broadcasting error)
    t, v = head_record[step]
    try:
        est = estimate((t[:samples], v[:samples]), 0.1, medium="fit")
    except EstimateError as exc:      # a refusal must give its reason
        assert "record" in str(exc)
        return
    assert not est.detected and not est.echoes
    assert est.warnings
    assert "clutter_floor" not in est.warning_codes      # no detection floor claimed (it had read "inf·vi")


def test_multiples_of_an_echo_arriving_within_the_first_fifth_time_unit():
    # the second multiple's window 2T ± (0.4 + 0.1 T) starts before t = 0 for T < 0.21
    fine, T = 0.002, 0.083
    t = np.arange(0, 3.0, fine)
    e = sum(a * np.exp(-((t - k * T) / 0.01) ** 2) for k, a in ((1, 1.0), (2, 0.5), (3, 0.25), (4, 0.1)))
    times = multiple_times(e, fine, T, float(t[-1]))
    assert times and all(x > 1.4 * T for x in times)
    assert abs(times[0] - 2 * T) < 0.01


@pytest.mark.slow
def test_a_heavy_grain_at_depth_two_in_a_given_medium():
    # estimate((t, v), vi, medium=Scene) ended in "attempt to get argmax of an empty sequence"
    sc = paper_scene(depth=None).with_(impurities=[Impurity(depth=2, count=1, mass=2.0)])
    est = estimate(simulate(sc), 0.1, medium=paper_scene())
    assert est.detected and est.depth_interval[0] - 1 <= 2 <= est.depth_interval[1] + 1, est.summary()
    assert "1 grains" not in est.summary()


def test_a_medium_in_si_units_is_refused_before_any_work(head_record):
    # its seconds were taken for program time units: a minute or more, then "no medium reproduces ..."
    t, v = head_record[0.002]
    with pytest.raises(EstimateError, match="program units") as info:
        estimate((t, v), 0.1, medium=paper_scene(depth=None).converted("si"))
    assert info.value.parameter == "medium"


def test_demo_refuses_a_negative_seed(capsys):
    assert run(["demo", "--seed", "-1", "--out", "unused"]) == 2
    assert "--seed" in _one_error_line(capsys)


@pytest.mark.parametrize("args", [
    ["simulate", str(ROOT / "examples" / "paper_scene.toml"), "-o", "-"],
    ["simulate", str(ROOT / "examples" / "paper_scene.toml"), "-o", "x.csv", "--snapshots", "-"],
    ["calibrate", "-o", "-"],
    ["bench", "accuracy-cost", "-o", "-"],
    ["demo", "--out", "-"],
    ["estimate", "record.csv", "--plot", "-"],
    ["plot", "signal", "record.csv", "-o", "-"],
], ids=["simulate", "snapshots", "calibrate", "bench", "demo", "estimate-plot", "plot"])
def test_dash_as_an_output_is_refused(args, tmp_path, monkeypatch, capsys):
    # "-" is no file name: before, a file or folder named "-" was written in the working directory
    monkeypatch.chdir(tmp_path)
    (tmp_path / "record.csv").write_text("t,v\n0,-0.1\n0.002,-0.09\n")
    assert run(args) == 2
    assert "'-'" in _one_error_line(capsys)
    assert not (tmp_path / "-").exists()


def _plot_stderr(tmp_path, mplconfigdir):
    record = tmp_path / "record.csv"
    t = np.arange(200) * 0.002
    np.savetxt(record, np.c_[t, -0.1 * np.exp(-t)], delimiter=",", header="t,v", comments="")
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLCONFIGDIR=str(mplconfigdir))
    out = tmp_path / f"figure-{Path(mplconfigdir).name}.png"
    proc = subprocess.run([sys.executable, "-m", "minefinder", "plot", "signal", str(record), "-o", str(out)],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return [line.replace(str(out), "OUT") for line in proc.stderr.splitlines()]


def test_an_unusable_matplotlib_folder_adds_no_stderr_lines(tmp_path):
    # matplotlib says in two lines that it made a temporary folder instead
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    usable = tmp_path / "mpl"
    usable.mkdir()
    assert _plot_stderr(tmp_path, blocker / "matplotlib") == _plot_stderr(tmp_path, usable)
