"""Layered ground: ``[[layer]]`` tables, their arrays, static equilibrium, TOML, units and validation."""

import numpy as np
import pytest

from minefinder.base.errors import SceneError
from minefinder.forward import ChainModel, simulate
from minefinder.physics import materials as mat
from minefinder.scene import Impurity, Layer, Scene, paper_scene

A = 5657.0


def _layered(**chain):
    return paper_scene(depth=None, velocity=0.05).with_(
        chain={"grains": 40, **chain},
        layers=[Layer(start=11, mass=2.0, contact_coefficient=0.5 * A), Layer(start=21, mass=0.7),
                Layer(start=31, contact_coefficient=2 * A)])


def test_layer_grains_and_contacts_take_the_layers_values():
    sc = _layered()
    m, a = sc.masses(), sc.contact_coefficients()
    np.testing.assert_array_equal(m, np.r_[np.ones(10), np.full(10, 2.0), np.full(10, 0.7), np.ones(10)])
    hm = lambda x, y: 2 * x * y / (x + y)                       # noqa: E731  the two halves in series
    # contact k lies below (0-based) grain k: the interface above grain 11 is contact 9
    assert a[9] == hm(A, 0.5 * A) and np.all(a[10:19] == 0.5 * A)
    assert a[19] == hm(0.5 * A, A) and np.all(a[20:29] == A)    # a layer without a coefficient: the chain's
    assert a[29] == hm(A, 2 * A) and np.all(a[30:] == 2 * A)    # ... down to the wall (no wall coefficient)
    assert np.all(a[:9] == A)
    walled = _layered(wall_contact_coefficient=3 * A).contact_coefficients()
    assert walled[-1] == 3 * A and np.array_equal(walled[:-1], a[:-1])


def test_impurities_inside_a_layer_keep_their_own_values():
    sc = _layered().with_(impurities=[Impurity(depth=14, count=3, mass=0.3, contact_coefficient=100.0,
                                               host_contact_coefficient=200.0)])
    m, a = sc.masses(), sc.contact_coefficients()
    assert np.all(m[13:16] == 0.3) and m[12] == 2.0 and m[16] == 2.0
    assert a[12] == 200.0 and np.all(a[13:15] == 100.0) and a[15] == 200.0 and a[16] == 0.5 * A


def test_layered_static_overlaps_match_the_closed_form():
    """Load below grain i = g·Σ_{j<=i} m_j (each grain's own mass); δ0 = (load/(n·a_i))^(1/(n-1))."""
    sc = _layered(gravity=1.3, exponent=2.5)
    model = ChainModel.from_scene(sc)
    n, g = 2.5, 1.3
    masses, a = sc.masses(), sc.contact_coefficients()
    load = 0.0
    for i in range(40):
        load += g * masses[i]
        assert model.loads[i] == pytest.approx(load, rel=1e-14)
        assert model.overlaps[i] == pytest.approx((load / (n * a[i])) ** (1 / (n - 1)), rel=1e-13)
    # at rest, every grain feels zero force: the kernel starts from this equilibrium
    res = simulate(sc.with_(impulse={"velocity": 1e-6}, sensor={"duration": 0.5, "grains": [40]}))
    assert np.all(res.traces == 0.0)


def test_a_layer_like_the_chain_is_bit_identical():
    sc = paper_scene(depth=60, velocity=0.05).with_(chain={"grains": 150}, sensor={"duration": 2.0})
    same = sc.with_(layers=[Layer(start=40, mass=1.0, contact_coefficient=A)])
    assert np.array_equal(simulate(same).traces, simulate(sc).traces)
    assert np.array_equal(same.contact_coefficients(), sc.contact_coefficients())


LAYERED_TOML = """
units = "si"
[chain]
grains = 300
material = "steel"
diameter = 0.001
gravity = 9.81
[[layer]]
from = 100
material = "glass"
[[layer]]
from = 200
mass = 2e-6
[impulse]
velocity = 2e-4
[sensor]
sample_interval = 2e-7
duration = "auto"
"""


def test_toml_materials_and_units_of_layers():
    sc = Scene.from_toml_string(LAYERED_TOML)
    glass = sc.layers[0]
    assert glass.start == 100 and glass.material == "glass"
    assert glass.mass == pytest.approx(mat.sphere_mass("glass", 1e-3), rel=1e-12)
    assert glass.contact_coefficient == pytest.approx(mat.hertz_coefficient("glass", 1e-3, "glass", 1e-3), rel=1e-12)
    a = sc.contact_coefficients()
    # the harmonic mean across the interface is the Hertz coefficient of a steel and a glass sphere
    assert a[98] == pytest.approx(mat.hertz_coefficient("steel", 1e-3, "glass", 1e-3), rel=1e-12)
    assert sc.layers[1].contact_coefficient is None and sc.masses()[250] == 2e-6
    back = Scene.from_toml_string(sc.to_toml())
    assert back.layers[0].material is None                      # the values stand for the material
    np.testing.assert_array_equal(back.masses(), sc.masses())
    np.testing.assert_array_equal(back.contact_coefficients(), sc.contact_coefficients())
    prog = sc.converted("program")
    assert prog.layers[0].mass / prog.chain.mass == pytest.approx(glass.mass / sc.chain.mass, rel=1e-12)
    assert prog.layers[0].contact_coefficient / prog.chain.contact_coefficient == pytest.approx(
        glass.contact_coefficient / sc.chain.contact_coefficient, rel=1e-12)
    np.testing.assert_allclose(prog.converted("si").masses(), sc.masses(), rtol=1e-12)
    sim = paper_scene().with_(layers=[Layer(start=500, mass=2.0, contact_coefficient=100.0)]).similar(
        mass=3.0, contact_coefficient=1000.0, gravity=2.0)
    assert sim.layers[0].mass == 6.0 and sim.layers[0].contact_coefficient == pytest.approx(100.0 * 1000 / A)


@pytest.mark.parametrize("layers,needle", [
    ('[[layer]]\nmass = 2.0', "layer\\[0\\].from is required"),
    ('[[layer]]\nfrom = 1\nmass = 2.0', "layer\\[0\\].from"),
    ('[[layer]]\nfrom = 2.5\nmass = 2.0', "layer\\[0\\].from"),
    ('[[layer]]\nfrom = 301', "outside the chain"),
    ('[[layer]]\nfrom = 50\nmass = -1', "layer\\[0\\].mass"),
    ('[[layer]]\nfrom = 50\ndepth = 3', "unknown key layer\\[0\\].depth"),
    ('[[layer]]\nfrom = 50\n[[layer]]\nfrom = 50', "must exceed the previous"),
    ('[[layer]]\nfrom = 50\nmaterial = "glass"\nmass = 1.0', "exclusive"),
    ('[[layer]]\nfrom = 50\nmaterial = "cheese"', "layer\\[0\\].material"),
    ('[[layer]]\nfrom = 50\nmass = 1e9', "outside the supported range"),
    ('layer = 3', "array of tables"),
])
def test_bad_layers_are_refused(layers, needle):
    with pytest.raises(SceneError, match=needle):
        Scene.from_toml_string(f"{layers}\n[chain]\ngrains = 300\n")


def test_an_unresolved_layer_material_or_a_bad_layer_list_is_refused():
    with pytest.raises(SceneError, match="layer\\[0\\].mass.*glass"):
        paper_scene().with_(layers=[Layer(start=100, material="glass")])
    for bad in (None, 3, [{"from": 3}]):
        with pytest.raises(SceneError, match="layer"):
            Scene(layers=bad)
