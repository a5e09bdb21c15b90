"""The bottom's arrival between integer chain lengths: the wall's echo shifted in time on the simulated one.

A real chain has an integer number of grains, but the model's does not sit exactly on it: in a fitted medium
the record is mapped onto the table's medium with the head wave's stiffness, whose uncertainty
(σ_ln s ≈ 5e-4 under white noise of 8e-4·vᵢ) moves the wall's echo, 25 time units on, by ~T·σ_ln s/(2(n − 1)) ≈
4e-3 time units, a fifth of a grain's round trip. The wall's echo is the strongest in the record (~0.4·vᵢ) and
rings for several time units, so an integer-length model leaves a residual of a few % of it (z ≈ 90 on a
pristine record), which the sequential detection would fit as objects just above the bottom.

The model of the chain of length ``N`` is therefore ``u(t) + w(t − τ)`` with ``u`` the unbounded chain's run,
``w`` the wall's echo (``N``'s run minus ``u``; the objects in both) and ``τ`` fitted within one grain's round
trip (:func:`fit_wall_shift`); :meth:`~.simmodel.RecordModel.fine_signal` applies it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from .simfit import profile_bottom

#: Grid of the shift's search, in units of one grain's round trip on either side (then refined).
SHIFT_GRID = 21


@dataclass(frozen=True)
class WallShift:
    """The wall of the ``grains``-long chain arrives ``tau`` time units after the simulation's (positive: the
    bottom lies deeper); ``unbounded`` is the chain length whose wall echoes after the record ends."""

    grains: int
    tau: float
    unbounded: int


def fit_wall_shift(rm, v, w, objects, N, sel, per_grain: float, unbounded: int) -> tuple[float, float]:
    """The least-χ² shift of the wall's echo of the ``N``-long chain against the record.

    Parameters
    ----------
    rm : RecordModel
    v, w : ndarray, shape (M,)
        Record and inverse per-sample variance.
    objects : list of (float, float)
        (depth, mass ratio) of the objects in the model (integer depths are simulated).
    N : int
        Chain length.
    sel : ndarray of bool, shape (M,)
        Samples of the bottom's echo.
    per_grain : float
        Round-trip time of one grain at the bottom (time units): the shift is searched within ±it.
    unbounded : int
        Length of a chain with no wall echo within the record.

    Returns
    -------
    tau, chi2 : float
        The shift (time units) and the χ² over ``sel`` with it.
    """
    cfg = [(int(round(d)), m) for d, m in objects if int(round(d)) + rm.count - 1 < int(N)]
    tq = rm.t[sel]
    vv, ww = v[sel], w[sel]
    span = abs(float(per_grain))
    duration = float(tq[-1]) + span + 4 * rm.fine
    y = rm.integer_signal(cfg, N, duration)
    ref = rm.integer_signal(cfg, unbounded, duration)
    k = min(y.size, ref.size)
    wall, base = y[:k] - ref[:k], vv - rm.at(ref[:k], tq)

    def chi2(tau):
        return float(np.sum((base - rm.at(wall, tq - tau)) ** 2 * ww))

    grid = np.linspace(-span, span, SHIFT_GRID)
    values = [chi2(x) for x in grid]
    i = int(np.argmin(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    best = minimize_scalar(chi2, bounds=(lo, hi), method="bounded", options=dict(xatol=1e-3 * span))
    tau, c = (float(best.x), float(best.fun)) if best.fun < values[i] else (float(grid[i]), float(values[i]))
    return tau, c


def profile_wall(ctx, rm, v, w, objects, N0, sel, max_steps=12):
    """:func:`~.simfit.profile_bottom`, then the wall's arrival between integer lengths (:func:`fit_wall_shift`),
    set on ``rm`` for the length found.

    Returns
    -------
    N : int
        Best integer chain length.
    depth : float
        The bottom's depth (grains): ``N`` plus the shift in grains' round trips.
    sigma : float
        Its standard error from the integer profile's curvature.
    chi2 : dict
        N → χ² of every length tried; at ``N``, with the shifted wall.
    """
    rm.wall_shift = None
    N, depth, sigma, c2 = profile_bottom(rm, v, w, objects, N0, sel, max_steps=max_steps)
    per_grain = float(ctx["dT_dd"](N))
    unbounded = int(ctx["N_unbounded"])
    tau, c_shift = fit_wall_shift(rm, v, w, objects, N, sel, per_grain, unbounded)
    if c_shift < c2[N]:
        rm.wall_shift = WallShift(int(N), tau, unbounded)
        c2 = dict(c2)
        c2[N] = c_shift
        depth = N + tau / per_grain
    return N, depth, sigma, c2
