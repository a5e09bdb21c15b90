"""``--n-jobs`` is bounded by the machine's usable cores (unless a dask scheduler is named), and says so."""

from __future__ import annotations

import os

import pytest

from minefinder.calibrate import CalibrationSpec, calibrate, sweep
from minefinder.cli import run
from minefinder.scene import Chain, Scene
from minefinder.tables import load_table

TINY_GRID = ["--vi", "0.1", "--depths", "20,40", "--impurity-mass", "0.5"]


@pytest.fixture
def two_cores(monkeypatch):
    """This process may run on two cores, whatever the test machine has."""
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 2)


@pytest.fixture
def workers_started(monkeypatch):
    """The n_jobs every joblib pool of the sweep is configured with."""
    import joblib

    seen, real = [], joblib.parallel_config

    def recording(*args, **kwargs):
        seen.append(kwargs.get("n_jobs"))
        return real(*args, **kwargs)

    monkeypatch.setattr(joblib, "parallel_config", recording)
    return seen


def test_cli_n_jobs_above_the_cores_is_capped_with_a_note(tmp_path, capsys, two_cores, workers_started):
    (tmp_path / "base.toml").write_text("[chain]\ngrains = 100\n")
    out = tmp_path / "t.npz"
    rc = run(["calibrate", "--scene", str(tmp_path / "base.toml"), *TINY_GRID, "--backend", "threads",
              "--n-jobs", "64", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 0, err
    notes = [line for line in err.splitlines() if line.startswith("note: ")]
    assert len(notes) == 1 and "--n-jobs 64" in notes[0] and "2 usable cores" in notes[0]   # said under --quiet
    assert workers_started and max(workers_started) == 2          # two workers, not 64
    build = load_table(out).meta["build"]
    assert build["n_jobs"] == 2 and build["n_jobs_requested"] == 64 and "64" in build["n_jobs_note"]


def test_library_n_jobs_is_capped_and_the_result_says_so(tmp_path, two_cores, workers_started):
    spec = CalibrationSpec(base_scene=Scene(chain=Chain(grains=100)), vi=(0.1,), depths=(20, 40), mass_ratios=(0.5,))
    table = calibrate(spec, tmp_path / "t.npz", backend="threads", n_jobs=64, progress=False)
    assert max(workers_started) == 2
    build = table.meta["build"]
    assert build["n_jobs"] == 2 and build["n_jobs_requested"] == 64
    assert "2 usable cores" in build["n_jobs_note"] and "--" not in build["n_jobs_note"]   # no flag named


def test_n_jobs_within_the_cores_is_used_as_given_without_a_note(two_cores):
    assert sweep.effective_jobs(2) == 2 and sweep.effective_jobs(1) == 1 and sweep.effective_jobs(-1) == 2
    assert sweep.jobs_note(2) is None and sweep.jobs_note(-1) is None


def test_a_named_dask_scheduler_is_not_capped(two_cores):
    # a cluster's workers are other machines' cores: its request is the cluster's to bound
    assert sweep.effective_jobs(64, "dask", "tcp://cluster:8786") == 64
    assert sweep.jobs_note(64, "dask", "tcp://cluster:8786") is None
    # dask without a scheduler is a local cluster of this machine's threads: capped
    assert sweep.effective_jobs(64, "dask", None) == 2 and sweep.jobs_note(64, "dask") is not None
