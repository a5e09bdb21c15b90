"""Records on which the inversion used to give a confident wrong answer: each must now read right within its
interval, or say (by a warning code, never by its words) that it could not."""

from __future__ import annotations

import numpy as np
import pytest

from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.scene import Impurity, paper_scene


def _record(objects, vi=0.1, grains=1000, duration=30.0, exponent=2.5, count=5, **chain):
    """(t, v) of the paper's medium with objects ``[(depth, mass), ...]`` of ``count`` grains."""
    sc = paper_scene(depth=None, velocity=vi, exponent=exponent).with_(
        chain={"grains": int(grains), **chain}, sensor={"duration": float(duration)},
        impurities=[Impurity(depth=d, count=count, mass=m) for d, m in objects])
    r = simulate(sc)
    return np.asarray(r.t, float), np.asarray(r.v, float)


@pytest.fixture(scope="module")
def vi_record():
    """vᵢ = 0.1, a light object at 157, 10 time units."""
    return _record([(157, 0.5)], vi=0.1, duration=10.0)


@pytest.mark.parametrize("medium", ["fit", "table"])
def test_a_contradicted_vi_is_replaced_with_a_coded_warning(vi_record, medium):
    est = estimate(vi_record, 0.2, medium=medium)
    assert abs(est.vi - 0.1) < 1e-3
    assert est.vi_source == "replaced"
    assert "vi_replaced" in est.warning_codes
    assert "vi_replaced" in est.to_dict()["warning_codes"]
    assert [round(e.depth) for e in est.echoes] == [157]


def test_a_vi_the_head_wave_agrees_with_stays_given_and_none_is_fitted(vi_record):
    given = estimate(vi_record, 0.1, medium="fit")
    assert given.vi_source == "given" and "vi_replaced" not in given.warning_codes
    fitted = estimate(vi_record, None, medium="table")
    # 10 time units: only the search's reach is worth saying
    assert fitted.vi_source == "fitted" and set(fitted.warning_codes) <= {"search_limited"}


@pytest.mark.parametrize("medium", ["fit", "table"])
def test_a_dc_offset_does_not_hide_an_echo(medium):
    """A constant offset of 1 % of vᵢ (no trigger, no pre-trigger samples) beside an echo of 0.14·vᵢ: the
    baseline is part of the record's model, estimated and removed."""
    t, v = _record([(300, 0.5)], vi=0.1, duration=20.0)
    est = estimate((t, v + 1e-3), None, medium=medium)
    assert len(est.echoes) == 1, est.summary()
    e = est.echoes[0]
    assert abs(e.depth - 300) < 0.5 and e.depth_interval[0] <= 300 <= e.depth_interval[1], est.summary()
    assert e.reflector == "light" and abs(est.vi - 0.1) < 1e-4


def test_depth_boxes_keep_objects_and_their_blends_apart():
    from minefinder.inversion.refine import depth_boxes

    lo, hi = depth_boxes([100.0, 106.0, 140.5], 5, 1000)
    assert lo[0] == 1.0 and hi[-1] == 1000 - 5 - 1
    for j in range(2):
        # the deepest choice of one object, blended up to floor(d) + 1, still ends above the next one's box
        assert np.floor(hi[j]) + 1 + 5 <= np.floor(lo[j + 1])
    assert all(a <= d <= b for a, d, b in zip(lo, [100.0, 106.0, 140.5], hi))


def test_refining_objects_closer_than_their_length_neither_overlaps_nor_names_a_missing_flag(vi_record):
    """Two objects within one object's length (what a long object read as several gives) are refined as one;
    the old refinement stopped with "the refinement left the modelled media", naming ``--estimate``."""
    from dataclasses import replace

    from minefinder.inversion.refine import refine
    from minefinder.tables import load_default_table

    est = estimate(vi_record, 0.1, medium="table")
    e = est.echoes[0]
    close = replace(est, echoes=(e, replace(e, depth=e.depth + 3.0)))
    ref = refine(vi_record, close, table_scene=load_default_table(2.5).base_scene, max_evaluations=2)
    assert len(ref.depths) == 1 and abs(ref.depths[0] - 157) < 1.0


@pytest.mark.parametrize("medium", [pytest.param("table", marks=pytest.mark.slow), "fit"])
def test_a_very_heavy_object_is_not_taken_for_the_bottom(medium):
    """Mass 20 at 500 reflects almost like a wall; the record holds what a wall's echo lacks (the object's
    own recoil and what it transmits), so the object fits it far better than the bottom does."""
    t, v = _record([(500, 20.0)], vi=0.05)
    est = estimate((t, v), 0.05, medium=medium)
    assert len(est.echoes) == 1, est.summary()
    e = est.echoes[0]
    assert e.reflector == "heavy" and e.depth_interval[0] <= 500 <= e.depth_interval[1], est.summary()
    assert abs(e.depth - 500) < 0.5 and e.mass_ratio_interval[0] <= 20 <= e.mass_ratio_interval[1]
    assert est.bottom is None or est.bottom.depth > 990, est.summary()


@pytest.mark.parametrize("case", [pytest.param("light 993", marks=pytest.mark.slow),
                                  pytest.param("heavy 996", marks=pytest.mark.slow), "wall x10",
                                  pytest.param("wall x0.1", marks=pytest.mark.slow)])
def test_the_bottom_is_covered_or_said_to_be_unresolved(case):
    """Objects on or just above the wall of a 1000-grain chain, and walls ten times stiffer or softer than the
    grains (the wall's stiffness is an unknown of the model): the bottom's interval covers the truth, and an
    object reported is right within its interval, unless the estimate says it could not separate them."""
    kind, what = case.split()
    chain, objects = {}, []
    if kind == "wall":
        chain["wall_contact_coefficient"] = 5657.0 * float(what[1:])
    else:
        objects = [(int(what), 0.5 if kind == "light" else 2.0)]
    t, v = _record(objects, vi=0.05, **chain)
    est = estimate((t, v), 0.05, medium="table")
    assert est.bottom is not None, est.summary()
    lo, hi = est.bottom.depth_interval
    assert lo <= 1000 <= hi, est.summary()
    unresolved = "bottom_unresolved" in est.warning_codes
    for e in est.echoes:
        covered = any(e.depth_interval[0] <= d <= e.depth_interval[1] for d, _ in objects)
        assert covered or unresolved, est.summary()
    assert not objects or est.echoes or unresolved, est.summary()


@pytest.mark.slow
def test_a_long_object_under_a_given_exponent_3_is_read_without_an_error():
    """n = 3, a 40-grain object (the table's objects have 5): the estimate in the fitted medium, with the
    refinement it calls for, ends with an answer, not with an overlap error naming a flag that does not exist;
    what it reports about the object is within its interval or doubted."""
    from minefinder.inversion import estimate_record

    t, v = _record([(400, 0.5)], vi=0.1, exponent=3.0, count=40)
    est = estimate_record((t, v), 0.1, exponent=3.0, medium_model="fit").estimate
    assert est.echoes, est.summary()
    assert all(e.depth_interval[0] <= 439 and e.depth_interval[1] >= 400 for e in est.echoes) or est.warnings
