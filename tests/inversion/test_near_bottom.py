"""Objects just above the chain's bottom, and records that end on the bottom echo's rise (:mod:`minefinder.inversion.near_bottom`).

An object twenty grains above the wall of the paper's 1000-grain chain echoes 0.45 time units before the wall,
inside the wall's own echo: it must be read within a grain and covered, with the bottom at 1000, or the
estimate must carry a severity-"warning". A record cut at the onset of the wall's echo must not read that
onset as objects. The families over depths and cut times are ``slow``.
"""

from __future__ import annotations

import numpy as np
import pytest

from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.inversion.codes import WARNING_CODES
from minefinder.scene import Impurity, paper_scene

#: Onset of the bottom's echo in the paper's 1000-grain chain at vᵢ = 0.1 (time units: 5 % of its peak).
BOTTOM_ONSET = 25.42


def _record(objects, duration=None, vi=0.1):
    """(t, v) of the paper's chain (N = 1000) with objects ``[(depth, mass), ...]`` of 5 grains."""
    sc = paper_scene(depth=None, velocity=vi).with_(impurities=[Impurity(depth=d, count=5, mass=m)
                                                                 for d, m in objects])
    if duration is not None:
        sc = sc.with_(sensor={"duration": float(duration)})
    r = simulate(sc)
    return np.asarray(r.t, float), np.asarray(r.v, float)


def _warned(est):
    return any(WARNING_CODES[c].severity == "warning" for c in est.warning_codes)


def _check_object_read(est, depth, mass):
    """The object within 1 grain and covered, of the right kind, and the bottom covering 1000, whatever the
    warnings (the issue allows a severity-"warning" instead; the paper's medium is read right everywhere)."""
    assert len(est.echoes) == 1, est.summary()
    e = est.echoes[0]
    assert abs(e.depth - depth) <= 1.0 and e.depth_interval[0] <= depth <= e.depth_interval[1], est.summary()
    assert e.reflector == ("light" if mass < 1 else "heavy"), est.summary()
    assert est.bottom is not None, est.summary()
    lo, hi = est.bottom.depth_interval
    assert lo <= 1000 <= hi and abs(est.bottom.depth - 1000) <= 2.0, est.summary()


def _check_no_phantom(est, objects=()):
    """Nothing reported but the true objects (each covered); the bottom, if read, covers 1000."""
    for e in est.echoes:
        assert any(e.depth_interval[0] <= d <= e.depth_interval[1] for d, _ in objects), est.summary()
    if est.bottom is not None:
        lo, hi = est.bottom.depth_interval
        assert lo <= 1000 <= hi, est.summary()


@pytest.mark.parametrize("medium", ["table", pytest.param("fit", marks=pytest.mark.slow)])
def test_a_light_object_24_grains_above_the_bottom_is_read_with_the_bottom(medium):
    """Mass 0.5 at 976 (its echo inside the wall's): read as a heavy object at ~1000.8 and the bottom at ~1062
    before the wall and the object were fitted together. Read right, with no severity-"warning"."""
    est = estimate(_record([(976, 0.5)]), 0.1, medium=medium)
    assert len(est.echoes) == 1, est.summary()
    e = est.echoes[0]
    assert abs(e.depth - 976) <= 1.0 and e.depth_interval[0] <= 976 <= e.depth_interval[1], est.summary()
    assert e.reflector == "light" and e.mass_ratio_interval[0] <= 0.5 <= e.mass_ratio_interval[1], est.summary()
    assert est.bottom is not None and abs(est.bottom.depth - 1000) <= 1.0, est.summary()
    assert est.bottom.depth_interval[0] <= 1000 <= est.bottom.depth_interval[1], est.summary()
    if medium == "table":
        assert not _warned(est), est.summary()


def test_a_record_cut_at_the_bottom_echos_onset_reports_no_phantom_object():
    """A pristine record ending at the wall echo's onset: its rise was read as objects at 970 and 980."""
    est = estimate(_record([], duration=BOTTOM_ONSET), 0.1, medium="table")
    assert not est.echoes, est.summary()
    _check_no_phantom(est)


def test_only_a_candidate_near_the_records_end_may_be_a_cut_wall_echo():
    from minefinder.inversion.near_bottom import TAIL_SPAN, truncated_wall_start

    t = np.linspace(0.0, 25.0, 11)
    ctx = dict(t=t, wall=lambda T: (990.0 + T - 25.0, -0.04))
    assert truncated_wall_start(ctx, 25.0 - 2 * TAIL_SPAN) is None
    assert truncated_wall_start(ctx, 25.0 - 0.5 * TAIL_SPAN) is not None
    ctx["wall"] = lambda T: (None, None)             # no bottom data: nothing to try
    assert truncated_wall_start(ctx, 25.0) is None


@pytest.mark.slow
@pytest.mark.parametrize("mass", [0.5, 2.0])
@pytest.mark.parametrize("depth", [950, 960, 970, 980])
def test_objects_20_to_50_grains_above_the_bottom_are_read_right(depth, mass):
    _check_object_read(estimate(_record([(depth, mass)]), 0.1, medium="table"), depth, mass)


@pytest.mark.slow
@pytest.mark.parametrize("cut", [0.0, 0.2, 0.5])
@pytest.mark.parametrize("objects", [(), ((900, 0.5),)])
def test_records_cut_at_or_just_after_the_bottom_echos_onset_report_no_phantoms(objects, cut):
    est = estimate(_record(list(objects), duration=BOTTOM_ONSET + cut), 0.1, medium="table")
    _check_no_phantom(est, objects)
    assert len(est.echoes) == len(objects) or _warned(est), est.summary()
