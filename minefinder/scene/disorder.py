"""Disordered chains: per-grain mass factors and per-contact Hertz-coefficient factors drawn from a seed.

A chain with ``mass_spread`` or ``diameter_spread`` > 0 draws, with :func:`numpy.random.default_rng` (``seed``),

* grain masses ``m_i = m · (1 + mass_spread · u_i) · (D_i / D)³`` (grains of one material weigh ∝ D³),
* grain diameters ``D_i = D · (1 + diameter_spread · w_i)``,

with ``u_i, w_i`` i.i.d. of unit scale: ``"uniform"`` on [-1, 1] (the spread is the half-width, "±spread"), or
``"normal"`` standard normal truncated at ±2 (the spread is the standard deviation before truncation; the
truncation keeps every mass and diameter positive for spreads below 0.5). Masses are drawn first, then
diameters, so two chains of one seed that differ only in ``diameter_spread`` share their mass draws.

The contact coefficient follows the paper's Eq. (2), ``a ∝ √R_eff`` with ``1/R_eff = 1/R_1 + 1/R_2`` (a
sphere on the flat wall: ``R_eff = R_N``), scaled so the ordered chain keeps ``a`` exactly:
``a_k = a · √(R_eff,k / R_eff,0)`` with ``R_eff,0 = D/4`` between grains and ``D/2`` at the wall.
"""

from __future__ import annotations

import numpy as np

#: Distributions of the relative spreads.
DISTRIBUTIONS = ("uniform", "normal")
#: A normal draw is truncated (redrawn) beyond this many standard deviations.
NORMAL_TRUNCATION = 2.0


def _unit_draws(rng, n: int, distribution: str) -> np.ndarray:
    if distribution == "uniform":
        return rng.uniform(-1.0, 1.0, n)
    x = rng.standard_normal(n)
    bad = np.abs(x) > NORMAL_TRUNCATION
    while bad.any():
        x[bad] = rng.standard_normal(int(bad.sum()))
        bad = np.abs(x) > NORMAL_TRUNCATION
    return x


def disorder_factors(chain) -> tuple[np.ndarray, np.ndarray]:
    """Per-grain mass factors and per-contact coefficient factors of a disordered chain.

    Parameters
    ----------
    chain : minefinder.scene.Chain
        Its ``grains`` N (grain 1 on top; contact N is the wall's), ``mass_spread``, ``diameter_spread``
        (relative, >= 0, < 0.5), ``distribution`` ("uniform" or "normal") and ``seed``.

    Returns
    -------
    mass_factor, coefficient_factor : ndarray, shape (N,)
        Multiply the ordered chain's masses and contact coefficients.
    """
    n_grains, mass_spread, diameter_spread = chain.grains, chain.mass_spread, chain.diameter_spread
    distribution = chain.distribution
    rng = np.random.default_rng(chain.seed)
    mass_u = _unit_draws(rng, n_grains, distribution)
    diam_u = _unit_draws(rng, n_grains, distribution)
    mass_factor = 1.0 + mass_spread * mass_u
    coef_factor = np.ones(n_grains)
    if diameter_spread > 0:
        d = 1.0 + diameter_spread * diam_u
        mass_factor = mass_factor * d**3
        r = 0.5 * d                                        # radii in units of the nominal diameter
        r_eff = np.empty(n_grains)
        r_eff[:-1] = r[:-1] * r[1:] / (r[:-1] + r[1:])
        r_eff[-1] = r[-1]
        r0 = np.full(n_grains, 0.25)
        r0[-1] = 0.5
        coef_factor = np.sqrt(r_eff / r0)
    return mass_factor, coef_factor
