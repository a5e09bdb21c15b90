"""The LAMMPS deck of a scene: its constants reproduce minefinder's contact law, equilibrium, impulse and record,
and a scene without a LAMMPS counterpart is refused by name (no LAMMPS needed: the script's text is checked)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from minefinder.base.errors import LimitError, OutputError, SceneError
from minefinder.forward import budget
from minefinder.forward.model import ChainModel
from minefinder.forward.solver import resolve_duration
from minefinder.io.lammps_deck import (DECK_NAME, MAX_TYPES, VERLET_FRACTION, hertz_stiffness, lammps_deck,
                                       viscoelastic_coefficient)
from minefinder.scene.schema import Chain, Impulse, Impurity, Scene, Sensor


def _scene(**chain):
    return Scene(chain=Chain(grains=40, **chain), impurities=(Impurity(depth=20, count=5, mass=0.5),),
                 impulse=Impulse(velocity=0.1), sensor=Sensor(sample_interval=0.002, duration=2.0))


def _atoms(text):
    """``(type, z)`` of every ``create_atoms`` line, in atom order."""
    rows = re.findall(r"^create_atoms (\d+) single 0\.0 0\.0 (\S+) units box", text, re.M)
    return np.array([int(t) for t, _ in rows]), np.array([float(z) for _, z in rows])


def _type_values(text, key):
    return {int(t): float(v) for t, v in re.findall(rf"^set type (\d+) {key} (\S+)$", text, re.M)}


def _pair_table(text):
    return {(int(i), int(j)): (float(k), float(eta)) for i, j, k, eta in
            re.findall(r"^pair_coeff (\d+) (\d+) hertz (\S+) (\S+)", text, re.M)}


def lammps_hertz_force(k_n, reff, delta):
    """LAMMPS's granular ``hertz`` normal force ``k_n·a_c·δ`` with ``a_c = √(R_eff·δ)``."""
    return k_n * np.sqrt(reff * delta) * delta


def test_hertz_constant_reproduces_minefinders_force_at_every_overlap():
    a, n = 5657.0, 2.5
    delta = np.geomspace(1e-6, 1e-1, 50)
    for reff in (25.0, 50.0, 0.37):
        k = hertz_stiffness(a, n, reff)
        np.testing.assert_allclose(lammps_hertz_force(k, reff, delta), n * a * delta ** (n - 1.0), rtol=1e-13)


def test_viscoelastic_constant_reproduces_kuwabara_kono_damping():
    eta, m_i, m_j, reff = 0.7, 1.0, 0.5, 25.0
    meff = m_i * m_j / (m_i + m_j)
    eta0 = viscoelastic_coefficient(eta, meff, reff)
    delta = np.geomspace(1e-6, 1e-2, 20)
    # LAMMPS: η_n = η_n0·m_eff·a_c, a_c = √(R_eff·δ); minefinder: η·δ^½
    np.testing.assert_allclose(eta0 * meff * np.sqrt(reff * delta), eta * np.sqrt(delta), rtol=1e-13)


def test_deck_text_maps_units_contacts_wall_gravity_impulse_and_record():
    scene = _scene()
    deck = lammps_deck(scene)
    text = deck.text
    a = scene.chain.contact_coefficient
    assert deck.units == "lj" and "\nunits lj\n" in text and "atom_style sphere" in text
    assert "pair_style granular" in text
    pairs = _pair_table(text)
    for (i, j), (k, eta) in pairs.items():
        assert k == pytest.approx(2.5 * a / math.sqrt(25.0), rel=1e-15) and eta == 0.0
    wall = re.search(r"^fix wall all wall/gran granular hertz (\S+) (\S+) damping velocity .* zplane 0\.0 NULL$",
                     text, re.M)
    assert float(wall.group(1)) == pytest.approx(2.5 * a / math.sqrt(50.0), rel=1e-15)
    assert deck.wall_constants == (pytest.approx(2.5 * a / math.sqrt(50.0), rel=1e-15), 0.0)
    assert "fix gravity all gravity 1.0 vector 0 0 -1" in text
    assert "velocity grain1 set 0.0 0.0 -0.1 units box" in text
    assert "limit_damping" not in text
    # the record: grain 1's vz every sample interval, the scene's samples exactly
    ds = scene.sensor.sample_interval
    assert deck.dt * deck.sample_every == pytest.approx(ds, rel=1e-15)
    assert deck.dt <= VERLET_FRACTION * 2.0 / ChainModel.from_scene(scene).max_frequency()
    samples = int(math.floor(resolve_duration(scene) / ds + 1e-9)) + 1
    assert deck.steps == (samples - 1) * deck.sample_every
    assert f"\nrun {deck.steps}\n" in text and f"timestep {deck.dt!r}" in text
    record = re.search(r'^fix record all print (\d+) "(.*?)" file \$\{record\} screen no title "(.*?)"$', text, re.M)
    assert int(record.group(1)) == deck.sample_every
    assert record.group(2) == "$(step) $(time:%.17g) $(vz[1]:%.17g)"
    assert "units lj" in record.group(3) and "step time vz1" in record.group(3)


def test_atoms_start_at_minefinders_static_overlaps_with_their_masses():
    scene = _scene(top_load=0.3)
    deck = lammps_deck(scene)
    types, z = _atoms(deck.text)
    model = ChainModel.from_scene(scene)
    diameters = _type_values(deck.text, "diameter")
    masses = _type_values(deck.text, "mass")
    assert types.size == scene.chain.grains == deck.atoms
    np.testing.assert_array_equal([masses[t] for t in types], model.masses)
    r = np.array([0.5 * diameters[t] for t in types])
    overlaps = np.append(r[:-1] + r[1:] - (z[:-1] - z[1:]), r[-1] - z[-1])
    np.testing.assert_allclose(overlaps, model.overlaps, rtol=1e-9)
    # the net force on every grain at rest, with LAMMPS's constants, vanishes to round-off of the positions
    pairs = _pair_table(deck.text)
    k = np.array([pairs[(min(t1, t2), max(t1, t2))][0] for t1, t2 in zip(types[:-1], types[1:])]
                 + [deck.wall_constants[0]])
    reff = np.append(r[:-1] * r[1:] / (r[:-1] + r[1:]), r[-1])
    force = lammps_hertz_force(k, reff, overlaps)
    net = np.append(force[0], force[1:] - force[:-1]) - model.masses * scene.chain.gravity
    net[0] -= 0.3
    assert np.max(np.abs(net)) < 1e-8 * force[-1]
    assert "fix top_load grain1 addforce 0.0 0.0 -0.3" in deck.text


def test_impurities_of_other_stiffness_get_their_own_pair_constants():
    imp = Impurity(depth=10, count=3, mass=2.0, contact_coefficient=1000.0, host_contact_coefficient=3000.0,
                   diameter=50.0)
    scene = Scene(chain=Chain(grains=30), impurities=(imp,), sensor=Sensor(duration=1.0))
    deck = lammps_deck(scene)
    types, _ = _atoms(deck.text)
    pairs = _pair_table(deck.text)
    coef = scene.contact_coefficients()
    d = np.full(30, 100.0)
    d[9:12] = 50.0
    r = d / 2
    for k in range(29):
        reff = r[k] * r[k + 1] / (r[k] + r[k + 1])
        got = pairs[(min(types[k], types[k + 1]), max(types[k], types[k + 1]))][0]
        assert got == pytest.approx(2.5 * coef[k] / math.sqrt(reff), rel=1e-14), k
    assert deck.types == int(types.max()) <= MAX_TYPES


def test_dashpot_is_velocity_damping_with_gamma():
    deck = lammps_deck(_scene(damping=0.4))
    assert deck.damping_model == "velocity"
    assert all(eta == 0.4 for *_, eta in deck.pair_constants) and deck.wall_constants[1] == 0.4
    assert "damping velocity" in deck.text and "limit_damping" not in deck.text


def test_viscoelastic_law_maps_to_damping_viscoelastic_with_limit_damping():
    """Tested with the damping law set on a scene's chain by hand (the schema field comes separately)."""
    scene = _scene(damping=0.6)
    object.__setattr__(scene.chain, "damping_law", "viscoelastic")
    deck = lammps_deck(scene)
    assert deck.damping_model == "viscoelastic"
    commands = [line for line in deck.text.splitlines() if not line.startswith("#")]
    clipped = [line for line in commands if "limit_damping" in line]
    assert len(clipped) == len(deck.pair_constants) + 2 and all("damping viscoelastic" in line for line in clipped)
    types, _ = _atoms(deck.text)
    m = scene.masses()
    for k in (0, 18, 19, 23, 24):   # host-host, host-impurity, impurity-impurity, impurity-host
        meff = m[k] * m[k + 1] / (m[k] + m[k + 1])
        got = dict(((i, j), eta) for i, j, _, eta in deck.pair_constants)[
            (min(types[k], types[k + 1]), max(types[k], types[k + 1]))]
        assert got == pytest.approx(0.6 / (meff * math.sqrt(25.0)), rel=1e-14)
    assert deck.wall_constants[1] == pytest.approx(0.6 / (m[-1] * math.sqrt(50.0)), rel=1e-14)


def test_striker_is_one_more_atom_touching_grain_one():
    """Tested with the striker set on a scene's impulse by hand (the schema fields come separately)."""
    scene = _scene()
    object.__setattr__(scene.impulse, "striker_mass", 2.5)
    object.__setattr__(scene.impulse, "striker_speed", 0.2)
    deck = lammps_deck(scene)
    types, z = _atoms(deck.text)
    assert deck.atoms == types.size == 41 and types[-1] == deck.types
    assert z[-1] - z[0] == pytest.approx(100.0, rel=1e-15)      # zero overlap with grain 1
    assert "velocity striker set 0.0 0.0 -0.2 units box" in deck.text
    assert "velocity grain1" not in deck.text
    assert f"set type {deck.types} mass 2.5" in deck.text
    k, _ = dict(((i, j), (k, eta)) for i, j, k, eta in deck.pair_constants)[(1, deck.types)]
    assert k == pytest.approx(2.5 * scene.chain.contact_coefficient / math.sqrt(25.0), rel=1e-15)
    object.__setattr__(scene.impulse, "striker_mass", 1000.0)   # a heavy fast striker: a stiffer top contact
    object.__setattr__(scene.impulse, "striker_speed", 5.0)
    assert lammps_deck(scene).dt < deck.dt
    object.__setattr__(scene.impulse, "striker_contact_coefficient", 1000.0)
    k, _ = dict(((i, j), (k, eta)) for i, j, k, eta in lammps_deck(scene).pair_constants)[(1, deck.types)]
    assert k == pytest.approx(2.5 * 1000.0 / math.sqrt(25.0), rel=1e-15)


def test_a_sensor_response_is_said_to_be_left_out():
    """Tested with the sensor's fields set by hand (the schema fields come separately)."""
    scene = _scene()
    assert "sensor response" not in lammps_deck(scene).text
    object.__setattr__(scene.sensor, "quantity", "acceleration")
    assert "# The scene's sensor response" in lammps_deck(scene).text


def test_si_scene_is_units_si_and_sensors_become_columns():
    scene = _scene().converted("si").with_(sensor={"grains": (1, 7)})
    deck = lammps_deck(scene)
    assert deck.units == "si" and "\nunits si\n" in deck.text
    assert deck.columns == ("step", "time", "vz1", "vz7") and "$(vz[7]:%.17g)" in deck.text


@pytest.mark.parametrize("exponent", [2.0, 3.0, 2.4999])
def test_other_exponents_are_refused_by_name(exponent):
    with pytest.raises(SceneError, match=r"chain\.exponent .* no LAMMPS counterpart"):
        lammps_deck(_scene(exponent=exponent))


def test_bad_inputs_are_refused():
    with pytest.raises(SceneError, match="beyond velocity Verlet's stability limit") as info:
        lammps_deck(_scene(), dt=1.0)
    assert info.value.parameter == "dt"
    with pytest.raises(SceneError) as info:
        lammps_deck(_scene(), dt=-1.0)
    assert info.value.parameter == "dt"
    scene = _scene()
    object.__setattr__(scene.chain, "damping_law", "coulomb")
    with pytest.raises(SceneError, match="damping_law"):
        lammps_deck(scene)
    with pytest.raises(SceneError, match="scene must be a Scene"):
        lammps_deck("scene.toml")
    big = Scene(chain=Chain(grains=300, mass_spread=0.1), sensor=Sensor(duration=1.0))
    with pytest.raises(SceneError, match="LAMMPS atom types"):
        lammps_deck(big)


def test_small_disordered_chain_gets_a_type_per_grain():
    deck = lammps_deck(Scene(chain=Chain(grains=12, mass_spread=0.1, seed=3), sensor=Sensor(duration=1.0)))
    assert deck.types == 12


def test_write_makes_the_folder_and_refuses_a_file_in_its_place(tmp_path):
    deck = lammps_deck(_scene())
    path = deck.write(tmp_path / "a" / "deck")
    assert path.read_text(encoding="utf-8") == deck.text and path.name == DECK_NAME
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError):
        deck.write(tmp_path / "file")
    assert (tmp_path / "file").read_text() == "x"


def test_cli_export_writes_the_deck_and_refuses_in_one_line(tmp_path):
    from tests.hostile.harness import run_inproc

    (tmp_path / "scene.toml").write_text(_scene().to_toml())
    r = run_inproc(["export", "lammps", "scene.toml", "-o", "deck", "--json"], tmp_path)
    assert r.rc == 0, r.describe()
    assert (tmp_path / "deck" / DECK_NAME).read_text() == lammps_deck(_scene()).text
    (tmp_path / "n3.toml").write_text(_scene(exponent=3.0).to_toml())
    r = run_inproc(["export", "lammps", "n3.toml", "-o", "deck3"], tmp_path)
    assert r.rc == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("error: chain.exponent = 3")
    assert not (tmp_path / "deck3").exists()


def test_a_deck_beyond_the_memory_limit_is_refused_before_it_is_made():
    huge = Scene(chain=Chain(grains=10**9), sensor=Sensor(duration=1.0))
    with pytest.raises(LimitError, match="the deck of 1000000000 grains needs about"):
        lammps_deck(huge)
    with budget.limits(max_memory=1e4), pytest.raises(LimitError):
        lammps_deck(_scene())


def test_cli_export_refuses_dash_and_a_file_as_the_folder(tmp_path):
    from tests.hostile.harness import run_inproc

    (tmp_path / "scene.toml").write_text(_scene().to_toml())
    r = run_inproc(["export", "lammps", "scene.toml", "-o", "-"], tmp_path)
    assert r.rc == 2 and r.stderr.count("\n") == 1 and "'-'" in r.stderr and not (tmp_path / "-").exists()
    r = run_inproc(["export", "lammps", "scene.toml", "-o", "scene.toml"], tmp_path)
    assert r.rc == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("error: ")
    assert (tmp_path / "scene.toml").read_text() == _scene().to_toml()
