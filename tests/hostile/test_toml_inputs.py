"""Hostile TOML documents (scenes and specs): nesting 100 000 deep (c3), a byte-order mark, newlines in keys
and 5 MB values (c5: accepted, or refused with one short line that shows the key)."""

from __future__ import annotations

import pytest

from tests.hostile.harness import Case, Call, check_case, params, registrar
from tests.hostile.inputs import BIG_TEXT, SCENE, TINY_SPEC, base, cal, est, scene_case, sim, write

CASES: list[Case] = []
case = registrar(CASES)


DEEP = 100_000
NESTED = {
    "array": "[chain]\ngrains = " + "[" * DEEP + "]" * DEEP + "\n",
    "inline-table": "x = " + "{a = " * DEEP + "1" + "}" * DEEP + "\n",
}
for _kind, _text in NESTED.items():
    for _slot, _fn in {"simulate": lambda: sim("hostile.toml"), "units": lambda: ["units", "hostile.toml"],
                       "calibrate-spec": lambda: cal("--spec", "hostile.toml", "--out", "t2.npz"),
                       "estimate-scene": lambda: est("sig.csv", "--scene", "hostile.toml")}.items():
        if _kind == "inline-table" and _slot not in ("simulate", "calibrate-spec"):
            continue
        case("c3", f"nested-{_kind}-100000-{_slot}", scene_case(_text, _fn, contains=("hostile.toml",)),
             slow=(_kind, _slot) not in {("array", "simulate"), ("array", "calibrate-spec"),
                                         ("inline-table", "simulate")})


def _bom_case(make_args, text=SCENE, name="bom.toml", allow=()):
    def setup(d, a, fx):
        base(d, a)
        write(d, name, "\ufeff" + text)
        return Call(make_args(), expect="ok", allow=allow, timeout=40)
    return setup


case("c5", "bom-scene-simulate", _bom_case(lambda: sim("bom.toml"), allow=("out.csv",)))
case("c5", "bom-scene-units", _bom_case(lambda: ["units", "bom.toml"]))
case("c5", "bom-scene-estimate", _bom_case(lambda: est("sig.csv", "--scene", "bom.toml")))
case("c5", "bom-spec-calibrate", _bom_case(lambda: cal("--spec", "bom.toml", "--out", "t2.npz"), text=TINY_SPEC,
                                           allow=("t2.npz",)))


NEWLINE_KEYS = {
    "chain-key": ('[chain]\ngrains = 200\n"gra\\nins" = 5\n', lambda: sim("hostile.toml"), "ins"),
    "section": ('["cha\\nin"]\ngrains = 200\n', lambda: sim("hostile.toml"), "in"),
    "spec-key": ('[calibration]\n"v\\ni" = [0.1]\n', lambda: cal("--spec", "hostile.toml", "--out", "t2.npz"), "i"),
    "impurity-key": ('[chain]\ngrains = 200\n[[impurity]]\ndepth = 5\n"ma\\nss" = 0.5\n', lambda: sim("hostile.toml"),
                     "ss"),
}
for _name, (_text, _fn, _tail) in NEWLINE_KEYS.items():
    # the whole key must be shown (escaped), not cut at the newline
    case("c5", f"newline-in-key-{_name}", scene_case(_text, _fn, contains=("\\n" + _tail,)))


_X = "x" * BIG_TEXT
HUGE_VALUES = {
    "chain-bottom": (f'[chain]\ngrains = 200\nbottom = "{_X}"\n', lambda: sim("hostile.toml")),
    "solver-method": (f'[chain]\ngrains = 200\n[solver]\nmethod = "{_X}"\n', lambda: sim("hostile.toml")),
    "units": (f'units = "{_X}"\n[chain]\ngrains = 200\n', lambda: sim("hostile.toml")),
    "sensor-duration": (f'[chain]\ngrains = 200\n[sensor]\nduration = "{_X}"\n', lambda: sim("hostile.toml")),
    "unknown-key": (f'[chain]\ngrains = 200\n{_X} = 1\n', lambda: sim("hostile.toml")),
    "unknown-section": (f'[{_X}]\na = 1\n', lambda: sim("hostile.toml")),
    "spec-solver-method": (f'[calibration]\ndepths = [20, 40]\nsolver = {{ method = "{_X}" }}\n[scene.chain]\n'
                           'grains = 100\n',
                           lambda: cal("--spec", "hostile.toml", "--out", "t2.npz")),
    "material": (f'[chain]\ngrains = 200\nmaterial = "{_X}"\n', lambda: sim("hostile.toml")),
}
for _name, (_text, _fn) in HUGE_VALUES.items():
    case("c5", f"huge-value-truncated-{_name}", scene_case(_text, _fn),
         slow=_name not in ("chain-bottom", "unknown-key", "units", "spec-solver-method"))


@pytest.mark.parametrize("c", params(CASES))
def test_hostile(c: Case, tmp_path, assets, request):
    check_case(c, tmp_path, assets, request)
