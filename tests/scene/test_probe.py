"""The striker and instrument keys of a scene (:mod:`minefinder.scene.probe`): validation naming the field,
TOML round trips, unit conversion and similarity, and scenes without them unchanged."""

import pytest

from minefinder.base.errors import SceneError
from minefinder.scene import Impulse, Scene, Sensor

FULL = """
[chain]
grains = 50

[impulse]
striker_mass = 2.0
striker_speed = 0.1
striker_contact_coefficient = 4000.0

[sensor]
grains = [1, 20]
sample_interval = 0.002
duration = 3.0
quantity = "acceleration"
response = {kind = "butterworth", order = 2, cutoff = 50.0}
delay = 0.01
gain = 2.0
record_striker = true
"""


def scene(impulse=None, sensor=None):
    data = {"chain": {"grains": 50}}
    if impulse is not None:
        data["impulse"] = impulse
    if sensor is not None:
        data["sensor"] = sensor
    return Scene.from_dict(data)


def test_full_scene_reads_and_round_trips():
    s = Scene.from_toml_string(FULL)
    assert s.impulse.has_striker and s.impulse.speed == 0.1 and s.impulse.striker_contact_coefficient == 4000.0
    assert (s.sensor.quantity, s.sensor.delay, s.sensor.gain, s.sensor.record_striker) == \
        ("acceleration", 0.01, 2.0, True)
    assert (s.sensor.response.kind, s.sensor.response.order, s.sensor.response.cutoff) == ("butterworth", 2, 50.0)
    assert not s.sensor.ideal
    again = Scene.from_toml_string(s.to_toml())
    assert again == s
    assert "velocity" not in again.to_dict()["impulse"]        # a striker scene never writes the kick's key


def test_scene_without_the_keys_is_unchanged():
    """The kick and an ideal sensor: the [impulse] and [sensor] tables are what they were."""
    s = scene()
    d = s.to_dict()
    assert d["impulse"] == {"velocity": 0.1}
    assert d["sensor"] == {"grains": [1], "sample_interval": 0.002, "duration": 30.0}
    assert s.sensor.ideal and not s.impulse.has_striker and s.impulse.speed == 0.1


@pytest.mark.parametrize("impulse, field", [
    ({"striker_mass": 2.0}, "impulse.striker_mass needs impulse.striker_speed"),
    ({"striker_speed": 0.1}, "impulse.striker_speed needs impulse.striker_mass"),
    ({"striker_mass": -1.0, "striker_speed": 0.1}, "impulse.striker_mass must be > 0"),
    ({"striker_mass": 1.0, "striker_speed": 0.0}, "impulse.striker_speed must be > 0"),
    ({"striker_mass": 1.0, "striker_speed": "fast"}, "impulse.striker_speed must be a number"),
    ({"striker_contact_coefficient": 10.0}, "impulse.striker_contact_coefficient needs a striker"),
    ({"striker_mass": 1.0, "striker_speed": 0.1, "striker_contact_coefficient": 0}, "striker_contact_coefficient must be > 0"),
    ({"velocity": 0.1, "striker_mass": 1.0, "striker_speed": 0.1}, "impulse.velocity and impulse.striker_mass"),
    ({"striker_mass": 1e9, "striker_speed": 0.1}, "impulse.striker_mass / chain.mass"),
    ({"striker_mas": 1.0}, "unknown key impulse.striker_mas"),
])
def test_bad_striker_keys_name_the_field(impulse, field):
    with pytest.raises(SceneError, match=field.replace(".", r"\.").replace("(", r"\(")):
        scene(impulse=impulse)


def test_velocity_beside_a_striker_is_refused_in_the_dataclass_too():
    with pytest.raises(SceneError, match="exclude each other"):
        Impulse(velocity=0.3, striker_mass=1.0, striker_speed=0.1)
    assert Impulse(striker_mass=1.0, striker_speed=0.1).speed == 0.1


@pytest.mark.parametrize("sensor, field", [
    ({"quantity": "force"}, "sensor.quantity must be one of velocity"),
    ({"response": {"kind": "bessel", "order": 2, "cutoff": 10.0}}, "sensor.response.kind"),
    ({"response": {"order": 0, "cutoff": 10.0}}, "sensor.response.order"),
    ({"response": {"order": 9, "cutoff": 10.0}}, "sensor.response.order"),
    ({"response": {"order": 2.5, "cutoff": 10.0}}, "sensor.response.order"),
    ({"response": {"order": 2}}, "sensor.response needs its cutoff"),
    ({"response": {"order": 2, "cutoff": -1.0}}, "sensor.response.cutoff"),
    ({"response": {"order": 2, "cutoff": 250.0}}, "below the Nyquist frequency"),
    ({"response": {"order": 2, "cutoff": 10.0, "q": 1}}, "unknown key sensor.response.q"),
    ({"response": "butterworth"}, "sensor.response must be a table"),
    ({"delay": -0.1}, "sensor.delay must be >= 0"),
    ({"gain": 0.0}, "sensor.gain must be > 0"),
    ({"gain": float("inf")}, "sensor.gain must be finite"),
    ({"record_striker": 1}, "sensor.record_striker must be true or false"),
    ({"record_striker": True}, "sensor.record_striker needs a striker"),
])
def test_bad_instrument_keys_name_the_field(sensor, field):
    with pytest.raises(SceneError, match=field.replace(".", r"\.")):
        scene(sensor=sensor)


def test_units_and_similarity_carry_the_new_keys():
    """SI conversion and back, and a dynamically similar copy, rescale striker and instrument consistently."""
    s = Scene.from_toml_string(FULL)
    si = s.converted("si")
    u = si.unit_system()
    prog = s.unit_system()
    to = lambda x, kind, **kw: u.from_si(prog.to_si(x, kind, **kw), kind, **kw)  # noqa: E731
    assert si.impulse.striker_mass == pytest.approx(to(2.0, "mass"))
    assert si.impulse.striker_speed == pytest.approx(to(0.1, "velocity"))
    assert si.impulse.striker_contact_coefficient == pytest.approx(to(4000.0, "contact_coefficient", exponent=2.5))
    assert si.sensor.delay == pytest.approx(to(0.01, "time"))
    assert si.sensor.response.cutoff * si.sensor.sample_interval == pytest.approx(50.0 * 0.002)
    assert Scene.from_toml_string(si.to_toml()) == si
    back = si.converted("program")
    assert back.impulse.striker_mass == pytest.approx(2.0) and back.sensor.response.cutoff == pytest.approx(50.0)
    sim = s.similar(mass=2.0, contact_coefficient=5657.0, gravity=1.0)
    assert sim.impulse.striker_mass == pytest.approx(4.0)
    rt = sim.sensor.sample_interval / s.sensor.sample_interval
    assert sim.sensor.delay == pytest.approx(0.01 * rt) and sim.sensor.response.cutoff == pytest.approx(50.0 / rt)


def test_sensor_dataclass_defaults_are_ideal():
    assert Sensor().ideal and Sensor(response={"order": 1, "cutoff": 1.0}).response.kind == "butterworth"
