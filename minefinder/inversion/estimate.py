"""The two entry points of the inversion: :func:`estimate` (from a record) and :func:`estimate_from_features`.

:func:`estimate` validates its inputs once, then runs the four steps, all numpy (nothing is compiled, nothing
simulated): background subtraction, detection (:mod:`.detection`), the echo fit (:mod:`.fit`) and the
posterior (:mod:`.posterior`). It never measures the echo with :func:`minefinder.echo.echo_features`: it fits
the table's interpolated waveforms, whose features calibration measured with that function.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import number, positive, probability
from ..echo import search_end
from ..errors import EstimateError
from ..signal_io import as_signal
from ..table_model import table_model
from .detection import FALSE_ALARM, robust_sigma, scan, threshold
from .fit import MISFIT_NOTE, fit_echo
from .posterior import AMPLITUDE_MODEL_ERROR, TIME_MODEL_ERROR, posterior
from .result import Estimate

#: Fewest samples of a record that can be searched.
MIN_SAMPLES = 8

#: Fields of an :class:`Estimate` that stay None when the data support no reflector.
_NOTHING = dict(depth=None, depth_interval=None, depth_m=None, depth_m_interval=None, arrival_time=None,
                arrival_time_sigma=None, peak_velocity=None, peak_velocity_sigma=None, polarity=None,
                reflector=None, mass_ratio=None, mass_ratio_interval=None, depth_powerlaw=None)


def _load(table, exponent):
    from ..tables import resolve_table

    return resolve_table(table, exponent if table is None else None)    # a given table is used as it is


def estimate(signal, vi: float, *, table=None, exponent: float = 2.5, noise: float | None = None,
             false_alarm: float = FALSE_ALARM) -> Estimate:
    """Estimate a buried reflector's depth, mass ratio and type from a surface record.

    1. **Background.** The pristine chain's response for the exact ``vi`` is interpolated from the table
       (4-point Lagrange in ``log vᵢ`` on ``v/vᵢ``) and subtracted, so shallow echoes inside the initial
       ringing are found too; its leave-one-out interpolation error enters the noise model.
    2. **Detection.** A matched filter against the calibrated light and heavy echo templates scans arrival
       times up to :func:`minefinder.echo.search_end` of the record and the table's bottom-echo onset.
       ``detected`` means the largest normalised correlation exceeds the level whose false-alarm probability
       over the whole scan is ``false_alarm`` (Rice's formula).
    3. **Fit.** The echo's arrival time and signed leading-peak velocity are fitted by Gauss–Newton against
       the table's waveform interpolated at the current depth and mass, iterated with the posterior's mode.
    4. **Posterior.** Depth is the posterior median, its interval the 5–95 % quantiles; the reflector is light
       when the mass ratio is more probably below 1.

    Parameters
    ----------
    signal : Signal, SimulationResult or (t, v)
        Uniformly sampled top-grain velocity in the table's units (positive upward), starting at the
        impulse; at least 8 samples. Converted by :func:`minefinder.signal_io.as_signal`.
    vi : float
        Impulse velocity (table units); must lie in the table's calibrated range.
    table : Table, path or None
        Calibration table; ``None`` uses the shipped table of the paper's medium for ``exponent``.
    exponent : float
        Contact-law exponent selecting the shipped table.
    noise : float, optional
        Noise standard deviation of the record (velocity units, >= 0); estimated from the residual's first
        differences when omitted.
    false_alarm : float
        False-alarm probability of ``detected`` over the whole record, in (0, 1).

    Returns
    -------
    Estimate
        In the table's units.

    Raises
    ------
    SignalError
        If ``signal`` is not a valid record.
    EstimateError
        If an argument is out of range, or the record ends before any calibrated echo could arrive.
    TableError
        If the table cannot be loaded.
    """
    sig = as_signal(signal)
    t, v = sig.t, sig.v
    if t.size < MIN_SAMPLES:
        raise EstimateError(f"the signal needs at least {MIN_SAMPLES} samples, has {t.size}", parameter="signal")
    if noise is not None:
        noise = number(noise, "noise", error=EstimateError, minimum=0.0, parameter="noise")
    false_alarm = probability(false_alarm, "false_alarm", error=EstimateError, parameter="false_alarm")
    model = table_model(_load(table, exponent))
    vi = model.check_vi(vi)

    # 1. background
    t_stop = search_end(min(t[-1], model.pristine_t_end), model.bottom_onset(vi))
    keep = t <= t_stop
    t, v = t[keep], v[keep]
    if t.size < MIN_SAMPLES:
        raise EstimateError("the signal ends before any calibrated echo could arrive", parameter="signal")
    p, p_err = model.pristine(vi, t)
    r = v - p
    sigma_n = float(noise) if noise is not None else robust_sigma(r)
    w = 1.0 / (sigma_n**2 + p_err**2 + (1e-9 * vi) ** 2)

    # 2. detection
    peak, crossings = scan(model, vi, t, r, w)
    z_th = threshold(false_alarm, crossings)
    common = dict(noise_sigma=sigma_n, detection_statistic=abs(peak.z), detection_threshold=z_th,
                  false_alarm=false_alarm, vi=vi, exponent=model.exponent)
    if peak.depth_index is None or abs(peak.z) < z_th:
        return Estimate(detected=False, snr=abs(peak.z), **_NOTHING, **common)

    # 3. fit, iterating depth and mass with the posterior's mode; the first depth is the one whose predicted
    # arrival at the scan's mass matches the scanned arrival time.
    mass = float(model.mass[peak.mass_index])
    dgrid = np.linspace(model.depth[0], model.depth[-1], 2000)
    Tg, _ = model.features(vi, dgrid, np.full_like(dgrid, mass))
    depth = float(dgrid[np.argmin(np.abs(Tg - peak.time))])
    fit = None
    for _ in range(10):
        fit = fit_echo(model, vi, t, r, w, depth, mass)
        if fit is None:
            break
        post = posterior(model, vi, fit.arrival_time, fit.peak_velocity, fit.var_time, fit.var_velocity)
        new_depth, new_mass = post.mode()
        settled = abs(new_depth - depth) < 0.01 and abs(math.log(new_mass / mass)) < 0.01
        depth, mass = new_depth, new_mass
        if settled and fit.converged:
            break
    if fit is None or not fit.converged:
        return Estimate(detected=True, snr=abs(peak.z), converged=False,
                        message="the echo fit did not converge", **_NOTHING, **common)

    # 4. posterior
    d_lo, d_med, d_hi = post.depth_quantiles()
    m_lo, m_med, m_hi = post.log_mass_quantiles()
    T, A = fit.arrival_time, fit.peak_velocity
    snr = abs(A) / math.sqrt(sigma_n**2 + float(np.median(p_err)) ** 2 + (1e-9 * vi) ** 2)
    notes = []
    if fit.rchi2 > 4.0 and fit.misfit > MISFIT_NOTE:
        notes.append(f"the echo differs from the table's waveforms beyond the noise (reduced chi2 {fit.rchi2:.3g}, "
                     f"RMS misfit {fit.misfit:.0%} of the echo's peak): a reflector unlike the table's? intervals "
                     "were widened accordingly")
    if m_lo <= model.log_m[0] + 1e-3 or m_hi >= model.log_m[-1] - 1e-3:
        notes.append("the mass ratio reaches the edge of the table's grid "
                     f"[{model.mass[0]:g}, {model.mass[-1]:g}]")
    return Estimate(
        detected=True, depth=d_med, depth_interval=(d_lo, d_hi),
        depth_m=model.depth_in_metres(d_med),
        depth_m_interval=(model.depth_in_metres(d_lo), model.depth_in_metres(d_hi)),
        arrival_time=T, arrival_time_sigma=math.sqrt(fit.var_time), peak_velocity=A,
        peak_velocity_sigma=math.sqrt(fit.var_velocity), polarity=1 if A > 0 else -1,
        reflector="light" if post.light_fraction() >= 0.5 else "heavy", mass_ratio=math.exp(m_med),
        mass_ratio_interval=(math.exp(m_lo), math.exp(m_hi)), snr=snr,
        depth_powerlaw=model.powerlaw_depth(vi, A), fit_rchi2=fit.rchi2, fit_misfit=fit.misfit,
        message="; ".join(notes), posterior_depth=post.depths, posterior_pdf=post.depth_density(), **common)


def estimate_from_features(peak_velocity: float, arrival_time: float, vi: float, *, table=None,
                           exponent: float = 2.5, velocity_sigma: float | None = None,
                           time_sigma: float | None = None) -> Estimate:
    """Invert features measured elsewhere: the echo's signed leading-peak velocity and its arrival time.

    Only the posterior step of :func:`estimate` runs. ``depth`` is None when no calibrated (depth, mass)
    reproduces the features (χ² of the posterior median ≥ 25).

    Parameters
    ----------
    peak_velocity : float
        Signed returned leading-peak velocity ``v_r`` (table units; negative: the top grain moved down first).
    arrival_time : float
        Time of that leading peak after the impulse (table units, > 0).
    vi : float
        Impulse velocity (table units).
    table : Table, path or None
        Calibration table; ``None`` uses the shipped table for ``exponent``.
    exponent : float
        Contact-law exponent selecting the shipped table.
    velocity_sigma, time_sigma : float, optional
        Standard errors of the two features (> 0); default 2 % of ``|v_r|`` and 1e-3 time units.

    Returns
    -------
    Estimate
        ``detection_threshold`` and ``false_alarm`` are 0 (nothing was scanned); ``snr`` is
        ``|v_r| / velocity_sigma``.
    """
    peak_velocity = number(peak_velocity, "peak_velocity", error=EstimateError, parameter="vr")
    if peak_velocity == 0:
        raise EstimateError("peak_velocity must be non-zero (its sign is the echo's polarity)", parameter="vr")
    arrival_time = positive(arrival_time, "arrival_time", error=EstimateError, parameter="tr")
    if velocity_sigma is not None:
        velocity_sigma = positive(velocity_sigma, "velocity_sigma", error=EstimateError, parameter="noise")
    if time_sigma is not None:
        time_sigma = positive(time_sigma, "time_sigma", error=EstimateError, parameter="time_sigma")
    model = table_model(_load(table, exponent))
    vi = model.check_vi(vi)
    var_A = (velocity_sigma if velocity_sigma is not None else 0.02 * abs(peak_velocity)) ** 2
    var_T = (time_sigma if time_sigma is not None else 1e-3) ** 2
    T, A = float(arrival_time), float(peak_velocity)
    post = posterior(model, vi, T, A, var_T, var_A)
    d_lo, d_med, d_hi = post.depth_quantiles()
    m_lo, m_med, m_hi = post.log_mass_quantiles()
    Tm, Am = model.features(vi, d_med, math.exp(m_med))
    chi2 = (T - float(Tm)) ** 2 / (var_T + TIME_MODEL_ERROR**2) + (A - float(Am)) ** 2 / (
        var_A + (AMPLITUDE_MODEL_ERROR * float(Am)) ** 2)
    ok = chi2 < 25.0
    snr = abs(A) / math.sqrt(var_A)
    return Estimate(
        detected=True, depth=d_med if ok else None, depth_interval=(d_lo, d_hi) if ok else None,
        depth_m=model.depth_in_metres(d_med) if ok else None,
        depth_m_interval=(model.depth_in_metres(d_lo), model.depth_in_metres(d_hi)) if ok else None,
        arrival_time=T, arrival_time_sigma=math.sqrt(var_T), peak_velocity=A, peak_velocity_sigma=math.sqrt(var_A),
        polarity=1 if A > 0 else -1, reflector=("light" if post.light_fraction() >= 0.5 else "heavy") if ok else None,
        mass_ratio=math.exp(m_med) if ok else None,
        mass_ratio_interval=(math.exp(m_lo), math.exp(m_hi)) if ok else None, snr=snr,
        noise_sigma=math.sqrt(var_A), detection_statistic=snr, detection_threshold=0.0, false_alarm=0.0,
        depth_powerlaw=model.powerlaw_depth(vi, A), vi=vi, exponent=model.exponent, converged=ok,
        message="" if ok else f"no calibrated (depth, mass) reproduces these features (chi2 = {chi2:.1f})",
        posterior_depth=post.depths, posterior_pdf=post.depth_density())
