"""A hypothesis property test over generated scene TOML documents: ``simulate`` exits 0 and writes its CSV, or
exits 2 with one line and leaves nothing behind."""

from __future__ import annotations

import math
import os
import re
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
import pytest

from tests.hostile.harness import run_cli, tree, tree_diff
from tests.hostile.inputs import sim


SCHEMA = {
    "chain": ["grains", "diameter", "mass", "contact_coefficient", "exponent", "gravity", "bottom", "top_load",
              "damping", "wall_contact_coefficient", "material", "wall_material"],
    "impurity": ["depth", "count", "mass", "contact_coefficient", "host_contact_coefficient", "material", "diameter"],
    "impulse": ["velocity"],
    "sensor": ["grains", "sample_interval", "duration"],
    "solver": ["method", "dt"],
}
PLAUSIBLE = {
    "grains": st.integers(1, 300), "diameter": st.floats(1, 200), "mass": st.floats(0.1, 5),
    "contact_coefficient": st.floats(100, 10000), "exponent": st.sampled_from([2.0, 2.5, 3.0, 3.5, 4.0]),
    "gravity": st.sampled_from([0.0, 1.0, 0.5]), "bottom": st.sampled_from(["wall", "free"]),
    "top_load": st.sampled_from([0.0, 1.0, 10.0]), "damping": st.sampled_from([0.0, 0.1, 1.0]),
    "wall_contact_coefficient": st.floats(100, 10000), "material": st.sampled_from(["steel", "ptfe", "glass"]),
    "wall_material": st.sampled_from(["steel", "brass"]), "depth": st.integers(1, 300), "count": st.integers(1, 10),
    "host_contact_coefficient": st.floats(100, 10000), "velocity": st.floats(0.001, 0.5),
    "sample_interval": st.sampled_from([0.002, 0.01, 0.05]), "duration": st.sampled_from(["auto", 1.0, 5.0, 20.0]),
    "method": st.sampled_from(["auto", "verlet", "gear3", "srkn4", "gear", "bogus"]),
    "dt": st.sampled_from(["auto", 0.001, 0.005, 0.05]),
}
EXTREME_FLOAT = st.sampled_from([0.0, -0.0, -1.0, 1e308, -1e308, 5e-324, 2.2250738585072014e-308, 1e-300,
                                 math.inf, -math.inf, math.nan, 1e16, 1e-12])
EXTREME_INT = st.sampled_from([0, -1, 2 ** 63, -(2 ** 63), 10 ** 400, 10 ** 9, 10 ** 12])
WEIRD_TEXT = st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=20)
LEAF = st.one_of(EXTREME_FLOAT, EXTREME_INT, WEIRD_TEXT, st.booleans(), st.floats(allow_nan=True),
                 st.integers(-10 ** 30, 10 ** 30))
ANY_VALUE = st.recursive(LEAF, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.sampled_from(["a", "b", "grains", "x"]),
                                                                       inner, max_size=3)), max_leaves=8)


@st.composite
def scene_docs(draw):
    """A runnable small scene, then 0-4 mutations: a schema key set to a plausible, extreme or arbitrary value,
    a section dropped or replaced, an unknown key or section, deep nesting."""
    doc = {"chain": {"grains": draw(st.integers(1, 200))},
           "impulse": {"velocity": draw(st.sampled_from([0.01, 0.1, 0.3]))},
           "sensor": {"grains": [1], "sample_interval": 0.002, "duration": draw(st.sampled_from(["auto", 2.0]))}}
    if draw(st.booleans()):
        g = doc["chain"]["grains"]
        doc["impurity"] = [{"depth": max(1, g // 2), "count": 1 if g < 4 else 2, "mass": 0.5}]
    for _ in range(draw(st.integers(0, 4))):
        what = draw(st.integers(0, 19))
        section = draw(st.sampled_from(sorted(SCHEMA)))
        if what < 14:
            key = draw(st.sampled_from(SCHEMA[section]))
            kind = draw(st.integers(0, 9))
            value = (draw(PLAUSIBLE[key]) if kind < 3 and key in PLAUSIBLE else
                     draw(st.one_of(EXTREME_FLOAT, EXTREME_INT)) if kind < 8 else draw(ANY_VALUE))
            if section == "impurity":
                doc.setdefault("impurity", [{"depth": 1, "count": 1, "mass": 0.5}])[0][key] = value
            else:
                doc.setdefault(section, {})[key] = value
        elif what == 14:
            doc.pop(section, None)
        elif what == 15:
            doc[section] = draw(ANY_VALUE)
        elif what == 16:
            doc.setdefault("chain", {})[draw(WEIRD_TEXT.filter(bool))] = draw(LEAF)
        elif what == 17:
            doc[draw(st.sampled_from(["units", "extra", "Chain", "impurities"]))] = draw(ANY_VALUE)
        elif what == 18:
            doc["units"] = draw(st.sampled_from(["program", "si", "SI", ""]))
        else:
            depth = draw(st.sampled_from([10, 1000, 50_000]))
            doc.setdefault("chain", {})["grains"] = _Nested(depth)
    return doc


class _Nested:
    """A value written as ``[[[...]]]`` ``depth`` deep."""

    def __init__(self, depth):
        self.depth = depth

    def __repr__(self):
        return f"<[ x {self.depth}>"


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _toml_str(k)


def _toml_str(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_val(v) -> str:
    if isinstance(v, _Nested):
        return "[" * v.depth + "]" * v.depth
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_val(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_val(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(doc: dict) -> str:
    lines = []
    for k, v in doc.items():
        if not isinstance(v, (dict, list)) or (isinstance(v, list) and not all(isinstance(x, dict) for x in v)) \
                or not v:
            lines.append(f"{_toml_key(k)} = {_toml_val(v)}")
    for k, v in doc.items():
        if isinstance(v, dict) and v:
            lines.append(f"[{_toml_key(k)}]")
            lines += [f"{_toml_key(kk)} = {_toml_val(x)}" for kk, x in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for item in v:
                lines.append(f"[[{_toml_key(k)}]]")
                lines += [f"{_toml_key(kk)} = {_toml_val(x)}" for kk, x in item.items()]
    return "\n".join(lines) + "\n"


#: Documents of the default run (each is a ``simulate`` subprocess, about a second); ``-m slow`` adds 12
#: derandomized and 60 random ones.
DEFAULT_EXAMPLES = int(os.environ.get("MINEFINDER_HYPOTHESIS_EXAMPLES", "4"))
DERANDOMIZE = os.environ.get("MINEFINDER_HYPOTHESIS_RANDOM") is None


@settings(max_examples=DEFAULT_EXAMPLES, deadline=None, derandomize=DERANDOMIZE, database=None,
          phases=[Phase.explicit, Phase.generate], report_multiple_bugs=False,
          suppress_health_check=list(HealthCheck))
@given(doc=scene_docs())
def test_generated_scenes_run_or_fail_in_one_line(doc):
    """Any scene document: `simulate` exits 0 (and wrote its CSV), or exits 2 with one line and leaves nothing,
    within 20 s and 4 GB of address space (4 documents by default; ``-m slow`` runs 12 + 60 more)."""
    _check_generated_scene(doc)


@pytest.mark.slow
@settings(max_examples=12, deadline=None, derandomize=DERANDOMIZE, database=None,
          phases=[Phase.explicit, Phase.generate], report_multiple_bugs=False,
          suppress_health_check=list(HealthCheck))
@given(doc=scene_docs())
def test_generated_scenes_run_or_fail_in_one_line_twelve(doc):
    """The property test above on 12 derandomized documents."""
    _check_generated_scene(doc)


@pytest.mark.slow
@settings(max_examples=60, deadline=None, derandomize=False, database=None, phases=[Phase.generate],
          report_multiple_bugs=False, suppress_health_check=list(HealthCheck))
@given(doc=scene_docs())
def test_generated_scenes_run_or_fail_in_one_line_more(doc):
    """The property test above on 60 random (not derandomized) documents."""
    _check_generated_scene(doc)


def _check_generated_scene(doc):
    text = to_toml(doc)
    with tempfile.TemporaryDirectory() as d:
        Path(d, "g.toml").write_text(text, encoding="utf-8")
        before = tree(Path(d))
        r = run_cli(sim("g.toml", "out.csv"), d, timeout=20)
        after = tree(Path(d))
        where = f"\n--- scene ---\n{text[:2000]}\n--- result ---\n{r.describe()}"
        assert not r.timed_out, "no answer within 20 s" + where
        assert r.rc in (0, 2), f"exit code {r.rc}" + where
        assert "Traceback" not in r.stderr, "traceback" + where
        if r.rc == 2:
            lines = r.stderr.splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: ") and len(lines[0]) < 2000, "not one line" + where
            assert not tree_diff(before, after), f"left behind: {tree_diff(before, after)}" + where
        else:
            assert Path(d, "out.csv").is_file(), "exit 0 without the CSV" + where
            assert tree_diff(before, after, allowed=("out.csv",)) == [], where
