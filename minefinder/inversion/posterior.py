"""The posterior over (depth, mass ratio) given an echo's fitted arrival time and amplitude."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Relative model error of the interpolated echo amplitude (calibration grid, count and vᵢ interpolation).
AMPLITUDE_MODEL_ERROR = 0.03
#: Model error of the interpolated arrival time (time units), from leave-one-out tests on the tables.
TIME_MODEL_ERROR = 1.5e-3
#: Quantiles reported: the 90 % interval and the median.
QUANTILES = (0.05, 0.5, 0.95)


def quantiles(x, pdf, qs=QUANTILES) -> list[float]:
    """Quantiles ``qs`` of the density ``pdf`` sampled on the ascending grid ``x`` (both shape (K,))."""
    c = np.cumsum(pdf)
    c = c / c[-1]
    return [float(np.interp(q, c, x)) for q in qs]


@dataclass(frozen=True)
class Posterior:
    """Joint posterior on a (depth, mass-ratio) grid: flat prior in depth, log-flat in mass.

    Attributes
    ----------
    depths : ndarray, shape (K,)
        Depth grid (grains).
    masses : ndarray, shape (L,)
        Mass-ratio grid (geometric).
    pdf : ndarray, shape (K, L)
        Unnormalised joint density (its maximum is 1).
    """

    depths: np.ndarray
    masses: np.ndarray
    pdf: np.ndarray

    def mode(self) -> tuple[float, float]:
        """(depth, mass ratio) of the grid's most probable point."""
        k = np.unravel_index(np.argmax(self.pdf), self.pdf.shape)
        return float(self.depths[k[0]]), float(self.masses[k[1]])

    def depth_marginal(self) -> np.ndarray:
        """Unnormalised marginal over depth, shape (K,)."""
        return self.pdf.sum(axis=1)

    def depth_density(self) -> np.ndarray:
        """Marginal density over depth normalised to unit integral (1/grain), shape (K,)."""
        pd = self.depth_marginal()
        return pd / np.trapezoid(pd, self.depths)

    def depth_quantiles(self) -> list[float]:
        """Depth at the :data:`QUANTILES` (lo, median, hi), grains."""
        return quantiles(self.depths, self.depth_marginal())

    def log_mass_quantiles(self) -> list[float]:
        """ln(mass ratio) at the :data:`QUANTILES` (lo, median, hi)."""
        return quantiles(np.log(self.masses), self.pdf.sum(axis=0))

    def light_fraction(self) -> float:
        """Posterior probability that the mass ratio is below 1 (a light reflector)."""
        pm = self.pdf.sum(axis=0)
        return float(pm[self.masses < 1].sum() / pm.sum())


def posterior(model, vi: float, arrival_time: float, peak_velocity: float, var_time: float,
              var_velocity: float) -> Posterior:
    """Posterior over (depth, mass) of an echo with features ``(T, A)`` and their variances.

    The likelihood is Gaussian in both features around the table's smooth interpolants, with the model
    errors :data:`TIME_MODEL_ERROR` and :data:`AMPLITUDE_MODEL_ERROR` added in quadrature. A coarse pass over
    the table's whole depth range finds where the likelihood lives; a fine pass (801 depths) resolves it.

    Parameters
    ----------
    model : minefinder.tables.model.TableModel
        The table's interpolants.
    vi : float
        Impulse velocity.
    arrival_time, peak_velocity : float
        Leading-peak time and signed velocity of the echo.
    var_time, var_velocity : float
        Their measurement variances.

    Returns
    -------
    Posterior
    """
    T, A = arrival_time, peak_velocity
    dmin, dmax = model.depth[0], model.depth[-1]
    masses = np.exp(np.linspace(model.log_m[0], model.log_m[-1], 121))
    depths = np.linspace(dmin, dmax, int(dmax - dmin) + 1)
    for refine in range(2):
        Tm, Am = model.features(vi, depths[:, None], masses[None, :])
        sT2 = var_time + TIME_MODEL_ERROR**2
        sA2 = var_velocity + (AMPLITUDE_MODEL_ERROR * Am) ** 2
        logl = -0.5 * ((T - Tm) ** 2 / sT2 + (A - Am) ** 2 / sA2 + np.log(sA2))
        logl -= logl.max()
        pdf = np.exp(logl)
        if refine == 0:
            marg = pdf.sum(axis=1)
            cdf = np.cumsum(marg) / marg.sum()
            lo = depths[max(int(np.searchsorted(cdf, 1e-6)) - 2, 0)]
            hi = depths[min(int(np.searchsorted(cdf, 1 - 1e-6)) + 2, depths.size - 1)]
            lo, hi = max(dmin, lo - 1.0), min(dmax, hi + 1.0)
            depths = np.linspace(lo, hi, 801)
    return Posterior(depths, masses, pdf)
