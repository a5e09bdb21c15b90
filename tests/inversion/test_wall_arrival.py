"""The bottom's arrival between integer chain lengths (:mod:`minefinder.inversion.wall_arrival`)."""

import numpy as np

from minefinder.forward.simulate import simulate
from minefinder.inversion import estimate
from minefinder.inversion.simmodel import RecordModel
from minefinder.inversion.wall_arrival import WallShift, fit_wall_shift
from minefinder.scene import paper_scene

VI = 0.1


def _model(t):
    return RecordModel(paper_scene(depth=None, velocity=VI), VI, t)


def test_a_shifted_wall_moves_only_the_chain_it_belongs_to():
    t = np.arange(0, 6.0, 0.002)
    rm = _model(t)
    y, ref = rm.integer_signal([], 120, 6.0), rm.integer_signal([], 400, 6.0)
    rm.wall_shift = WallShift(120, 0.004, 400)
    shifted = rm.fine_signal([], 120, 6.0)
    k = np.arange(y.size) * rm.fine
    assert np.allclose(shifted, ref + np.interp(k - 0.004, k, y - ref), atol=2e-5 * VI)
    assert np.array_equal(rm.fine_signal([], 121, 6.0), rm.integer_signal([], 121, 6.0))
    assert rm.with_count(3).wall_shift == rm.wall_shift


def test_the_shift_of_a_wall_a_fraction_of_a_grain_late_is_recovered():
    """A record whose wall echo is 0.004 time units late (a fifth of a grain's round trip): the shift is read
    to well within a sample, and the shifted wall fits the record to its noise."""
    t = np.arange(0, 6.0, 0.002)
    rm = _model(t)
    k = np.arange(int(round(6.0 / rm.fine)) + 1) * rm.fine
    y, ref = rm.integer_signal([], 120, 6.0), rm.integer_signal([], 400, 6.0)
    truth = np.interp(t, k, ref) + np.interp(t - 0.004, k, y - ref)
    v = truth + 1e-5 * np.random.default_rng(0).standard_normal(t.size)
    w = np.full(t.size, 1e10)
    sel = t > 3.0
    tau, chi2 = fit_wall_shift(rm, v, w, [], 120, sel, 0.02, 400)
    assert abs(tau - 0.004) < 2e-4 and chi2 / sel.sum() < 1.5


def test_a_pristine_record_in_a_fitted_medium_has_no_object_above_its_bottom():
    """A pristine 300-grain record, σ = 8e-5 (noise ``default_rng(0)``), read in the fitted medium: the head
    wave's stiffness error moves the wall's echo by a fraction of a grain, which an integer-length bottom left as
    a residual of a few % of it: a light "object" of mass 0.982 at 277.11 and "bottom_unresolved"."""
    r = simulate(paper_scene(depth=None, velocity=VI, grains=300))
    v = r.v + 8e-5 * np.random.default_rng(0).standard_normal(r.v.size)
    est = estimate((r.t, v), VI, medium="fit")
    lo, hi = est.bottom.depth_interval
    assert not est.detected and lo <= 300 <= hi
    assert "bottom_unresolved" not in est.warning_codes
