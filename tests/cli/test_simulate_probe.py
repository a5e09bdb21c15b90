"""``minefinder simulate`` with a striker and an instrument: the shipped bench example runs, the striker's
column is written, and the scene saved beside the record keeps the new keys."""

from pathlib import Path

import numpy as np

from minefinder.cli import run
from minefinder.io import read_signal
from minefinder.io.snapshots import read_snapshots
from minefinder.scene import Scene

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

SCENE = """
[chain]
grains = 80

[impulse]
striker_mass = 2.0
striker_speed = 0.1

[sensor]
grains = [1, 40]
duration = 1.0
response = {kind = "butterworth", order = 2, cutoff = 30.0}
delay = 0.004
gain = 2.0
record_striker = true
"""


def test_simulate_writes_the_striker_and_saves_the_keys(tmp_path, capsys):
    scene_file = tmp_path / "bench.toml"
    scene_file.write_text(SCENE)
    out, snap = tmp_path / "x.npz", tmp_path / "snap.npz"
    assert run(["simulate", str(scene_file), "-o", str(out), "--snapshots", str(snap), "-q"]) == 0
    sig = read_signal(out)
    assert list(sig.extra) == ["v40", "striker"]
    assert sig.extra["striker"][0] == -0.1 and np.all(sig.v[:2] == 0.0)     # the delay: grain 1 reads 0 first
    saved = read_snapshots(snap)["scene"]
    assert saved == Scene.from_toml(scene_file)
    assert saved.sensor.response.cutoff == 30.0 and saved.impulse.striker_mass == 2.0
    assert saved.sensor.delay == 0.004 and saved.sensor.gain == 2.0 and saved.sensor.record_striker


def test_a_non_velocity_record_is_not_converted(tmp_path, capsys):
    scene_file = tmp_path / "acc.toml"
    scene_file.write_text('[chain]\ngrains = 40\n[sensor]\nduration = 0.2\nquantity = "acceleration"\n')
    assert run(["simulate", str(scene_file), "-o", str(tmp_path / "a.csv"), "--units", "si", "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "sensor.quantity" in err[0]
    assert not (tmp_path / "a.csv").exists()


def test_shipped_bench_example_runs(tmp_path, capsys):
    out = tmp_path / "bench.csv"
    assert run(["simulate", str(EXAMPLES / "bench_striker.toml"), "-o", str(out), "-q"]) == 0
    sig = read_signal(out)
    assert "striker" in sig.extra and sig.v[0] == 0.0 and sig.v.min() < -0.05
