"""Coloured noise and baseline drift in the record's model: chosen by evidence, off when the record is white.

The estimate's likelihood is white noise of σ measured from first differences. A sensor's slow baseline drift and
a noise whose power falls with frequency (1/f, 1/f², AR) break it twice: the head wave no longer fits (the record
is refused), and the white σ of the differences is far below the noise an echo competes with (phantom echoes
everywhere). Here the record's noise model gains two components (:mod:`minefinder.echo.coloured`):

1. **Drift.** A cubic B-spline with knots every few time units (or a constant), fitted robustly to the record
   minus its model; subtracted from the record before the estimate. It is fitted first against the table's
   pristine response (no object yet), then once more against the whole model the estimate found, its echoes
   included: the drift and the echo amplitudes are profiled out of one least squares by alternation.
2. **Colour.** An AR(p) model of what the drift leaves. The estimate then runs with the white σ that gives the
   matched filter of an echo the variance it has in the detrended residual (:func:`echo_sigma`, measured by
   filtering the residual with the table's echo templates, the largest over its depths: the broadest echo sees
   the most of a red noise), so the detection threshold keeps its false-alarm rate and the intervals their
   coverage. This is the coloured likelihood projected on the echo's band, not a full prewhitening of every
   fit.

Both are chosen by BIC on the record minus the table's pristine response, and kept only where they matter
(:func:`looks_coloured`, :func:`needs_noise_model`): a white record is estimated exactly as without this module.
In a fitted medium only the drift is modelled: its clutter scan already models a coloured residual (a
disordered medium's scattering is one, and the two cannot be told apart from the record alone).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..base.errors import EstimateError
from ..echo.coloured import NoiseModel, fit_noise_model
from ..echo.noise import MAD_TO_SIGMA, robust_sigma
from ..tables.model import table_model
from .codes import CodedWarning
from .headwave import HEAD_END
from .known_medium import load_estimate_table
from .multiecho import RecordError, shipped_tables
from .noise_prior import model_residual

#: A coloured model is used when the echo band's σ exceeds the differences' white σ this many times (a white
#: record's strong echo raises its echo-band σ about the median to ~1.5–2 times the white σ).
COLOUR_RATIO = 3.0
#: A drift is removed when its largest excursion after the head wave exceeds this many noise σ.
DRIFT_SIGMAS = 4.0
#: Neither matters below this level per unit impulse (the table's pristine interpolation error is ~1e-5·vᵢ).
NOISE_MODEL_FLOOR = 1e-4
#: Depths (fractions of the table's range) whose echo templates set the white-equivalent σ.
TEMPLATE_FRACTIONS = (0.1, 0.5, 0.9, 1.0)


def _pristine_residual(t, v, vi, model):
    """``v`` minus the table's pristine response where the table holds it (shape (M,))."""
    r = np.array(v, float)
    keep = t <= model.pristine_t_end
    r[keep] -= model.pristine(vi, t[keep])[0]
    return r


def _closest_pristine(t, v, vi, table):
    """``(model, residual)``: the table (``table``, else the shipped one) whose pristine response is closest
    to the record's first time unit, and the record minus it. A given exponent may be wrong (the estimate then
    replaces it): a medium's difference from another is not to be read as drift."""
    tabs = [load_estimate_table(table, None)] if table is not None else list(shipped_tables().values())
    head = t <= HEAD_END
    best = None
    for tab in tabs:
        model = table_model(tab)
        try:
            r = _pristine_residual(t[head], v[head], model.check_vi(vi), model)
        except EstimateError:                # vᵢ outside this table's range: not its medium
            continue
        rms = float(np.sqrt(np.mean(r**2)))
        if best is None or rms < best[0]:
            best = (rms, model)
    model = table_model(tabs[0]) if best is None else best[1]
    return model, _pristine_residual(t, v, vi, model)


def _late(t):
    return t > HEAD_END


def _templates(model, vi, dt):
    """Echo templates (light, mass 0.5) at :data:`TEMPLATE_FRACTIONS` of the table's depths, sampled every
    ``dt``: list of ndarray."""
    lo, hi = float(model.depth[0]), float(model.depth[-1])
    out = []
    for f in TEMPLATE_FRACTIONS:
        t0, step, y = model.echo_waveform(vi, lo + f * (hi - lo), min(max(0.5, float(model.mass[0])),
                                                                     float(model.mass[-1])))
        tq = np.arange(t0, t0 + step * (y.size - 1), dt)
        out.append(np.interp(tq, t0 + step * np.arange(y.size), y))
    return out


def echo_sigma(residual, model, vi: float, dt: float, *, upper: bool = True) -> float:
    """The white σ an estimate uses for the detrended ``residual`` (shape (M,), velocity units): for each of the
    table's echo templates, the robust σ of the residual's matched-filter output per unit template norm (what
    a white noise of that σ gives the filter); the largest of them. White noise gives its own σ; a red noise
    the larger σ of the echo's band. With ``upper``, each at the upper bound its few independent samples allow
    (:func:`_upper_factor`)."""
    from scipy.signal import fftconvolve

    e = np.asarray(residual, float)
    out = 0.0
    for h in _templates(model, vi, dt):
        if h.size >= e.size // 2:
            h = h[: max(e.size // 2, 1)]
        y = fftconvolve(e, h[::-1], mode="valid") / max(float(np.linalg.norm(h)), 1e-300)
        sigma = MAD_TO_SIGMA * float(np.median(np.abs(y - np.median(y))))
        out = max(out, sigma * (_upper_factor(y) if upper else 1.0))
    return out


#: One-sided probability that the echo band's true σ exceeds the one used (its measurement's upper bound).
SIGMA_UPPER_PROBABILITY = 0.05


def _upper_factor(y) -> float:
    """Upper bound (at :data:`SIGMA_UPPER_PROBABILITY`) of a σ measured from the filtered residual ``y`` per
    unit σ: a red noise's filter output holds few independent samples (its integrated correlation time), and
    a σ measured low would let its own wanderings through as echoes."""
    from scipy.stats import chi2

    z = y - np.mean(y)
    from scipy.fft import irfft, next_fast_len, rfft

    acf = irfft(np.abs(rfft(z, next_fast_len(2 * z.size))) ** 2)[: z.size] / max(float(z @ z), 1e-300)
    first_zero = int(np.argmax(acf <= 0)) if np.any(acf <= 0) else acf.size
    tau = 1.0 + 2.0 * float(np.sum(acf[1:first_zero]))
    dof = max(z.size / tau, 1.0)
    return math.sqrt(dof / chi2.ppf(SIGMA_UPPER_PROBABILITY, dof))


def fit_record_noise(t, r) -> NoiseModel:
    """:func:`fit_noise_model` of a residual ``r`` (record minus model, shape (M,)), the head wave included: a
    drift is there too, and the residual against the model's head wave holds it."""
    return fit_noise_model(t, r)


def looks_coloured(r, model, vi: float, dt: float) -> bool:
    """Whether the residual ``r`` (shape (M,)) may hold colour or drift: its echo-band σ about its median
    (:func:`echo_sigma`) exceeds :data:`COLOUR_RATIO` times the white σ of its differences and the floor. A
    cheap screen (three FFT filters) before the evidence is weighed."""
    sigma = echo_sigma(r - np.median(r), model, vi, dt, upper=False)
    return sigma > max(COLOUR_RATIO * robust_sigma(r), NOISE_MODEL_FLOOR * vi)


def needs_noise_model(nm: NoiseModel, t, r, vi: float, sigma_echo: float) -> bool:
    """Whether the drift or colour of ``nm`` matters for the residual ``r`` (shape (M,)) at impulse ``vi``: a
    white model and no drift otherwise (see :data:`COLOUR_RATIO`, :data:`DRIFT_SIGMAS`)."""
    late = _late(t)
    white = robust_sigma(r[late])
    floor = NOISE_MODEL_FLOOR * vi
    coloured = nm.coloured and sigma_echo > max(COLOUR_RATIO * white, floor)
    excursion = float(np.max(np.abs(nm.baseline[late]))) if nm.has_drift else 0.0
    drifting = excursion > max(DRIFT_SIGMAS * max(sigma_echo, white), floor)
    return coloured or drifting


def noise_note(nm: NoiseModel, sigma_echo: float) -> CodedWarning:
    """The note (``noise_coloured``) of what the noise model held."""
    parts = []
    if nm.has_drift:
        what = "a constant" if nm.spacing is None else f"a spline with knots every {nm.spacing:g} time units"
        parts.append(f"a baseline drift ({what}, largest {np.max(np.abs(nm.baseline)):.3g}) was removed")
    if nm.coloured:
        phi = ", ".join(f"{-c:.3g}" for c in nm.ar[1:])
        parts.append(f"the noise is coloured (AR({nm.ar.size - 1}) coefficients {phi}): detection and intervals "
                     f"use the echo band's white-equivalent sigma {sigma_echo:.3g}")
    return CodedWarning("; ".join(parts) or "the noise model is white", "noise_coloured")


#: Mass ratio of the object whose echo a detection floor is stated for (the founding paper's light object).
FLOOR_MASS = 0.5
#: An echo whose ideal matched-filter statistic is within this factor of the threshold is not assured: the
#: white-equivalent σ is the broadest template's, and a drift removed beside an echo takes part of it.
FLOOR_MARGIN = 1.5


def floor_warning(model, vi: float, dt: float, t_end: float, sigma: float, threshold: float):
    """The ``noise_floor`` warning, or None: the shallowest table depth whose light echo (mass
    :data:`FLOOR_MASS`, arriving before ``t_end``) a matched filter sees below ``threshold`` against the
    white-equivalent ``sigma`` (its statistic ``‖h‖/σ`` on the record's samples every ``dt``) within
    :data:`FLOOR_MARGIN` of ``threshold``."""
    mass = min(max(FLOOR_MASS, float(model.mass[0])), float(model.mass[-1]))
    for d in model.depth:
        t0, step, y = model.echo_waveform(vi, float(d), mass)
        if t0 + step * y.size > t_end:
            break
        z = float(np.linalg.norm(y)) * np.sqrt(step / dt) / sigma
        if z < FLOOR_MARGIN * threshold:
            return CodedWarning(f"under the record's coloured noise (echo-band sigma {sigma:.3g}) a light object of "
                                f"mass {mass:g} deeper than about {float(d):.0f} grains has an echo at or below the "
                                f"detection threshold (ideal statistic {z:.2g}, threshold {threshold:.2g}): such "
                                "objects may be missed", "noise_floor")
    return None


def record_noise_model(signal, vi, *, table=None, colour: bool = True):
    """The record's noise model when its drift or colour matters, else None (white: nothing to model).

    Returns
    -------
    tuple or None
        ``(t, v, vi, dt, model, nm, sigma)``: the record from ``t = 0`` (shape (M,) each), the impulse, the
        sample interval, the table model whose pristine response the residual was taken against, the
        :class:`~minefinder.echo.coloured.NoiseModel` (white when not ``colour``) and the echo band's
        white-equivalent σ (:func:`echo_sigma`).
    """
    t = np.asarray(signal.t, float) - float(signal.t[0])
    v = np.asarray(signal.v, float)
    if t.size < 64:
        return None
    vi0 = float(vi) if vi is not None else -float(v[0])
    if not vi0 > 0 or not _late(t).any():
        return None
    dt = float(t[1] - t[0])
    model, r = _closest_pristine(t, v, vi0, table)
    # a white record without drift has the white σ of its differences in the echo's band too: nothing to fit
    if not looks_coloured(r, model, vi0, dt):
        return None
    nm = fit_record_noise(t, r)
    sigma = echo_sigma(r - nm.baseline, model, vi0, dt)
    if not colour:
        nm = replace(nm, ar=np.ones(1))
    if not needs_noise_model(nm, t, r, vi0, sigma):
        return None
    return t, v, vi0, dt, model, nm, sigma


def with_noise_model(signal, vi, run, *, table=None, exponent=None, residual=model_residual, annotate=None,
                     colour: bool = True):
    """Run an estimate with the record's drift and coloured noise modelled, or None when the record is white.

    Parameters
    ----------
    signal : Signal
        The record (``t`` from the impulse, table units).
    vi : float or None
        The impulse (``None``: ``−v(0)``).
    run : callable
        ``run(t, v, sigma)`` → the estimate of the record ``(t, v)`` (shape (M,) each) with white noise
        ``sigma`` used as it is (None: measured).
    table, exponent
        As for :func:`~minefinder.inversion.estimate` (the table whose pristine response the first residual is
        taken against; its templates set the white-equivalent σ).
    residual : callable
        ``residual(result, v)`` → the record ``v`` minus the result's whole model (shape (M,)), or None.
    annotate : callable, optional
        ``annotate(result, note)`` → the result carrying the note; default: an Estimate's warnings.
    colour : bool
        Model a coloured noise (else only a drift: a fitted medium's clutter scan models the colour itself,
        which a disordered medium's scattering has too).

    Returns
    -------
    result or None
        With the ``noise_coloured`` note; None when neither drift nor colour matters (the caller estimates as
        for a white record).
    """
    found = record_noise_model(signal, vi, table=table, colour=colour)
    if found is None:
        return None
    t, v, vi0, dt, model, nm, sigma = found
    try:
        out = run(t, v - nm.baseline, sigma)
    except RecordError:
        # the record without that "drift" has no head wave any medium reproduces: what the noise model took for
        # drift was the head wave's own misfit (a given vᵢ or exponent the estimate replaces), not the sensor's
        return None
    # the drift again against the whole model found (its echoes included), and the estimate once more
    res = residual(out, v - nm.baseline)
    if res is not None:
        nm2 = fit_record_noise(t, res + nm.baseline)
        nm2 = nm2 if colour else replace(nm2, ar=np.ones(1))
        sigma2 = echo_sigma(res + nm.baseline - nm2.baseline, model, vi0, dt)
        if needs_noise_model(nm2, t, res + nm.baseline, vi0, sigma2):
            nm, sigma = nm2, sigma2
            out = run(t, v - nm.baseline, sigma)
    out = (annotate or with_note)(out, noise_note(nm, sigma))
    est = out if annotate is None else out.estimate
    if nm.coloured:
        floor = floor_warning(model, vi0, dt, float(t[-1]), sigma, est.detection_threshold or 4.5)
        out = (annotate or with_note)(out, floor) if floor is not None else out
    return out


def with_note(est, note):
    """An Estimate ``est`` with the warning ``note`` added last."""
    from .result import warning_codes

    warnings = tuple(est.warnings) + (note,)
    return replace(est, warnings=warnings, warning_codes=warning_codes(warnings))


#: The ``residual`` and ``annotate`` of :func:`with_noise_model` for a fitted medium's result (a
#: :class:`~.medium_estimate.MediumEstimate`, whose model is in the table medium's mapped units).
IN_MEDIUM = dict(residual=lambda r, v: model_residual(r.estimate, v, r.medium.time_factor),
                 annotate=lambda r, note: replace(r, estimate=with_note(r.estimate, note)), colour=False)
