"""The noise level of a record: the robust σ (1.4826 × median absolute deviation) and its block median.

One definition for the inversion's detection and noise model, the signal readers' trigger search and the
record figures' symlog threshold.
"""

from __future__ import annotations

import math

import numpy as np

#: Ratio of a Gaussian's σ to its median absolute deviation (``1 / Φ⁻¹(3/4)`` to four decimals).
MAD_TO_SIGMA = 1.4826


def mad_sigma(x, centre=None) -> float:
    """σ of Gaussian samples ``x`` (shape (M,)) from their median absolute deviation about ``centre``.

    Parameters
    ----------
    x : array_like, shape (M,)
        Samples (any unit; σ is in the same unit).
    centre : float or None
        The deviations are taken from this level; None: the median of ``x``.

    Returns
    -------
    float
        ``1.4826 · median|x - centre|``.
    """
    x = np.asarray(x, dtype=float)
    level = np.median(x) if centre is None else centre
    return float(MAD_TO_SIGMA * np.median(np.abs(x - level)))


def robust_sigma(residual, *, centred: bool = True, min_differences: int = 3) -> float:
    """White-noise σ of ``residual`` (shape (M,)) from the median absolute deviation of its first differences.

    The smooth echo barely changes the differences, so σ is not inflated by the signal being sought; the
    difference of two white samples has σ·√2.

    Parameters
    ----------
    residual : array_like, shape (M,)
        The record minus its model (or the record itself); σ is in its unit.
    centred : bool
        Deviations from the differences' median (True) or from zero (False: a record whose differences
        carry no drift).
    min_differences : int
        Fewer first differences than this give σ = 0 (default: at least 4 samples are needed).

    Returns
    -------
    float
        ``1.4826 · median|Δr - median Δr| / √2``, or with ``centred=False`` ``1.4826 · median|Δr| / √2``.
    """
    d = np.diff(residual)
    if d.size < min_differences:
        return 0.0
    spread = np.abs(d - np.median(d)) if centred else np.abs(d)
    return float(MAD_TO_SIGMA * np.median(spread) / math.sqrt(2.0))


def block_noise(residual, block: int = 1000, max_blocks: int = 25) -> float:
    """White-noise σ of ``residual`` (shape (M,)): the median over blocks of about ``block`` samples of
    :func:`robust_sigma`.

    The stretches an echo or the bottom dominate then do not inflate it, as they do the whole-record median
    absolute deviation once they fill a tenth of the record. At most ``max_blocks`` blocks; with fewer than 3,
    the whole record's :func:`robust_sigma`.
    """
    r = np.asarray(residual)
    nb = max(1, min(max_blocks, r.size // block))
    if nb < 3:
        return robust_sigma(r)
    return float(np.median([robust_sigma(x) for x in np.array_split(r, nb)]))
