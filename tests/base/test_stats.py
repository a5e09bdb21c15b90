"""Tests of minefinder.base.stats and minefinder.base.peaks: the shared quantiles and the parabolic vertex."""

import math

import numpy as np
import pytest
from scipy import stats

from minefinder.base.peaks import parabolic_vertex
from minefinder.base.stats import Z90, Z90_4DP, t_quantile


def test_z90_is_scipys_two_sided_90_percent_quantile():
    assert Z90 == float(stats.norm.ppf(0.95))
    assert Z90_4DP == 1.6449


@pytest.mark.parametrize("confidence, dof", [(0.95, 1), (0.95, 7), (0.9, 30), (0.5, 3)])
def test_t_quantile_is_the_two_sided_student_quantile(confidence, dof):
    q = t_quantile(confidence, dof)
    assert stats.t.cdf(q, dof) - stats.t.cdf(-q, dof) == pytest.approx(confidence, rel=1e-12)


@pytest.mark.parametrize("dof", [0, -2, None])
def test_t_quantile_without_degrees_of_freedom_is_nan(dof):
    assert math.isnan(t_quantile(0.95, dof))


def test_parabolic_vertex_of_a_sampled_parabola():
    """Three samples of y = 2 - 3·(x - 0.3)² give the vertex (0.3, 2) to rounding."""
    y = [2.0 - 3.0 * (x - 0.3) ** 2 for x in (-1.0, 0.0, 1.0)]
    off, value = parabolic_vertex(*y)
    assert off == pytest.approx(0.3, abs=1e-12) and value == pytest.approx(2.0, abs=1e-12)
    off, value = parabolic_vertex(*[-v for v in y])              # a minimum: same place, negated value
    assert off == pytest.approx(0.3, abs=1e-12) and value == pytest.approx(-2.0, abs=1e-12)


def test_parabolic_vertex_clips_skips_flat_and_keeps_maxima_only_when_asked():
    assert parabolic_vertex(1.0, 1.0, 1.0) == (0.0, 1.0)          # flat: the middle sample
    far = [-(x - 3.0) ** 2 for x in (-1.0, 0.0, 1.0)]             # vertex 3 steps away
    assert parabolic_vertex(*far)[0] == 1.0
    assert parabolic_vertex(*far, clip=None)[0] == pytest.approx(3.0)
    y0, y1, y2 = np.array([0.0, 2.0, np.nan]), np.array([1.0, 1.0, 1.0]), np.array([0.5, 3.0, 0.0])
    off, value = parabolic_vertex(y0, y1, y2, maxima_only=True)   # a maximum, a minimum, a missing neighbour
    assert off[0] == pytest.approx(1.0 / 6.0) and list(off[1:]) == [0.0, 0.0] and list(value[1:]) == [1.0, 1.0]
