"""Quantiles and z values shared by the fits, the intervals of the estimates and the figures.

One definition each, so a 90 % interval means the same number everywhere. scipy is imported only when a
quantile is computed (the command line's registration must not load it).
"""

from __future__ import annotations

import math

#: Two-sided 90 % standard-normal quantile, ``scipy.stats.norm.ppf(0.95)`` (a literal so that importing it
#: loads no scipy; a test compares it with scipy): the half-width of a 90 % interval in standard deviations.
Z90: float = 1.6448536269514722

#: :data:`Z90` to four decimals (1.6449), the value the multi-echo and sequential inversions were tuned and
#: tested with; kept so their reported intervals do not move.
Z90_4DP: float = round(Z90, 4)


def t_quantile(confidence: float, dof) -> float:
    """Two-sided Student-t quantile: ``t`` with ``P(|T| <= t) = confidence`` for ``dof`` degrees of freedom.

    Parameters
    ----------
    confidence : float
        Coverage of the interval, in (0, 1) (e.g. 0.95).
    dof : int or None
        Degrees of freedom.

    Returns
    -------
    float
        The quantile; NaN when ``dof`` is None or not positive (no interval can be given).
    """
    if not dof or dof <= 0:
        return math.nan
    from scipy import stats

    return float(stats.t.ppf(0.5 + 0.5 * confidence, dof))
