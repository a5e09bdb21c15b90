"""Which medium a record is read with: the exponent a given one or the head wave sets
(:func:`choose_exponent`), and for a disordered record the stiffness, its head wave's or the table's.

A disordered chain's head wave is set by its top few grains, whose own masses and contacts pull the fitted
stiffness scale ``ŝ`` off the bulk's by about the spread (``σ_ln s``, correlation-inflated; an ensemble of
seeded disordered chains confirms the size: :class:`~minefinder.inversion.medium_estimate.DisorderEnsemble`).
Echo arrivals cannot tell the bulk's stiffness apart from depth (``d ∝ s^0.4`` at a fixed arrival), so the
head wave is the only witness, and a weak one. :func:`choose_stiffness` weighs two descriptions of the bulk
by their Bayes factor on ``x = ln ŝ``:

* ``M0``, the table's stiffness (``s = 1``): ``x ~ N(0, σ²)``;
* ``M1``, a stiffness the record alone sets, with a prior ``ln s ~ N(0, τ²)`` (:data:`PRIOR_LOG_S`):
  ``x ~ N(0, σ² + τ²)``.

``B₀₁ = √(1 + τ²/σ²)·exp(−x²τ²/(2σ²(σ² + τ²)))``. When ``B₀₁ > 1`` (for τ = 0.5: ``|x| ≲ 1.8–2.8σ`` for
σ = 0.1–0.01) the record is read with the table's stiffness, ``γ`` and ``vᵢ`` taken at their Gaussian
conditional given ``ln s = 0`` (they were fitted jointly with it), and each depth interval keeps the full
``σ_ln s`` and also spans the reading in the head wave's own stiffness
(:func:`~minefinder.inversion.medium_estimate.apply_medium`): a bulk as stiff as the head wave says stays
covered. Ordered media
(σ ~ 1e-4) are never touched: their head wave fixes ``s``.
"""

from __future__ import annotations

import math
from dataclasses import replace

from ..echo.noise import block_noise
from .codes import CodedWarning
from .headwave import CONTRADICT_RCHI2, exponent_contradicted, exponent_warning
from .known_medium import load_estimate_table
from .medium_fit import EXPONENTS, MODEL_ERROR, Z90, MediumFit, fit_medium

#: Prior width of ``ln s`` for a medium the user did not describe (a × 0.6 to × 1.6 within ±1σ).
PRIOR_LOG_S = 0.5


def table_stiffness_odds(fit: MediumFit, prior: float = PRIOR_LOG_S) -> float:
    """Bayes factor ``B₀₁`` of the table's stiffness against a free one, given the fitted ``ln ŝ`` and ``σ_ln s``."""
    x, s2, t2 = math.log(fit.stiffness_scale), fit.sigma_log_s ** 2, prior ** 2
    if s2 <= 0.0:
        return 0.0 if x != 0.0 else math.inf
    return math.sqrt(1.0 + t2 / s2) * math.exp(-0.5 * x * x * t2 / (s2 * (s2 + t2)))


def choose_stiffness(fit: MediumFit, prior: float = PRIOR_LOG_S) -> MediumFit:
    """The medium a record is read with.

    Parameters
    ----------
    fit : MediumFit
        The head-wave fit.
    prior : float
        ``τ``, the prior width of ``ln s`` under a free stiffness.

    Returns
    -------
    MediumFit
        ``fit`` itself for an ordered medium or when the record favours its own stiffness; otherwise the fit
        with ``s = 1`` (interval: the union of the fitted one and ``exp(±1.645σ)``), ``γ`` and ``vᵢ`` at their
        conditional given ``ln s = 0``, ``stiffness_basis = "table"``, the head wave's own ``s`` in ``head_wave_stiffness`` and the reason
        appended to its message.
    """
    if not fit.disordered or len(fit.covariance) != 3:
        return fit
    odds = table_stiffness_odds(fit, prior)
    if not odds > 1.0:
        return fit
    x = math.log(fit.stiffness_scale)
    c = fit.covariance
    shift = [c[i][0] / c[0][0] * (0.0 - x) if c[0][0] > 0 else 0.0 for i in range(3)]
    gamma = max(fit.damping + shift[1], 0.0)
    vi = fit.vi + shift[2]
    if not (vi > 0.0 and math.isfinite(vi)):
        return fit
    w = Z90 * fit.sigma_log_s
    lo, hi = fit.stiffness_scale_interval
    chosen = replace(fit, stiffness_scale=1.0, stiffness_scale_interval=(min(lo, math.exp(-w)), max(hi, math.exp(w))),
                     damping=gamma, vi=vi, vi_interval=(vi - Z90 * fit.sigma_vi, vi + Z90 * fit.sigma_vi),
                     stiffness_basis="table", head_wave_stiffness=fit.stiffness_scale)
    note = CodedWarning(f"the head wave's stiffness x{fit.stiffness_scale:.4f} (σ_ln s {fit.sigma_log_s:.2g}, set "
                        f"by the top grains of a disordered medium) is consistent with the table's medium (Bayes "
                        f"factor {odds:.3g}): read with the table's stiffness; the depth intervals carry the "
                        "stiffness's spread", "table_stiffness")
    return replace(chosen, message="; ".join(m for m in (fit.message, note) if m), warnings=(*fit.warnings, note))


def choose_exponent(fit: MediumFit, t, v, vi, noise):
    """``(fit, warning)``: the given exponent's head-wave fit, or the shipped exponent's that contradicts it.

    Parameters
    ----------
    fit : MediumFit
        The head-wave fit in the given exponent's medium.
    t, v : ndarray, shape (M,)
        The record (the table's program units), its baseline removed.
    vi, noise : float or None
        The given vᵢ and noise σ (velocity units), as :func:`~.medium_fit.fit_medium` takes them.

    Every other shipped exponent's medium is fitted to the same head wave; reduced χ² take as the noise the
    largest of the best fit's own residual, the given noise and the record's white noise
    (:func:`~minefinder.echo.noise.block_noise`), plus the model error, and the one rule of
    :func:`~.headwave.exponent_contradicted` decides, as it does in the table's medium. A given exponent whose
    head wave fits within that noise cannot be contradicted, so no other medium is fitted then. ``warning`` is a
    :class:`~.result.CodedWarning` (``exponent_replaced``) or None.
    """
    white = max(float(noise or 0.0), block_noise(v))
    floor2 = (MODEL_ERROR * fit.vi) ** 2
    if fit.residual_rms ** 2 / (white ** 2 + floor2) <= CONTRADICT_RCHI2:
        return fit, None          # within the noise: no other fit can make the given one's χ² larger
    fits = {fit.exponent: fit}
    for n in EXPONENTS:
        if n not in fits:
            fits[n] = fit_medium((t, v), vi, n, table_scene=load_estimate_table(None, n).base_scene, noise=noise)
    best = min(fits.values(), key=lambda f: f.residual_rms)
    if best is fit:
        return fit, None
    var = max(best.residual_rms, white) ** 2 + (MODEL_ERROR * best.vi) ** 2
    rchi2_given, rchi2_best = fit.residual_rms ** 2 / var, best.residual_rms ** 2 / var
    if not exponent_contradicted(rchi2_given, rchi2_best):
        return fit, None
    return best, exponent_warning(fit.exponent, rchi2_given, best.exponent, rchi2_best)
