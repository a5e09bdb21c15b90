"""SI scenes, materials and the exact scaling that lets one table serve every medium."""

import json

import numpy as np
import pytest

from minefinder.cli import run
from minefinder.base.errors import SceneError
from minefinder.scene import Scene, paper_scene
from minefinder.forward import pristine_twin, simulate
from minefinder.physics.units import PROGRAM

STEEL = """
units = "si"
[chain]
grains = 300
material = "steel"
diameter = 0.001
gravity = 9.81
[[impurity]]
depth = 120
count = 5
material = "ptfe"
[impulse]
velocity = 2e-4
[sensor]
sample_interval = 2e-7
duration = "auto"
"""


def test_steel_scene_derives_mass_and_hertz_coefficients():
    sc = Scene.from_toml_string(STEEL)
    ch = sc.chain
    # 1 mm steel bead: m = rho * pi d^3 / 6
    assert ch.mass == pytest.approx(7810 * np.pi * 1e-9 / 6, rel=1e-12)
    a = sc.contact_coefficients()
    assert a[-1] > a[0]                                   # a wall is stiffer than a sphere (sqrt 2)
    assert a[-1] / a[0] == pytest.approx(np.sqrt(2.0), rel=1e-12)
    imp = sc.impurities[0]
    assert imp.mass < 0.3 * ch.mass                       # PTFE is light
    assert a[118] == imp.host_contact_coefficient and a[119] == imp.contact_coefficient


def test_materials_errors():
    with pytest.raises(SceneError, match="exclusive"):
        Scene.from_toml_string('[chain]\nmaterial = "steel"\nmass = 1.0')
    with pytest.raises(SceneError, match="unobtainium"):
        Scene.from_toml_string('[chain]\nmaterial = "unobtainium"')
    with pytest.raises(SceneError, match="exponent"):
        Scene.from_toml_string('[chain]\nmaterial = "glass"\nexponent = 3.0')
    with pytest.raises(SceneError, match="units"):
        Scene.from_toml_string('units = "imperial"')


def test_steel_scene_and_its_scaled_program_twin_give_the_same_echo():
    sc = Scene.from_toml_string(STEEL)
    twin = sc.similar(mass=1.0, contact_coefficient=5657.0, gravity=1.0)
    a = simulate(sc)
    b = simulate(twin)
    ea = (a.v - pristine_twin(a).v) / sc.scales().velocity
    eb = (b.v - pristine_twin(b).v) / twin.scales().velocity
    n = min(ea.size, eb.size)
    np.testing.assert_allclose(a.t[:n] / sc.scales().time, b.t[:n] / twin.scales().time, rtol=1e-12)
    assert np.max(np.abs(ea[:n] - eb[:n])) <= 1e-9 * np.max(np.abs(eb))
    assert np.max(np.abs(eb)) > 1e-3 * abs(twin.impulse.velocity / twin.scales().velocity)


def test_converted_scene_is_the_same_physics():
    sc = paper_scene(depth=200, velocity=0.05).with_(chain={"grains": 400}, sensor={"duration": 8.0})
    si = sc.converted("si")
    assert si.chain.gravity == pytest.approx(PROGRAM.acceleration_m_s2)
    a, b = simulate(sc), simulate(si)
    np.testing.assert_allclose(b.v / PROGRAM.velocity_m_s, a.v, atol=1e-12 * 0.05)
    back = si.converted("program")
    assert back.chain.contact_coefficient == pytest.approx(5657.0, rel=1e-12)
    assert Scene.from_toml_string(si.to_toml()).to_dict() == si.to_dict()


def test_depth_in_metres():
    sc = paper_scene(depth=500)
    d = sc.depth_in_metres(500)
    assert 0.99 * 499e-3 < d < 499e-3                     # 499 diameters of 1 mm, less the overlaps
    assert sc.depth_in_metres(1) == 0.0


def test_units_command(tmp_path, capsys):
    p = tmp_path / "steel.toml"
    p.write_text(STEEL)
    assert run(["units", str(p), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["si"]["chain"]["gravity"] == 9.81
    assert out["program"]["chain"]["gravity"] == pytest.approx(9.81 / PROGRAM.acceleration_m_s2)
    assert out["scales"]["si"]["impulse_over_velocity_scale"] == pytest.approx(
        out["scales"]["program"]["impulse_over_velocity_scale"])


def test_simulate_writes_si_signal(tmp_path, capsys):
    p = tmp_path / "steel.toml"
    p.write_text(STEEL)
    out = tmp_path / "s.csv"
    assert run(["simulate", str(p), "--out", str(out), "-q"]) == 0
    assert out.read_text().splitlines()[0] == "t_s,v_m_per_s"


def test_simulate_units_flag_converts_the_output(tmp_path):
    from minefinder.io import read_signal

    p = tmp_path / "paper.toml"
    p.write_text(paper_scene(depth=100, velocity=0.05).with_(chain={"grains": 200}).to_toml())
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert run(["simulate", str(p), "--out", str(a), "-q"]) == 0
    assert run(["simulate", str(p), "--out", str(b), "-q", "--units", "si"]) == 0
    sa, sb = read_signal(a), read_signal(b)
    assert sa.units == "program" and sb.units == "si"
    np.testing.assert_allclose(sb.t, sa.t * PROGRAM.time_s, rtol=1e-12)
    np.testing.assert_allclose(sb.v, sa.v * PROGRAM.velocity_m_s, rtol=1e-12)
    assert run(["simulate", str(p), "--out", str(b), "-q", "--units", "furlongs"]) == 2
