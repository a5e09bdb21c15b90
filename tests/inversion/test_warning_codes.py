"""Warnings that code acts on carry a code; their words are only for people."""

from __future__ import annotations

import json
import pickle
from dataclasses import replace

import pytest

from minefinder.inversion.result import WARNING_CODES, CodedWarning, warning_code


def test_a_coded_warning_is_its_words_and_keeps_its_code():
    w = CodedWarning("the record differs from the table's model", "model_mismatch")
    assert w == "the record differs from the table's model" and f"warning: {w}".endswith("model")
    assert warning_code(w) == "model_mismatch" and warning_code("plain words") is None
    back = pickle.loads(pickle.dumps(w))                   # survey and calibration workers pickle results
    assert back == w and warning_code(back) == "model_mismatch"
    assert json.loads(json.dumps([w])) == [str(w)]


def test_unknown_codes_are_refused():
    with pytest.raises(ValueError, match="unknown warning code"):
        CodedWarning("words", "no_such_code")
    assert {"vi_replaced", "bottom_unresolved", "residual_near_object", "model_mismatch"} <= set(WARNING_CODES)


def test_codes_survive_the_estimates_copies():
    from minefinder.inversion import estimate_from_features

    est = estimate_from_features(-0.004, 9.0, 0.1)
    est = replace(est, warnings=(CodedWarning("a", "residual_near_object"), "b"))
    assert warning_code(replace(est, vi=est.vi).warnings[0]) == "residual_near_object"
    kept = replace(est, warnings=tuple(w for w in est.warnings if warning_code(w) != "residual_near_object"))
    assert kept.warnings == ("b",)
