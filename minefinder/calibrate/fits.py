"""The paper's power laws fitted to a calibration table's arrays.

Ordinary least squares in log-log on the table's depth grid within ``[fit.depth_min, fit.depth_max]``
(default 40–900, past the surface transient the paper mentions), with 95 % confidence intervals from the
t distribution. The laws are only approximately power laws: their local slopes drift with depth (for Hertz the
returned peak's slope runs from ≈ 0.26 near the top to ≈ 0.49 at depth 900), so the fitted exponents depend on
the depth range *and on how the grid samples it* — a geometric depth grid weighs each octave equally. The
confidence intervals describe the scatter of the points about the fitted line (mostly this systematic
curvature), not a random error.

The fitted laws are :class:`~minefinder.tables.laws.TableLaws`; a table stores them as JSON
(:meth:`~minefinder.tables.laws.TableLaws.to_dict`, read back as ``Table.laws``).
"""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import CalibrationError
from ..base.stats import t_quantile
from ..tables.laws import (AlphaEveryGrain, CommonExponentFit, FitSettings, LocalSlopes, PerViLaws, PowerLawFit,
                           RPoint, TableLaws)

#: The fitting method in words, stored with the fits.
METHOD = "ordinary least squares of ln|y| on ln d, t-distribution intervals"
#: The laws fitted per vᵢ: exponents of v(d)/vᵢ, v_b/v(d) and v_r/vᵢ against depth.
LAWS = ("alpha", "beta", "alpha_plus_beta")


def fit_power_law(x, y, *, confidence: float = 0.95) -> PowerLawFit:
    """Fit ``|y| = C · x**(-e)`` by ordinary least squares on ``ln|y|`` against ``ln x``.

    Parameters
    ----------
    x, y : array_like, shape (K,)
        Positive abscissae and non-zero ordinates (their sign is ignored); non-finite pairs are dropped.

    Returns
    -------
    PowerLawFit

    Raises
    ------
    CalibrationError
        Fewer than two usable points.
    """
    x = np.asarray(x, dtype=float)
    y = np.abs(np.asarray(y, dtype=float))
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    x, y = x[ok], y[ok]
    if x.size < 2:
        raise CalibrationError("a power-law fit needs at least two points")
    X = np.column_stack((np.ones_like(x), -np.log(x)))
    coef, *_ = np.linalg.lstsq(X, np.log(y), rcond=None)
    res = np.log(y) - X @ coef
    dof = x.size - 2
    if dof > 0:
        s2 = float(res @ res) / dof
        cov = s2 * np.linalg.inv(X.T @ X)
    else:
        cov = np.full((2, 2), np.nan)
    q = t_quantile(confidence, dof)
    se = np.sqrt(np.diag(cov))
    lnc, e = float(coef[0]), float(coef[1])
    return PowerLawFit(prefactor=math.exp(lnc), exponent=e,
                       prefactor_ci=(math.exp(lnc - q * se[0]), math.exp(lnc + q * se[0])),
                       exponent_ci=(e - q * se[1], e + q * se[1]), cov=cov, x=x, y=y, residuals=res, dof=dof,
                       confidence=confidence)


def fit_common_exponent(x, ys, *, confidence: float = 0.95) -> dict:
    """Fit ``|y_j| = C_j · x**(-e)``: one exponent shared by all rows ``j``, one prefactor each.

    Parameters
    ----------
    x : array_like, shape (K,)
    ys : array_like, shape (J, K)

    Returns
    -------
    dict
        ``exponent``, ``exponent_ci``, ``prefactors`` (J,), ``prefactor_ci`` (J, 2), ``dof``, ``residuals``
        (J, K; NaN where a point was dropped) and ``cov`` of ``(ln C_1 … ln C_J, e)``.
    """
    x = np.asarray(x, dtype=float)
    ys = np.abs(np.atleast_2d(np.asarray(ys, dtype=float)))
    J = ys.shape[0]
    rows, lhs = [], []
    mask = np.isfinite(ys) & (ys > 0) & (x > 0)
    for j in range(J):
        for k in np.flatnonzero(mask[j]):
            r = np.zeros(J + 1)
            r[j] = 1.0
            r[J] = -math.log(x[k])
            rows.append(r)
            lhs.append(math.log(ys[j, k]))
    X = np.array(rows).reshape(-1, J + 1)
    b = np.array(lhs)
    if X.shape[0] < J + 1 or np.any(mask.sum(axis=1) < 1):
        raise CalibrationError("a common-exponent fit needs at least one point per row and two in all")
    coef, *_ = np.linalg.lstsq(X, b, rcond=None)
    res_flat = b - X @ coef
    dof = X.shape[0] - (J + 1)
    cov = (float(res_flat @ res_flat) / dof) * np.linalg.inv(X.T @ X) if dof > 0 else np.full((J + 1,) * 2, np.nan)
    q = t_quantile(confidence, dof)
    se = np.sqrt(np.diag(cov))
    residuals = np.full(ys.shape, np.nan)
    residuals[mask] = res_flat
    e = float(coef[J])
    return {"exponent": e, "exponent_ci": [e - q * se[J], e + q * se[J]],
            "prefactors": np.exp(coef[:J]),
            "prefactor_ci": np.column_stack((np.exp(coef[:J] - q * se[:J]), np.exp(coef[:J] + q * se[:J]))),
            "dof": dof, "residuals": residuals, "cov": cov}


def local_slope(x, y) -> tuple[np.ndarray, np.ndarray]:
    """Local log-log slope ``-Δln|y| / Δln x`` between neighbouring points.

    Returns
    -------
    midpoints, slopes : ndarray, shape (K-1,)
        Geometric midpoints ``sqrt(x_k x_{k+1})`` and the slopes there (NaN where a point is missing).
    """
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ly = np.log(np.abs(np.asarray(y, dtype=float)))
        return np.sqrt(x[:-1] * x[1:]), -np.diff(ly) / np.diff(np.log(x))


def _nearest(grid, value) -> int:
    grid = np.asarray(grid, dtype=float)
    return int(np.argmin(np.abs(np.log(grid) - math.log(value))))


def _fit_or_none(x, y, confidence: float) -> PowerLawFit | None:
    try:
        return fit_power_law(x, y, confidence=confidence)
    except CalibrationError:
        return None


def fit_laws(vi, depths, mass_ratios, leading_peak, backscatter_ratio, peak_velocity, *, depth_min=40.0,
             depth_max=900.0, fit_mass_ratio=0.5, reference_vi=0.1, confidence=0.95) -> TableLaws:
    """The paper's power laws fitted to a table's arrays (see the module docstring).

    Parameters
    ----------
    vi : ndarray, shape (V,)
    depths : ndarray, shape (D,)
        Grid depths (grains).
    mass_ratios : ndarray, shape (M,)
    leading_peak : ndarray, shape (V, N)
        Pristine per-grain leading peak v(d).
    backscatter_ratio, peak_velocity : ndarray, shape (V, D, M)
    depth_min, depth_max : float
        Depth range of the fits (grains); all depths if fewer than 3 grid depths lie in it.
    fit_mass_ratio, reference_vi : float
        The grid mass ratio and vᵢ nearest these are fitted / reported as the headline α and β.
    confidence : float
        Level of the intervals.

    Returns
    -------
    TableLaws
        α and β at the grid vᵢ nearest ``reference_vi``; α + β as one exponent shared by all vᵢ (the paper's
        Fig. 5) with its prefactors ``R``; each vᵢ's own fits; the local slopes; the settings used.

    Raises
    ------
    CalibrationError
        The common-exponent fit has too few points (e.g. a grid of one depth).
    """
    vi = np.asarray(vi, dtype=float)
    depths = np.asarray(depths, dtype=float)
    sel = (depths >= depth_min) & (depths <= depth_max)
    if sel.sum() < 3:        # too few points in range: fit everything rather than nothing
        sel = np.ones_like(depths, dtype=bool)
    d_fit = depths[sel]
    im = _nearest(mass_ratios, fit_mass_ratio)
    iv = _nearest(vi, reference_vi)
    lp_at = leading_peak[:, depths.astype(int) - 1]        # (V, D) v(d) on the depth grid

    per_vi = []
    for j, v in enumerate(vi):
        rec: dict = {"vi": float(v)}
        for law, y in zip(LAWS, (lp_at[j, sel] / v, backscatter_ratio[j, sel, im], peak_velocity[j, sel, im] / v)):
            f = _fit_or_none(d_fit, y, confidence)
            rec[law] = None if f is None else f.exponent
            rec[f"{law}_ci"] = None if f is None else tuple(f.exponent_ci)
            rec[f"{law}_fit"] = f
        per_vi.append(PerViLaws(**rec))
    ref = per_vi[iv]
    # The paper's Fig. 1b uses every grain; on a uniform grain grid the deep half dominates the fit.
    grains = np.arange(1, leading_peak.shape[1] + 1, dtype=float)
    in_range = (grains >= depth_min) & (grains <= depth_max)
    every = _fit_or_none(grains[in_range], leading_peak[iv, in_range] / vi[iv], confidence)
    alpha_every = None if every is None else AlphaEveryGrain(
        alpha=every.exponent, alpha_ci=tuple(every.exponent_ci), A=every.prefactor, points=int(in_range.sum()),
        note="every grain in the depth range (correlated points: the CI is too narrow)")
    common = fit_common_exponent(d_fit, peak_velocity[:, sel, im] / vi[:, None], confidence=confidence)
    ci = tuple(common["exponent_ci"])
    R = tuple(RPoint(vi=float(v), R=float(common["prefactors"][j]), ci=tuple(common["prefactor_ci"][j].tolist()))
              for j, v in enumerate(vi))
    mids, _ = local_slope(depths, depths)
    slopes = {law: np.array([local_slope(depths, y[j])[1] for j in range(len(vi))]).reshape(len(vi), -1)
              for law, y in zip(LAWS, (lp_at, backscatter_ratio[:, :, im], peak_velocity[:, :, im]))}
    return TableLaws(
        alpha=ref.alpha, alpha_ci=ref.alpha_ci, beta=ref.beta, beta_ci=ref.beta_ci,
        alpha_plus_beta=common["exponent"], alpha_plus_beta_ci=ci, R=R, alpha_every_grain=alpha_every,
        per_vi=tuple(per_vi), local_slope=LocalSlopes(depth=mids, vi=vi, **slopes),
        alpha_plus_beta_fit=CommonExponentFit(exponent=common["exponent"], exponent_ci=ci, dof=common["dof"],
                                              cov=common["cov"], residuals=common["residuals"]),
        settings=FitSettings(depth_min=float(depth_min), depth_max=float(depth_max),
                             depths_used=tuple(d_fit.tolist()), mass_ratio=float(mass_ratios[im]),
                             reference_vi=float(vi[iv]), confidence=confidence, method=METHOD))


def fit_table(vi, depths, mass_ratios, leading_peak, backscatter_ratio, peak_velocity, **settings) -> dict:
    """:func:`fit_laws` as the JSON-ready mapping a table stores (``Table.fits``); same arguments."""
    return fit_laws(vi, depths, mass_ratios, leading_peak, backscatter_ratio, peak_velocity, **settings).to_dict()
