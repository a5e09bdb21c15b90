"""Every warning carries a code of :data:`WARNING_CODES` and that code's severity; the words are only for people.

An estimate's JSON gives each warning as ``{code, severity, message, echo}``; a JSON written before warnings
carried codes (``tests/inversion/data/estimate_before_codes.json``, written by that code) still loads.
"""

from __future__ import annotations

import json
import pickle
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from minefinder.base.errors import EstimateError
from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.inversion.result import (WARNING_CODES, WARNING_SEVERITIES, CodedWarning, Estimate, warning_code,
                                         warning_severity)
from minefinder.scene import Impurity, paper_scene

DATA = Path(__file__).resolve().parent / "data"


def _record(objects, vi=0.05, grains=1000, duration=30.0, exponent=2.5):
    sc = paper_scene(depth=None, velocity=vi, exponent=exponent).with_(
        chain={"grains": grains}, impurities=[Impurity(depth=d, count=5, mass=m) for d, m in objects],
        sensor={"duration": duration})
    return simulate(sc)


@pytest.fixture(scope="module")
def told_wrong():
    """The record of the old JSON: 600 grains, a heavy object (mass 5, off the table's grid) at 300, 22 time
    units, read with a vᵢ 5 % off (an echo, the bottom, a warning and a note)."""
    return estimate(_record([(300, 5.0)], grains=600, duration=22.0), 0.05 * 1.05, exponent=2.5)


def test_a_coded_warning_is_its_words_and_keeps_its_code():
    w = CodedWarning("the record differs from the table's model", "model_mismatch")
    assert w == "the record differs from the table's model" and f"warning: {w}".endswith("model")
    assert warning_code(w) == "model_mismatch" and warning_code("plain words") is None
    back = pickle.loads(pickle.dumps(w))                   # survey and calibration workers pickle results
    assert back == w and warning_code(back) == "model_mismatch"
    assert json.loads(json.dumps([w])) == [str(w)]
    at = pickle.loads(pickle.dumps(CodedWarning("object at 300.0: ...", "mass_off_grid", depth=300.0)))
    assert at.depth == 300.0 and at.code == "mass_off_grid"


def test_unknown_codes_are_refused():
    with pytest.raises(ValueError, match="unknown warning code"):
        CodedWarning("words", "no_such_code")
    assert {"vi_replaced", "bottom_unresolved", "residual_near_object", "model_mismatch"} <= set(WARNING_CODES)


def test_every_code_has_one_severity_and_a_meaning():
    """The severity is the code's, from the one table: "warning" where the answer may be wrong, "note" where it
    informs (intervals widened for the model's error, a detection floor, another grain count)."""
    assert WARNING_SEVERITIES == ("note", "warning")
    for code, kind in WARNING_CODES.items():
        assert kind.severity in WARNING_SEVERITIES and len(kind.meaning) > 20, code
        assert CodedWarning("words", code).severity == kind.severity
    assert {c for c, k in WARNING_CODES.items() if k.severity == "note"} >= {"model_mismatch", "clutter_floor",
                                                                            "count_fitted"}
    assert WARNING_CODES["vi_replaced"].severity == WARNING_CODES["uncoded"].severity == "warning"
    assert warning_severity("plain words") == "warning"


def test_codes_survive_the_estimates_copies():
    from minefinder.inversion import estimate_from_features

    est = estimate_from_features(-0.004, 9.0, 0.1)
    est = replace(est, warnings=(CodedWarning("a", "residual_near_object"), "b"))
    assert warning_code(replace(est, vi=est.vi).warnings[0]) == "residual_near_object"
    kept = replace(est, warnings=tuple(w for w in est.warnings if warning_code(w) != "residual_near_object"))
    assert kept.warnings == ("b",)
    # words without a code are a warning of code "uncoded": never a warning without a code
    assert warning_code(kept.warnings[0]) == "uncoded" and kept.severity == "warning"
    with pytest.raises(TypeError):
        replace(est, warnings=(None,))


def test_the_json_gives_each_warnings_code_severity_words_and_echo(told_wrong):
    est = told_wrong
    d = json.loads(json.dumps(est.to_dict(), allow_nan=False))
    items = {w["code"]: w for w in d["warnings"]}
    assert {"vi_replaced", "mass_off_grid"} <= set(items), est.summary()
    assert all(set(w) == {"code", "severity", "message", "echo"} for w in d["warnings"])
    assert items["vi_replaced"]["severity"] == "warning" and items["vi_replaced"]["echo"] is None
    # the off-grid mass concerns the first (only) object
    assert items["mass_off_grid"]["severity"] == "note" and items["mass_off_grid"]["echo"] == 0
    assert d["warning_messages"] == [w["message"] for w in d["warnings"]] == [str(w) for w in est.warnings]
    assert d["warning_codes"] == list(est.warning_codes) == list(dict.fromkeys(items))
    assert est.severity == "warning"


def test_an_estimate_round_trips_through_its_json(told_wrong):
    d = json.loads(json.dumps(told_wrong.to_dict(posterior=True), allow_nan=False))
    back = Estimate.from_dict(d)
    assert back.to_dict(posterior=True) == d
    assert back.echoes == told_wrong.echoes and back.bottom == told_wrong.bottom
    assert [(w.code, w.depth) for w in back.warnings] == [(w.code, w.depth) for w in told_wrong.warnings]
    assert np.array_equal(back.posterior_pdf, told_wrong.posterior_pdf)


def test_a_json_written_before_warnings_had_codes_still_loads():
    d = json.loads((DATA / "estimate_before_codes.json").read_text(encoding="utf-8"))
    assert all(isinstance(w, str) for w in d["warnings"]) and "warning_messages" not in d     # the old form
    est = Estimate.from_dict(d)
    assert [str(w) for w in est.warnings] == d["warnings"]
    assert all(w.code == "uncoded" and w.severity == "warning" for w in est.warnings)
    assert list(est.warning_codes[:len(d["warning_codes"])]) == d["warning_codes"] == ["vi_replaced"]
    assert est.depth == d["depth"] and est.echoes[0].depth_interval == tuple(d["echoes"][0]["depth_interval"])
    assert est.bottom.depth == d["bottom"]["depth"] and est.vi_source == "replaced"
    new = est.to_dict()
    assert new["warning_messages"] == d["warnings"] and [w["echo"] for w in new["warnings"]] == [None, None]
    assert Estimate.from_dict(new).to_dict() == new


def test_a_malformed_estimate_is_an_estimate_error(told_wrong):
    d = told_wrong.to_dict()
    with pytest.raises(EstimateError):
        Estimate.from_dict([d])
    with pytest.raises(EstimateError, match="no_such_code"):
        Estimate.from_dict(dict(d, warnings=[{"code": "no_such_code", "message": "x", "echo": None}]))
    with pytest.raises(EstimateError):
        Estimate.from_dict(dict(d, echoes=[{"depth": 300.0}]))
    for echo in (7, -1, 0.0, "0"):
        with pytest.raises(EstimateError, match="echo"):
            Estimate.from_dict(dict(d, warnings=[{"code": "mass_off_grid", "message": "x", "echo": echo}]))


@pytest.fixture(scope="module")
def hostile_records(told_wrong):
    """Estimates of records that make the inversion warn: a vᵢ and an exponent told wrong, a mass off the
    grid, a record ending before any echo could arrive (fitted medium)."""
    short = _record([], vi=0.1, duration=1.0)
    return {"told wrong": told_wrong,
            "exponent told wrong": estimate(_record([(350, 0.5)], exponent=3.0, duration=15.0), 0.05,
                                            exponent=2.5),
            "short, fitted medium": estimate((short.t[:100], short.v[:100]), 0.1, medium="fit")}


def _check_items(name, est):
    """Each warning of ``est`` is a CodedWarning of a known code (not "uncoded"), its JSON item that code's
    severity; returns the codes."""
    for w, item in zip(est.warnings, est.to_dict()["warnings"], strict=True):
        assert isinstance(w, CodedWarning) and w.code in WARNING_CODES and w.code != "uncoded", (name, w)
        assert item["code"] == w.code and item["severity"] == WARNING_CODES[w.code].severity, (name, item)
        assert item["echo"] is None or 0 <= item["echo"] < len(est.echoes)
    return set(est.warning_codes)


def test_every_warning_emitted_has_a_code_and_its_severity(hostile_records):
    seen = set().union(*(_check_items(name, est) for name, est in hostile_records.items()))
    # the records really made the inversion speak, in both severities
    assert {"vi_replaced", "exponent_replaced", "mass_off_grid", "nothing_searched", "search_limited"} <= seen
    assert {WARNING_CODES[c].severity for c in seen} == set(WARNING_SEVERITIES)


@pytest.mark.slow
def test_a_disordered_medium_reads_with_coded_notes():
    """3 % mass spread read in a fitted medium: the medium's own warnings (disorder, the table's stiffness, the
    clutter's floor, a fit on a strong echo's shoulder) are coded too."""
    est = estimate(simulate(paper_scene(depth=463, velocity=0.05, mass_spread=0.03, seed=11)), 0.05, exponent=2.5,
                   medium="fit")
    assert {"medium_disordered", "table_stiffness"} <= _check_items("disordered", est), est.summary()


@pytest.mark.parametrize("medium", [pytest.param("table", marks=pytest.mark.slow), "fit"])
def test_a_clean_exact_record_has_no_item_of_severity_warning(medium):
    est = estimate(_record([(450, 0.5)]), 0.05, exponent=2.5, medium=medium)
    assert len(est.echoes) == 1 and abs(est.echoes[0].depth - 450) < 0.5
    assert est.severity != "warning", est.summary()
    assert all(w.severity == "note" for w in est.warnings)
