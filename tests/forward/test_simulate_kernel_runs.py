"""How many chains a command-line simulation integrates: counted at the kernels' entry point.

These tests live with the forward package because they patch its private kernel module.
"""

import json

import pytest

from minefinder.cli import run
from tests.conftest import CLI_SCENE


@pytest.fixture
def scene_file(tmp_path):
    p = tmp_path / "scene.toml"
    p.write_text(CLI_SCENE)
    return p


@pytest.fixture
def kernel_calls(monkeypatch):
    """Count calls of the kernel's entry point (each call integrates a chain; -q runs one call per run)."""
    from minefinder.forward import _kernels as K

    calls = []
    real = K.advance

    def counting(*args):
        calls.append(args[0])
        return real(*args)

    monkeypatch.setattr(K, "advance", counting)
    return calls


def test_default_simulate_runs_the_kernel_once(scene_file, tmp_path, capsys, kernel_calls):
    """No pristine twin unless the echo is asked for; --json keeps its first_echo key (null)."""
    assert run(["simulate", str(scene_file), "--out", str(tmp_path / "s.csv"), "-q"]) == 0
    assert len(kernel_calls) == 1
    assert run(["simulate", str(scene_file), "--out", str(tmp_path / "s.csv"), "--json", "-q"]) == 0
    assert len(kernel_calls) == 2
    summary = json.loads(capsys.readouterr().out)
    assert "first_echo" in summary and summary["first_echo"] is None and summary["echo_searched"] is False
    assert summary["compile_seconds"] >= 0 and summary["warnings"] == []


def test_echo_runs_a_short_surface_twin_with_the_same_echo(scene_file, tmp_path, capsys, kernel_calls):
    from minefinder.echo import first_echo, predicted_bottom_onset
    from minefinder.forward import pristine_twin, simulate
    from minefinder.scene import Scene

    assert run(["simulate", str(scene_file), "--out", str(tmp_path / "s.csv"), "--json", "--echo", "-q"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert len(kernel_calls) == 2
    res = simulate(Scene.from_toml(scene_file))
    full_twin = pristine_twin(res)                   # every sensor, the whole record
    bottom = predicted_bottom_onset(res.model.round_trip_time())
    expected = first_echo(res.t, res.v, full_twin.v, bottom_onset=bottom)
    got = summary["first_echo"]
    assert got["onset_time"] == expected["onset_time"] and got["polarity"] == expected["polarity"]
    assert got["peak_velocity"] == pytest.approx(expected["peak_velocity"], rel=1e-9)
