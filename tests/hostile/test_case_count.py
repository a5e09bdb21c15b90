"""The hostile-input cases, counted over every module that holds them."""

from __future__ import annotations

from tests.hostile import (test_calibrate_inputs, test_estimate_inputs, test_input_files, test_numerics,
                           test_outputs, test_scene_inputs, test_signal_inputs, test_table_inputs, test_toml_inputs)

CASE_MODULES = (test_outputs, test_input_files, test_scene_inputs, test_toml_inputs, test_table_inputs,
                test_signal_inputs, test_estimate_inputs, test_calibrate_inputs, test_numerics)


def test_case_count():
    """The issue asks for at least 100 cases, over every class."""
    cases = [c for module in CASE_MODULES for c in module.CASES]
    by = {}
    for c in cases:
        by[c.cls] = by.get(c.cls, 0) + 1
    assert len(cases) >= 100 and set(by) == {"c1", "c2", "c3", "c4", "c5"}, by
    ids = [f"{c.cls}-{c.name}" for c in cases]
    assert len(set(ids)) == len(ids), sorted({i for i in ids if ids.count(i) > 1})
