"""Records through a velocity sensor with a low-pass response, a delay and a gain, given without their bench: the
sensor is fitted to the head wave and the objects are read through it (:mod:`minefinder.inversion.sensor_fit`);
records of an ideal sensor stay as they were read.
"""

import json

import numpy as np
import pytest

from minefinder.base.errors import EstimateError
from minefinder.cli import run
from minefinder.forward import simulate
from minefinder.forward.sensor import apply_sensor
from minefinder.inversion import Estimate, estimate, estimate_record
from minefinder.inversion.codes import WARNING_CODES
from minefinder.inversion.source import LateStartError
from minefinder.io import write_signal
from minefinder.scene import Impurity, Sensor, SensorResponse, paper_scene

VI = 0.05


def _record(objects, duration, cutoff=None, delay=0.0, gain=1.0, vi=VI, noise=0.0, seed=0):
    scene = paper_scene(depth=None, velocity=vi).with_(
        sensor={"duration": duration, "response": None if cutoff is None else SensorResponse(order=2, cutoff=cutoff),
                "delay": delay, "gain": gain},
        impurities=[Impurity(depth=d, count=5, mass=m) for d, m in objects])
    r = simulate(scene)
    v = r.v + np.random.default_rng(seed).normal(0.0, noise, r.v.size) if noise else r.v
    return (r.t, v), scene


def _assert_found(est, objects):
    assert len(est.echoes) == len(objects), est.summary()
    for e, (d, _) in zip(est.echoes, sorted(objects)):
        assert abs(e.depth - d) <= 1.0 and e.depth_interval[0] <= d <= e.depth_interval[1], est.summary()


def _covers(interval, x):
    return interval[0] <= x <= interval[1]


def test_a_low_passed_delayed_record_without_its_bench_is_read_through_the_fitted_sensor():
    """Refused before (the record starts at rest and no striker explains it); now its sensor is fitted."""
    record, _ = _record([(60, 2.0)], 4.0, cutoff=4.0, delay=0.05, noise=1e-3 * VI)
    est = estimate(record)
    _assert_found(est, [(60, 2.0)])
    s = est.sensor
    assert s["basis"] == "fitted" and s["kind"] == "butterworth" and s["order"] == 2
    assert _covers(s["cutoff_interval"], 4.0) and _covers(s["delay_interval"], 0.05)
    assert s["gain"] == 1.0 and s["gain_interval"] is None and not s["gain_fitted"]   # vi carries it
    # the gain taken as 1 is the one reservation (a warning: the intervals do not hold another gain)
    assert "sensor_gain_in_vi" in est.warning_codes and WARNING_CODES["sensor_gain_in_vi"].severity == "warning"
    assert [w.code for w in est.warnings if w.severity == "warning"] == ["sensor_gain_in_vi"], est.summary()
    assert abs(est.vi - VI) <= 0.01 * VI
    assert est.source is None                                   # a kick, not a striker
    d = est.to_dict()
    assert d["sensor"] == s and Estimate.from_dict(d).sensor == d["sensor"]


def test_a_given_vi_lets_the_gain_be_fitted(tmp_path, capsys):
    record, _ = _record([(60, 0.5)], 4.0, cutoff=6.0, delay=0.02, gain=1.6)
    path = tmp_path / "lowpass.csv"
    write_signal(path, *record)
    assert run(["estimate", str(path), "--vi", str(VI), "--json", "-q"]) == 0
    out = json.loads(capsys.readouterr().out)
    s = out["sensor"]
    assert s["basis"] == "fitted" and s["gain_fitted"]
    assert _covers(s["gain_interval"], 1.6) and _covers(s["cutoff_interval"], 6.0)
    assert _covers(s["delay_interval"], 0.02)
    (echo,) = out["echoes"]
    assert abs(echo["depth"] - 60) <= 1.0 and _covers(echo["depth_interval"], 60)
    assert echo["reflector"] == "light" and _covers(echo["mass_ratio_interval"], 0.5)
    assert "sensor_gain_in_vi" not in out["warning_codes"] and out["vi"] == pytest.approx(VI, rel=1e-3)
    assert not [w for w in out["warnings"] if w["severity"] == "warning"], out["warnings"]


def test_without_vi_a_gain_is_carried_by_vi_and_said_to_be():
    record, _ = _record([(150, 0.5)], 7.0, cutoff=5.0, delay=0.05, gain=1.5, noise=1.5e-3 * VI)
    est = estimate(record)
    assert est.vi == pytest.approx(1.5 * VI, rel=0.05)          # vi·gain: the head wave's amplitude
    (e,) = est.echoes
    assert abs(e.depth - 150) <= 1.0 and e.reflector == "light"   # near, but its interval assumes gain 1
    assert "sensor_gain_in_vi" in est.warning_codes and est.severity == "warning"


def test_a_pure_delay_is_fitted_only_when_asked_and_its_cutoff_is_then_unresolved():
    record, _ = _record([(60, 2.0)], 4.0, delay=0.1)
    with pytest.raises(LateStartError):             # a shifted kick is the trigger's question, as before
        estimate(record)
    est = estimate(record, sensor="fit")
    _assert_found(est, [(60, 2.0)])
    s = est.to_dict()["sensor"]
    assert _covers(s["delay_interval"], 0.1) and s["cutoff_interval"][1] is None    # (infinite: no response seen)
    assert s["cutoff"] is None and s["kind"] is None
    assert "sensor_unresolved" in est.warning_codes and est.severity == "warning"


def test_an_ideal_record_is_read_as_before_whatever_the_sensor_setting():
    record, _ = _record([(60, 0.5)], 4.0, noise=1e-3 * VI)
    auto, ideal = estimate(record), estimate(record, sensor="ideal")
    assert auto.to_dict() == ideal.to_dict()
    assert auto.sensor is None and not any(c.startswith("sensor") for c in auto.warning_codes)
    _assert_found(auto, [(60, 0.5)])


def test_sensor_choices_are_checked(tmp_path, capsys):
    record, scene = _record([], 1.5, cutoff=4.0)
    with pytest.raises(EstimateError) as info:
        estimate(record, sensor="perfect")
    assert getattr(info.value, "parameter", None) == "sensor"
    with pytest.raises(EstimateError) as info:
        estimate(record, source="striker", sensor="fit")
    assert getattr(info.value, "parameter", None) == "sensor"
    with pytest.raises(EstimateError) as info:
        estimate_record(record, None, sensor="scene")
    assert getattr(info.value, "parameter", None) == "sensor"
    with pytest.raises(EstimateError) as info:
        estimate_record(record, None, medium=scene, sensor="fit")
    assert getattr(info.value, "parameter", None) == "sensor"
    path = tmp_path / "r.csv"
    write_signal(path, *record)
    assert run(["estimate", str(path), "--sensor", "scene", "-q"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")


def test_a_scenes_sensor_is_the_results_sensor_block():
    record, scene = _record([(60, 2.0)], 3.0, cutoff=4.0, delay=0.1)
    est = estimate_record(record, None, medium=scene).estimate
    assert est.sensor == dict(basis="scene", quantity="velocity", kind="butterworth", order=2,
                              cutoff=pytest.approx(4.0), delay=pytest.approx(0.1), gain=1.0)


# -- the family --------------------------------------------------------------------------------------------------
#: Leading-peak time (time units) of a 5-grain object's echo at depths 50, 400, 900 (paper's chain, vᵢ 0.05).
_ARRIVALS = ((50, 400, 900, 1000), (2.33, 12.23, 23.68, 26.5))


def _leading_peak(e, sign_from=None):
    k = int(np.argmax(np.abs(e) > 0.2 * np.max(np.abs(e))))
    sign = np.sign(e[k]) if sign_from is None else sign_from
    w = e[k: k + 800] * sign
    return float(np.max(w)), sign


def _sensor_family(seed):
    """One record of the low-pass family: one object (light 0.5 for seeds 0, 1, 4, 5, …, else heavy 2.0) at depth
    50–970 (recorded 3 time
    units past its echo, or to t = 40 past the wall's), vᵢ 0.03–0.1, a 2nd-order
    Butterworth whose cutoff lowers the echo's leading peak by 3–40 % (drawn log-uniform in 1.5–15 until it
    does), a delay of 0–0.2, white noise of 1e-3·vᵢ; odd seeds give vᵢ and a gain of 0.5–2, even ones neither."""
    rng = np.random.default_rng(1000 + seed)
    depth, mass = int(rng.integers(50, 971)), (0.5, 2.0)[(seed // 2) % 2]
    vi = float(rng.uniform(0.03, 0.1))
    # a deep object's record holds the wall's echo whole (a record cut within its first time units is read
    # wrongly through the true sensor too: the wall taken for an object)
    duration = float(np.interp(depth, *_ARRIVALS)) + 3.0
    duration = duration if duration < 24.0 else 40.0
    base = paper_scene(depth=None, velocity=vi).with_(sensor={"duration": duration})
    clean = simulate(base.with_(impurities=[Impurity(depth=depth, count=5, mass=mass)]))
    echo = clean.v - simulate(base).v
    peak, sign = _leading_peak(echo)
    while True:
        cutoff = float(np.exp(rng.uniform(np.log(1.5), np.log(15.0))))
        sensor = Sensor(sample_interval=float(clean.t[1]), duration=1.0,
                        response=SensorResponse(order=2, cutoff=cutoff))
        loss = 1.0 - _leading_peak(apply_sensor(echo[:, None], sensor)[:, 0], sign)[0] / peak
        if 0.03 <= loss <= 0.40:
            break
    delay = float(rng.uniform(0.0, 0.2))
    gain = float(np.exp(rng.uniform(np.log(0.5), np.log(2.0)))) if seed % 2 else 1.0
    sensor = Sensor(sample_interval=float(clean.t[1]), duration=1.0,
                    response=SensorResponse(order=2, cutoff=cutoff), delay=delay, gain=gain)
    v = apply_sensor(clean.v[:, None], sensor)[:, 0] + rng.normal(0.0, 1e-3 * vi * gain, clean.v.size)
    return (clean.t, v), (vi if seed % 2 else None), dict(cutoff=cutoff, delay=delay, gain=gain, loss=loss), \
        [(depth, mass)]


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(12))       # (seed 11: a coarse start once chose another exponent's medium)
def test_low_pass_family_read_through_the_fitted_sensor(seed):
    record, vi, truth, objects = _sensor_family(seed)
    est = estimate(record, vi)
    _assert_found(est, objects)
    s = est.sensor
    assert s["basis"] == "fitted", (truth, s)
    if "sensor_unresolved" not in est.warning_codes:
        assert _covers(s["cutoff_interval"], truth["cutoff"]), (truth, s)
        assert _covers(s["delay_interval"], truth["delay"]), (truth, s)
    if vi is not None:
        assert _covers(s["gain_interval"], truth["gain"]), (truth, s)


@pytest.mark.slow
@pytest.mark.parametrize("objects", [[(120, 0.5)], [(400, 2.0)], [(700, 0.5)]])
def test_ideal_records_stay_ideal(objects):
    record, _ = _record(objects, float(np.interp(objects[0][0], *_ARRIVALS)) + 3.0, noise=1e-3 * VI)
    auto, ideal = estimate(record), estimate(record, sensor="ideal")
    assert auto.to_dict() == ideal.to_dict() and auto.sensor is None
    assert not any(c.startswith("sensor") for c in auto.warning_codes)
    _assert_found(auto, objects)


def test_the_scans_templates_pass_through_the_instrument():
    """A low-passed, delayed, amplified echo is matched at the grain's own leading-peak time and amplitude."""
    from minefinder.inversion.detection import TemplateBank, bank_entry
    from minefinder.inversion.source import instrument_banks

    dt, T, A = 0.002, 3.0, -2e-3
    k = np.arange(-200, 400)
    s = np.exp(-0.5 * (k * dt / 0.08) ** 2) - 0.4 * np.exp(-0.5 * ((k * dt - 0.25) / 0.1) ** 2)
    bank = TemplateBank(dt, [bank_entry(int(k[0]), s, 1.0, 5.0, dt, ("object", 0, 0))])
    ideal = Sensor(sample_interval=dt, duration=1.0)
    assert instrument_banks(ideal, bank, None) == (bank, None)
    sensor = Sensor(sample_interval=dt, duration=1.0, response=SensorResponse(order=2, cutoff=3.0), delay=0.07,
                    gain=1.5)
    t = np.arange(0, 3000) * dt
    grain = np.zeros(t.size)
    i = int(round(T / dt))
    grain[i + k[0]: i + k[0] + s.size] = A * s
    record = apply_sensor(grain[:, None], sensor)[:, 0]
    w = np.ones(t.size)
    (through, none) = instrument_banks(sensor, bank, None)
    assert none is None
    best = through.scan(record, w, None, 1.0, 5.0)
    j = int(np.argmax(np.abs(best["z"])))
    lead = A * s[-k[0]]                     # the echo's value at the template's leading peak (k = 0)
    assert abs(best["t"][j] - T) < 1.5 * dt and best["a"][j] == pytest.approx(lead, rel=1e-3)
    plain = bank.scan(record, w, None, 1.0, 5.0)
    j = int(np.argmax(np.abs(plain["z"])))
    assert abs(plain["t"][j] - T) > 0.05 or plain["a"][j] != pytest.approx(lead, rel=0.05)    # (what it replaces)
