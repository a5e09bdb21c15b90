"""Hostile scene values: chains, durations, steps and sensors that would allocate or run for days (c2), integers
above 1e308 and extreme floats in every field, one- and two-grain free chains (c3), fields that would be
ignored and scenes without a chain (c4)."""

from __future__ import annotations

import pytest

from tests.hostile.harness import Case, check_case, params, registrar
from tests.hostile.inputs import HUGE_INT, cal, est, field_scene, scene_case, scene_with, sim

CASES: list[Case] = []
case = registrar(CASES)


HUGE_SCENES = {
    "grains-1e9": scene_with(grains=1_000_000_000, duration="1.0"),
    "grains-1e12": scene_with(grains=10 ** 12, duration="1.0"),
    "grains-1e9-auto": scene_with(grains=1_000_000_000),
    "duration-1e6": scene_with(duration="1e6"),
    "duration-1e7-coarse-samples": scene_with(sensor="grains = [1]\nsample_interval = 1e4\nduration = 1e7"),
    "sample-interval-1e-9": scene_with(sensor="grains = [1]\nsample_interval = 1e-9\nduration = \"auto\""),
    "dt-1e-12": scene_with(solver="method = \"srkn4\"\ndt = 1e-12"),
    "dt-1e-9-verlet": scene_with(solver="method = \"verlet\"\ndt = 1e-9"),
    "many-sensors": scene_with(grains=2_000_000, sensor="grains = [1, 2000000]\nsample_interval = 1e-6\n"
                                                        "duration = 1000.0"),
}
for _name, _text in HUGE_SCENES.items():
    case("c2", f"scene-{_name}", scene_case(_text), slow=_name in ("grains-1e9-auto", "dt-1e-9-verlet", "many-sensors"))
case("c2", "scene-snapshot-interval-1e-6",      # every step of 20 000 grains: > 1 GB of snapshots
     scene_case(scene_with(grains=20000, duration="30.0"),
                 lambda: sim("hostile.toml", "out.csv", "--snapshots", "snap.npz", "--snapshot-interval", "1e-6"),
                 timeout=30))
case("c2", "units-grains-1e12", scene_case(scene_with(grains=10 ** 12, duration="1.0"),
                                            lambda: ["units", "hostile.toml", "--json"], expect="error_or_ok"))


HUGE_INT_FIELDS = [("chain", k) for k in ("grains", "diameter", "mass", "contact_coefficient", "exponent",
                                          "gravity", "top_load", "damping", "wall_contact_coefficient")] + \
                  [("impurity", k) for k in ("depth", "count", "mass", "contact_coefficient")] + \
                  [("impulse", "velocity"), ("sensor", "sample_interval"), ("sensor", "duration"),
                   ("solver", "dt")]
_DEFAULT_HUGE_INT = {("chain", "grains"), ("chain", "mass"), ("chain", "exponent"), ("chain", "gravity"),
                     ("impurity", "depth"), ("impulse", "velocity"), ("sensor", "duration"), ("solver", "dt")}
for _sec, _key in HUGE_INT_FIELDS:
    case("c3", f"scene-int-above-1e308-{_sec}.{_key}",
         scene_case(field_scene(_sec, _key, str(HUGE_INT)), contains=(_key,)),
         slow=(_sec, _key) not in _DEFAULT_HUGE_INT)
case("c3", "scene-int-above-1e308-sensor.grains",
     scene_case(field_scene("sensor", "grains", f"[1, {HUGE_INT}]"), contains=("grains",)))
case("c3", "units-int-above-1e308-chain.mass",
     scene_case(field_scene("chain", "mass", str(HUGE_INT)), lambda: ["units", "hostile.toml"],
                 contains=("mass",)), slow=True)

EXTREME_FLOATS = [("chain", "mass", "1e308"), ("chain", "mass", "5e-324"), ("chain", "contact_coefficient", "1e308"),
                  ("chain", "contact_coefficient", "5e-324"), ("chain", "gravity", "1e308"),
                  ("chain", "gravity", "5e-324"), ("chain", "exponent", "1e308"),
                  ("chain", "top_load", "1e308"), ("chain", "damping", "1e308"),
                  ("chain", "wall_contact_coefficient", "5e-324"), ("impurity", "mass", "1e308"),
                  ("impurity", "mass", "5e-324"), ("impulse", "velocity", "1e308"),
                  ("impulse", "velocity", "5e-324"), ("solver", "dt", "1e-308"), ("sensor", "sample_interval", "5e-324")]
_DEFAULT_EXTREME = {("chain", "mass", "1e308"), ("chain", "mass", "5e-324"), ("chain", "contact_coefficient", "5e-324"),
                    ("chain", "gravity", "5e-324"), ("chain", "exponent", "1e308"), ("chain", "top_load", "1e308"),
                    ("impulse", "velocity", "5e-324"), ("solver", "dt", "1e-308"),
                    ("chain", "wall_contact_coefficient", "5e-324")}
for _sec, _key, _val in EXTREME_FLOATS:
    case("c3", f"scene-extreme-{_sec}.{_key}={_val}", scene_case(field_scene(_sec, _key, _val), contains=(_key,)),
         slow=(_sec, _key, _val) not in _DEFAULT_EXTREME)


case("c3", "scene-one-grain-free-bottom",
     scene_case(scene_with(grains=1, chain='gravity = 0.0\nbottom = "free"', duration="1.0"), expect="error_or_ok",
                 allow=("out.csv",)))
case("c3", "scene-two-grains-free-bottom",
     scene_case(scene_with(grains=2, chain='gravity = 0.0\nbottom = "free"', duration="1.0"), expect="error_or_ok",
                 allow=("out.csv",)))


IGNORED_SCENES = {
    "impurity-material-without-chain-material": scene_with(impurity='depth = 80\ncount = 5\nmaterial = "ptfe"'),
    "impurity-diameter-without-material": scene_with(impurity="depth = 80\ncount = 5\nmass = 0.5\ndiameter = 50.0"),
    "wall-material-without-chain-material": scene_with(chain='wall_material = "steel"'),
    "impurity-material-beside-mass": scene_with(impurity='depth = 80\ncount = 5\nmass = 0.5\nmaterial = "ptfe"'),
}
for _name, _text in IGNORED_SCENES.items():
    _field = "diameter" if _name.startswith("impurity-diameter") else "material"
    case("c4", f"scene-ignored-{_name}-simulate", scene_case(_text, contains=(_field,)))
    case("c4", f"scene-ignored-{_name}-units", scene_case(_text, lambda: ["units", "hostile.toml"],
                                                           contains=(_field,)),
         slow=not _name.startswith("impurity-material-without"))

EMPTY_SCENES = {"empty": "", "only-units": 'units = "program"\n', "only-impulse": "[impulse]\nvelocity = 0.1\n",
                "only-comments": "# a scene\n\n# nothing here\n"}
for _name, _text in EMPTY_SCENES.items():
    case("c4", f"scene-{_name}-simulate", scene_case(_text, contains=("chain",)),
         slow=_name in ("only-comments", "only-units"))
case("c4", "scene-empty-units", scene_case("", lambda: ["units", "hostile.toml"], contains=("chain",)))
case("c4", "scene-empty-calibrate", scene_case("", lambda: cal("--scene", "hostile.toml", "--out", "t2.npz"),
                                                contains=("chain",)))
case("c4", "scene-empty-estimate", scene_case("", lambda: est("sig.csv", "--scene", "hostile.toml"),
                                               contains=("chain",)))


@pytest.mark.parametrize("c", params(CASES))
def test_hostile(c: Case, tmp_path, assets, request):
    check_case(c, tmp_path, assets, request)
