"""Records whose source is a striker or whose instrument delays, filters or differentiates the motion.

Without the bench such a record is refused with the reason (it starts at rest and moves later) and a code;
with the bench (a scene) the record model simulates it and the objects are read as from a kick's record.
"""

import json
from dataclasses import replace

import numpy as np
import pytest

from minefinder.base.errors import EstimateError
from minefinder.cli import run
from minefinder.forward import simulate
from minefinder.inversion import Estimate, estimate, estimate_record
from minefinder.inversion.simmodel import RecordModel
from minefinder.inversion.source import LATE_START, LateStartError, first_motion, probe_medium
from minefinder.io import write_signal
from minefinder.scene import Impulse, Impurity, SensorResponse, paper_scene

VI = 0.05


def _bench(duration=3.0, **impulse):
    base = paper_scene(depth=None, velocity=VI).with_(sensor={"duration": duration})
    return replace(base, impulse=Impulse(**impulse)) if impulse else base


def _striker(mass, duration=3.0):
    return _bench(duration, striker_mass=mass, striker_speed=VI)


def _record(scene, objects=()):
    return simulate(scene.with_(impurities=[Impurity(depth=d, count=5, mass=m) for d, m in objects]))


def _assert_found(est, objects):
    assert len(est.echoes) == len(objects), est.summary()
    for e, (d, _) in zip(est.echoes, sorted(objects)):
        assert abs(e.depth - d) <= 1.0 and e.depth_interval[0] <= d <= e.depth_interval[1], est.summary()


# -- refused without the bench ------------------------------------------------------------------------------
def test_a_striker_record_read_as_a_kick_is_refused_naming_its_first_motion():
    r = _record(_striker(2.0, duration=1.5))
    with pytest.raises(LateStartError) as info:
        estimate((r.t, r.v), source="kick")
    err = info.value
    assert err.code == LATE_START and err.parameter == "signal"
    assert 0.0 < err.first_motion < 0.1
    assert f"t = {err.first_motion:.3g}" in str(err) and "starts at rest" in str(err)


def test_a_delayed_sensor_record_is_refused_with_the_delay_as_its_first_motion():
    r = _record(_bench(1.5).with_(sensor={"delay": 0.3}))
    at_rest, t_first = first_motion(r.t, r.v)
    assert at_rest and abs(t_first - 0.3) <= r.t[1]
    for medium in ("table", "fit"):
        with pytest.raises(LateStartError) as info:
            estimate((r.t, r.v), medium=medium)
        assert abs(info.value.first_motion - 0.3) <= r.t[1]
    with pytest.raises(LateStartError):                 # a given vi does not make it a kick's record
        estimate((r.t, r.v), VI)


@pytest.mark.parametrize("vi", [0.03, 0.1])
def test_an_acceleration_record_without_its_scene_is_refused_with_the_reason(vi):
    # no striker explains it either: the fit's trials beyond the solver's stability, or an unconstrained mass,
    # must not surface as another error
    r = _record(paper_scene(depth=None, velocity=vi).with_(sensor={"quantity": "acceleration", "duration": 1.5}))
    with pytest.raises(LateStartError, match="no striker explains its head wave"):
        estimate((r.t, r.v))


def test_a_kick_record_does_not_start_at_rest():
    r = _record(_bench(1.5))
    assert first_motion(r.t, r.v) == (False, 0.0)


@pytest.mark.parametrize("offset", [0.5, 0.8, 1.0, 1.3])
def test_a_kick_under_a_baseline_of_the_impulses_size_does_not_start_at_rest(offset):
    """A sensor's drift as large as the impulse leaves |v(0)| small; the kick is still the head wave's lowest
    sample (a coloured-noise record with such a drift was refused as starting at rest)."""
    r = _record(_bench(2.5))
    assert first_motion(r.t, r.v + offset * VI) == (False, 0.0)
    assert first_motion(r.t, r.v - offset * VI * r.t) == (False, 0.0)     # a drift falling as fast
    delayed = np.concatenate([np.zeros(50), r.v[:-50]])        # at rest first, then the kick
    assert first_motion(r.t, delayed)[0] is True


def test_cli_refuses_a_delayed_record_in_one_line(tmp_path, capsys):
    r = _record(_bench(1.5).with_(sensor={"delay": 0.2}))
    path = tmp_path / "delayed.csv"
    write_signal(path, r.t, r.v)
    assert run(["estimate", str(path), "-q"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "first motion is at t = 0.2" in lines[0]


# -- read with the bench ------------------------------------------------------------------------------------
def test_the_record_model_keeps_the_scenes_striker_and_instrument():
    scene = _striker(2.0, duration=1.0).with_(sensor={"response": SensorResponse(order=2, cutoff=4.0),
                                                      "delay": 0.05, "gain": 2.0})
    r = simulate(scene.with_(chain={"grains": 300}, solver={"method": "srkn4"}))
    rm = RecordModel(scene, VI, r.t)
    y = rm.signal([], 300)
    assert np.max(np.abs(y - r.v)) < 1e-3 * np.max(np.abs(r.v))
    kick = RecordModel(_bench(1.0), VI, r.t).signal([], 300)
    assert np.max(np.abs(kick - r.v)) > 0.3 * np.max(np.abs(r.v))      # (and the kick is another record)


def test_probe_medium_maps_the_striker_and_sensor_onto_the_table():
    si = _striker(2.0).with_(sensor={"delay": 0.1}).converted("si")
    table_scene = paper_scene(depth=None)
    probed = probe_medium(si, table_scene)
    assert probed.chain == table_scene.chain
    assert probed.impulse.striker_mass == pytest.approx(2.0 * table_scene.chain.mass, rel=1e-9)
    assert probed.impulse.striker_speed == pytest.approx(VI, rel=1e-9)
    assert probed.sensor.delay == pytest.approx(0.1, rel=1e-9)
    assert probe_medium(_bench(), table_scene) is None


def test_a_striker_record_read_with_its_scene():
    scene = _striker(2.0)
    est = estimate_record((lambda r: (r.t, r.v))(_record(scene, [(60, 0.5)])), None, medium=scene).estimate
    _assert_found(est, [(60, 0.5)])
    assert est.vi == pytest.approx(VI, rel=1e-3)        # the striker's speed, fitted from the head wave


BENCHES = {
    "striker 2": lambda: _striker(2.0, duration=8.0),
    "striker 0.5": lambda: _striker(0.5, duration=8.0),
    # cutoff 4 attenuates the echo's leading peak by 19 % (light object at 200) and 16 % (heavy at 150)
    "low-pass": lambda: _bench(8.0).with_(sensor={"response": SensorResponse(order=2, cutoff=4.0)}),
}


@pytest.mark.slow
@pytest.mark.parametrize("bench", sorted(BENCHES))
@pytest.mark.parametrize("objects", [[(200, 0.5)], [(150, 2.0)]])
def test_bench_records_read_with_their_scene(bench, objects):
    scene = BENCHES[bench]()
    r = _record(scene, objects)
    est = estimate_record((r.t, r.v), None, medium=scene).estimate
    _assert_found(est, objects)


# -- a striker fitted from the head wave ---------------------------------------------------------------------
def test_cli_reads_a_striker_record_without_a_scene(tmp_path, capsys):
    r = _record(_striker(2.0), [(60, 0.5)])
    path = tmp_path / "striker.csv"
    write_signal(path, r.t, r.v)
    assert run(["estimate", str(path), "--json", "--exponent", "2.5", "-q"]) == 0
    out = json.loads(capsys.readouterr().out)
    src = out["source"]
    assert src["kind"] == "striker"
    assert src["mass_ratio_interval"][0] <= 2.0 <= src["mass_ratio_interval"][1]
    assert src["speed_interval"][0] <= VI <= src["speed_interval"][1] and src["speed"] == out["vi"]
    (echo,) = out["echoes"]
    assert abs(echo["depth"] - 60) <= 1.0 and echo["depth_interval"][0] <= 60 <= echo["depth_interval"][1]
    with pytest.raises(EstimateError):
        estimate((r.t, r.v), source="hammer")


def _striker_family(seed):
    """One record of the striker family: mass 0.25–8 (log-uniform), speed 0.03–0.1, one object (light or heavy)
    at 50–250 grains (within the 10 time units recorded), white noise of 1e-3 of the speed; the speed given to
    every other record."""
    rng = np.random.default_rng(seed)
    mass = float(np.exp(rng.uniform(np.log(0.25), np.log(8.0))))
    speed = float(rng.uniform(0.03, 0.1))
    depth, m = int(rng.integers(50, 250)), float(rng.choice([0.5, 2.0]))
    scene = replace(paper_scene(depth=None, velocity=speed).with_(sensor={"duration": 10.0}),
                    impulse=Impulse(striker_mass=mass, striker_speed=speed))
    r = _record(scene, [(depth, m)])
    v = r.v + rng.normal(0.0, 1e-3 * speed, r.v.size)
    return (r.t, v), speed if seed % 2 else None, mass, [(depth, m)]


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(8))
def test_striker_family_fitted_from_the_head_wave(seed):
    record, vi, mass, objects = _striker_family(seed)
    est = estimate(record, vi)
    lo, hi = est.source["mass_ratio_interval"]
    warned = any(w.severity == "warning" for w in est.warnings)
    assert (lo <= mass <= hi) or "source_unresolved" in est.warning_codes, est.source
    try:
        _assert_found(est, objects)
    except AssertionError:
        assert warned, est.summary()


def test_cli_reads_a_low_passed_record_with_its_scene(tmp_path, capsys):
    scene = _bench(3.0).with_(sensor={"response": SensorResponse(order=2, cutoff=4.0), "delay": 0.1})
    r = _record(scene, [(60, 2.0)])
    path, bench = tmp_path / "lowpass.csv", tmp_path / "bench.toml"
    write_signal(path, r.t, r.v)
    bench.write_text(scene.to_toml())
    assert run(["estimate", str(path), "--scene", str(bench), "--json", "-q"]) == 0
    out = json.loads(capsys.readouterr().out)
    (echo,) = out["echoes"]
    assert abs(echo["depth"] - 60) <= 1.0 and echo["depth_interval"][0] <= 60 <= echo["depth_interval"][1]
    assert abs(out["vi"] - VI) <= 1e-3 * VI and "source" not in out     # a kick: no fitted source


def test_an_unresolved_striker_mass_is_a_warning(monkeypatch):
    from minefinder.inversion import striker_fit

    real = striker_fit.fit_striker

    def widened(*args, **kw):           # a head wave that left the mass within a factor 4 only
        fit = real(*args, **kw)
        return replace(fit, mass_ratio_interval=(fit.mass_ratio / 2.0, fit.mass_ratio * 2.0))

    monkeypatch.setattr(striker_fit, "fit_striker", widened)
    r = _record(_striker(2.0), [(60, 0.5)])
    est = estimate((r.t, r.v), exponent=2.5)
    assert "source_unresolved" in est.warning_codes and est.severity == "warning"
    assert est.to_dict()["source"]["mass_ratio_interval"] == pytest.approx([est.source["mass_ratio"] / 2.0,
                                                                            est.source["mass_ratio"] * 2.0])
    assert Estimate.from_dict(est.to_dict()).source == est.to_dict()["source"]      # the block reads back
