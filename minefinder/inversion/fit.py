"""The echo fit: arrival time and amplitude of the table's interpolated echo, by Gauss–Newton."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..table_model import catmull_rom

#: Note a model mismatch when the fitted echo's RMS misfit exceeds this fraction of its peak (and the noise).
MISFIT_NOTE = 0.1


@dataclass(frozen=True)
class EchoFit:
    """Fitted features of one echo (table units) with their variances.

    Attributes
    ----------
    arrival_time : float
        Leading-peak time ``T``.
    peak_velocity : float
        Signed leading-peak velocity ``A``.
    var_time, var_velocity : float
        Variances of ``T`` and ``A`` from the Fisher matrix, widened by ``max(1, rchi2)``.
    converged : bool
        The last Gauss–Newton step was far below the parameters' statistical uncertainty.
    rchi2 : float
        Reduced χ² of the fit.
    misfit : float
        RMS misfit over the echo's leading part as a fraction of the fitted echo's peak.
    """

    arrival_time: float
    peak_velocity: float
    var_time: float
    var_velocity: float
    converged: bool
    rchi2: float
    misfit: float


def fit_echo(model, vi: float, t, r, w, depth: float, mass: float, iterations: int = 25) -> EchoFit | None:
    """Fit an amplitude scale and a time shift of the model echo at ``(depth, mass)`` to a residual.

    Parameters
    ----------
    model : minefinder.table_model.TableModel
        The table's interpolants.
    vi : float
        Impulse velocity.
    t, r, w : ndarray, shape (M,)
        Sample times, residual (record minus pristine response) and weights 1/σ² per sample.
    depth, mass : float
        Depth (grains) and mass ratio whose interpolated echo is fitted.
    iterations : int
        Most Gauss–Newton steps.

    Returns
    -------
    EchoFit or None
        None when the model has no echo there, too few samples reach it, the normal equations are singular
        or the shift runs away (more than one time unit: not this echo).
    """
    T0, A0 = model.features(vi, depth, mass)
    T0, A0 = float(T0), float(A0)
    if A0 == 0:
        return None
    # Only samples the model echo can reach (its templates' support around T0) enter the fit.
    before = float(np.max(model.peak_time - model.onset_time)) + model.template_pre + 0.05
    after = model.template.shape[-1] * model.template_dt + 0.05
    sel = (t >= T0 - before) & (t <= T0 + after)
    t, r, w = t[sel], r[sel], w[sel]
    if t.size < 8:
        return None
    shift = 0.0
    scale = 1.0
    e0, e_step, e_y = model.echo_waveform(vi, depth, mass)
    e_dy = np.gradient(e_y, e_step)
    converged = False
    for _ in range(iterations):
        s = catmull_rom(e_y, e0, e_step, t - shift)
        sd = catmull_rom(e_dy, e0, e_step, t - shift)
        # r ≈ scale·s(t - shift) ⇒ linearised in (scale, δ): r ≈ scale·s − scale·δ·ṡ
        J = np.stack([s, -scale * sd], axis=1)
        F = J.T @ (J * w[:, None])
        g = J.T @ ((r - scale * s) * w)
        try:
            step = np.linalg.solve(F, g)
        except np.linalg.LinAlgError:
            return None
        scale += step[0]
        shift += step[1]
        # Converged once the step is far below the statistical uncertainty of each parameter.
        sd = np.sqrt(np.abs(np.diag(np.linalg.inv(F))))
        if abs(step[0]) < 1e-3 * sd[0] + 1e-12 and abs(step[1]) < 1e-3 * sd[1] + 1e-12:
            converged = True
            break
        if abs(shift) > 1.0:   # ran away: not this echo
            return None
    try:
        cov = np.linalg.inv(F)
    except np.linalg.LinAlgError:
        return None
    s = catmull_rom(e_y, e0, e_step, t - shift)
    rchi2 = float(np.sum((r - scale * s) ** 2 * w)) / max(t.size - 2, 1)
    # The misfit relative to the echo itself: how unlike the table's waveforms the echo is, whatever the noise.
    # Over the echo's leading half time unit, where the templates are untapered and no later arrivals mix in.
    core = (t >= T0 + shift - 0.3) & (t <= T0 + shift + 0.5)
    if core.sum() < 3:
        core = np.ones_like(t, dtype=bool)
    misfit = float(np.sqrt(np.mean((r[core] - scale * s[core]) ** 2)) / max(np.max(np.abs(scale * s[core])), 1e-300))
    # As lmfit's scale_covar: a misfit beyond the noise (model mismatch, e.g. an impurity unlike the
    # table's) widens the feature errors by √χ²_red instead of being ignored.
    inflate = max(1.0, rchi2)
    return EchoFit(arrival_time=T0 + shift, peak_velocity=A0 * scale, var_time=float(cov[1, 1]) * inflate,
                   var_velocity=float(cov[0, 0]) * A0 * A0 * inflate, converged=converged, rchi2=rchi2,
                   misfit=misfit)
