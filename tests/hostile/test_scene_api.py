"""Hostile use of the Python scene API: materials given to the dataclasses are never silently ignored, unknown
materials are refused naming the field, and simulate() refuses what is not a Scene naming the argument."""

import pytest

from minefinder.base.errors import SceneError
from minefinder.forward import simulate
from minefinder.scene import Chain, Impurity, Scene


def test_a_chain_material_the_values_do_not_carry_is_refused_not_ignored():
    with pytest.raises(SceneError, match=r"chain.mass = 1, but chain.material = 'ptfe'.*Scene.from_dict"):
        Scene(chain=Chain(grains=100, material="ptfe"))


def test_an_impurity_material_the_values_do_not_carry_is_refused_not_ignored():
    steel = Scene.from_dict({"chain": {"grains": 100, "material": "steel"}})
    with pytest.raises(SceneError, match=r"impurity\[0\].mass = 0.5, but impurity\[0\].material = 'ptfe'"):
        Scene(chain=steel.chain, impurities=(Impurity(depth=50, count=2, mass=0.5, material="ptfe"),))
    with pytest.raises(SceneError, match=r"impurity\[0\].material needs chain.material"):
        Scene(chain=Chain(grains=100), impurities=(Impurity(depth=50, material="ptfe"),))


@pytest.mark.parametrize("make, field", [
    (lambda: Chain(material="unobtainium"), "chain.material"),
    (lambda: Chain(wall_material="unobtainium"), "chain.wall_material"),
    (lambda: Impurity(material="unobtainium"), "impurity.material"),
    (lambda: Scene.from_dict({"chain": {"grains": 100, "material": "unobtainium"}}), "chain.material"),
    (lambda: Scene.from_dict({"chain": {"grains": 100, "material": "steel"},
                              "impurity": [{"depth": 5, "material": "unobtainium"}]}), r"impurity\[0\].material"),
])
def test_an_unknown_material_is_refused_naming_the_field(make, field):
    with pytest.raises(SceneError, match=field + ": unknown material 'unobtainium'"):
        make()


def test_resolved_materials_are_accepted_the_same_way_in_both_apis():
    toml = Scene.from_dict({"chain": {"grains": 100, "material": "steel"},
                            "impurity": [{"depth": 50, "count": 2, "material": "ptfe"}]})
    again = Scene(chain=toml.chain, impurities=toml.impurities)       # the values the materials give
    assert again.chain == toml.chain and again.impurities == toml.impurities
    assert Scene.from_toml_string(toml.to_toml()).chain.mass == toml.chain.mass
    assert toml.converted("si").converted("program").chain.mass == pytest.approx(toml.chain.mass, rel=1e-12)


@pytest.mark.parametrize("bad", ["scene.toml", 42, None])
def test_simulate_refuses_what_is_not_a_scene_naming_the_argument(bad):
    with pytest.raises(SceneError, match="scene must be a Scene.*Scene.from_toml") as exc:
        simulate(bad)
    assert exc.value.parameter == "scene"
