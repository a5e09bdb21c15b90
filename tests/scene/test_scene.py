"""Scene schema: the TOML contract, validation messages, round trips."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from minefinder.base.errors import SceneError
from minefinder.scene import Chain, Impurity, Scene, paper_scene

EXAMPLE = """
[chain]
grains = 1000
diameter = 100.0
mass = 1.0
contact_coefficient = 5657.0
exponent = 2.5
gravity = 1.0
bottom = "wall"

[[impurity]]
depth = 500
count = 5
mass = 0.5

[impulse]
velocity = 0.1

[sensor]
grains = [1]
sample_interval = 0.002
duration = 30.0

[solver]
method = "auto"
dt = "auto"
"""


def test_contract_example_parses():
    sc = Scene.from_toml_string(EXAMPLE)
    assert sc.chain.grains == 1000 and sc.chain.exponent == 2.5
    assert sc.impurities == (Impurity(depth=500, count=5, mass=0.5),)
    assert sc.impulse.velocity == 0.1 and sc.sensor.duration == 30.0 and sc.solver.method == "auto"


def test_optional_sections_default():
    sc = Scene.from_toml_string("[chain]\n[impulse]\nvelocity = 0.05\n")
    assert sc.chain == Chain() and sc.impurities == () and sc.chain.damping == 0.0


@pytest.mark.parametrize("text", ["", "# nothing\n", 'units = "program"\n', "[impulse]\nvelocity = 0.05\n"])
def test_a_scene_needs_a_chain_section(text):
    with pytest.raises(SceneError, match=r"\[chain\]"):
        Scene.from_toml_string(text)


@pytest.mark.parametrize("text,field", [
    ("[chain]\nmass = 0.0", "chain.mass"),
    ("[chain]\nmass = -1.0", "chain.mass"),
    ("[chain]\nexponent = 1.5", "chain.exponent"),
    ("[chain]\ngrains = 0", "chain.grains"),
    ("[chain]\ngrains = 2.5", "chain.grains"),
    ("[chain]\ngrains = \"many\"", "chain.grains"),
    ("[chain]\nbottom = \"sand\"", "chain.bottom"),
    ("[chain]\ngravity = -1.0", "chain.gravity"),
    ("[chain]\nbottom = \"free\"", "chain.bottom"),
    ("[chain]\ncolour = 1", "chain.colour"),
    ("[chian]\ngrains = 3", "chian"),
    ("[[impurity]]\ndepth = 999\ncount = 5\nmass = 0.5", "impurity[0]"),
    ("[[impurity]]\ndepth = 0", "impurity[0].depth"),
    ("[[impurity]]\nmass = 0", "impurity[0].mass"),
    ("[[impurity]]\ndepth = 10\n[[impurity]]\ndepth = 12", "impurity[1]"),
    ("[impulse]\nvelocity = 0", "impulse.velocity"),
    ("[impulse]\nvelocity = nan", "impulse.velocity"),
    ("[sensor]\nduration = -1.0", "sensor.duration"),
    ("[sensor]\nduration = \"later\"", "sensor.duration"),
    ("[sensor]\ngrains = []", "sensor.grains"),
    ("[sensor]\ngrains = [1001]", "sensor.grains"),
    ("[sensor]\nsample_interval = 0", "sensor.sample_interval"),
    ("[solver]\nmethod = \"euler\"", "solver.method"),
    ("[solver]\ndt = -0.1", "solver.dt"),
    ("[chain]\ngravity = 0.0\n[sensor]\nduration = \"auto\"", "sensor.duration"),
    ("not toml at all [", "TOML"),
])
def test_bad_scenes_name_the_field(text, field):
    with pytest.raises(SceneError) as exc:
        Scene.from_toml_string(text if "[chain]" in text else "[chain]\n" + text)
    msg = str(exc.value)
    assert field in msg and "\n" not in msg


def test_missing_file(tmp_path):
    with pytest.raises(SceneError, match="does not exist"):
        Scene.from_toml(tmp_path / "none.toml")
    with pytest.raises(SceneError, match="not a file"):
        Scene.from_toml(tmp_path)


@settings(max_examples=40, deadline=None)
@given(grains=st.integers(10, 5000), exponent=st.floats(2.0, 5.0), vi=st.floats(1e-9, 2.0),
       depth=st.integers(1, 5), duration=st.one_of(st.just("auto"), st.floats(0.01, 100.0)))
def test_toml_round_trip(grains, exponent, vi, depth, duration):
    sc = paper_scene(depth=None, velocity=vi, exponent=exponent).with_(
        chain={"grains": grains, "top_load": 0.5}, impurities=[Impurity(depth=depth, count=3, mass=0.7)],
        sensor={"duration": duration, "grains": (1, 3)}, solver={"method": "verlet", "dt": 1e-4})
    assert Scene.from_toml_string(sc.to_toml()) == sc


def test_method_aliases():
    sc = Scene.from_toml_string('[chain]\n[solver]\nmethod = "blanes-moan"')
    assert sc.solver.method == "srkn4"
