"""The record checked against the medium and the impulse: vᵢ and the contact exponent from the head wave.

Every candidate medium (the shipped tables' base scenes, one per exponent, or a given medium) is simulated on
a :data:`HEAD_GRAINS`-grain chain for the record's first :data:`HEAD_END` time units (no echo from any
searched depth arrives that early, and the light cone makes the run short); ``vᵢ`` is fitted by Gauss–Newton,
and the media are compared by reduced χ² against noise plus the head-wave model floor :data:`FLOOR_HEAD`
(two correct integrators differ by up to 2.6e-5·vᵢ there). The table's interpolated pristine response is not
used: its interpolation error in vᵢ would swamp the comparison.
"""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import EstimateError
from .codes import CodedWarning
from .scan import FLOOR_HEAD
from .simmodel import RecordModel
from .source import first_motion, first_speed

#: Head-wave window (time units from the impulse) and the chain simulated for it.
HEAD_END = 1.0
#: Grains of the short chain simulated for the head wave (its wall echo returns after ~5 time units).
HEAD_GRAINS = 160
#: Head-wave samples beyond the parameters fitted to them that a record must hold.
EXTRA_HEAD_SAMPLES = 3
#: Another medium must fit this many times better (and the given one be this bad) to contradict a given one.
CONTRADICT_RATIO, CONTRADICT_RCHI2 = 10.0, 4.0


#: Largest median after the head wave, per vᵢ, of a record with no baseline: the medium's own tail and the
#: echoes, multiples and codas of what it holds (measured ≤ 3e-4 on pristine 30-unit records, n = 2.5–3,
#: vᵢ = 0.02–0.1; ≤ 1.1e-3 on 26 records of single objects at depths 30–945 recorded for 5–35 time units, the
#: shallow objects' short records the largest): a median beyond three times it is a baseline.
PRISTINE_MEDIAN = 1.1e-3


def median_offset(t, v, vi):
    """A constant offset of the record seen without a model: the median of ``v`` after the head wave, when it
    exceeds :data:`PRISTINE_MEDIAN`·vᵢ by more than twice (else 0: the medium's own tail could hold it).

    Parameters
    ----------
    t, v : ndarray, shape (M,)
        The record from the impulse (velocity units).
    vi : float
        The impulse, or a first guess of it (> 0).

    Returns
    -------
    float
        Velocity units.
    """
    late = v[t > HEAD_END]
    if late.size < 8:
        return 0.0
    c = float(np.median(late))
    return c if abs(c) > 3.0 * PRISTINE_MEDIAN * vi else 0.0


def residual_offset(r, t, sigma, floor):
    """A constant baseline left in the residual ``r`` = record − pristine model (shape (M,)) after the head wave:
    ``(c, σ_c)``, the median and its standard error (white noise ``sigma`` over the samples, the model's
    correlated floor ``floor`` in quadrature), with ``c = 0`` when it is within 4 σ_c of zero."""
    late = r[t > HEAD_END]
    if late.size < 8:
        return 0.0, 0.0
    c = float(np.median(late))
    sc = math.hypot(1.2533 * sigma / math.sqrt(late.size), floor)
    return (c if abs(c) > 4.0 * sc else 0.0), sc


def fit_vi(base_scene, t, v, vi0, sigma, count=5, iterations=5):
    """Fit vᵢ to the record's head wave for the medium ``base_scene``.

    Parameters
    ----------
    base_scene : Scene
    t, v : ndarray, shape (M,)
        The record (program units).
    vi0 : float
        Starting vᵢ (> 0).
    sigma : float
        Noise σ of the record.

    Returns
    -------
    vi, sigma_vi, rchi2 : float
        Fitted vᵢ, its standard error and the reduced χ² of the fit.
    """
    sel = t <= HEAD_END + 1e-9
    tt, vv = t[sel], v[sel]
    vi = float(vi0)
    F = 1.0
    dt = None
    for _ in range(iterations):
        rm = RecordModel(base_scene, vi, tt, count=count, dt=dt)
        dt = rm.dt
        y = rm.signal([], HEAD_GRAINS)
        y2 = RecordModel(base_scene, vi * (1 + 1e-4), tt, count=count, dt=dt).signal([], HEAD_GRAINS)
        dy = (y2 - y) / (1e-4 * vi)
        var = sigma**2 + (FLOOR_HEAD * vi) ** 2
        F = float(np.sum(dy * dy) / var)
        step = float(np.clip(np.sum(dy * (vv - y)) / var / F, -0.3 * vi, 0.3 * vi))
        vi += step
        if abs(step) < 1e-6 * vi:
            break
    y = RecordModel(base_scene, vi, tt, count=count, dt=dt).signal([], HEAD_GRAINS)
    var = sigma**2 + (FLOOR_HEAD * vi) ** 2
    rchi2 = float(np.sum((vv - y) ** 2) / var) / max(tt.size - 1, 1)
    return vi, math.sqrt(1.0 / F), rchi2


def choose_medium(media, t, v, vi0, sigma, given=None):
    """Fit every medium's head wave and choose one.

    Parameters
    ----------
    media : dict
        Exponent → base scene.
    t, v : ndarray
        The record.
    vi0 : float
        Starting vᵢ.
    sigma : float
        Noise σ.
    given : float, optional
        The caller's exponent. It is used unless another medium fits the head wave clearly better
        (:data:`CONTRADICT_RATIO`), in which case that one is used and a warning says so.

    Returns
    -------
    chosen : float
        Exponent used.
    head : dict
        Exponent → (vi, sigma_vi, rchi2).
    warnings : list of CodedWarning
    """
    head = {k: fit_vi(sc, t, v, vi0, sigma) for k, sc in media.items()}
    best = min(head, key=lambda k: head[k][2])
    warnings = []
    chosen = best if given is None else given
    if given is not None and given != best and exponent_contradicted(head[given][2], head[best][2]):
        warnings.append(exponent_warning(given, head[given][2], best, head[best][2]))
        chosen = best
    return chosen, head, warnings


def exponent_contradicted(rchi2_given: float, rchi2_best: float) -> bool:
    """Whether a given contact exponent is contradicted by the head wave: its reduced χ² is beyond what noise
    allows (:data:`CONTRADICT_RCHI2`) and another exponent's is :data:`CONTRADICT_RATIO` times smaller.

    The one rule for a given exponent, whichever medium the record is read in (the table's or a fitted one)."""
    return rchi2_given > CONTRADICT_RCHI2 and rchi2_given > CONTRADICT_RATIO * rchi2_best


def exponent_warning(given: float, rchi2_given: float, best: float, rchi2_best: float) -> CodedWarning:
    """The warning (``exponent_replaced``) that a given exponent was replaced by the one the head wave fits."""
    return CodedWarning(f"the given exponent {given:g} is contradicted by the record's head wave (reduced chi2 "
                        f"{rchi2_given:.3g}, against {rchi2_best:.3g} for {best:g}): exponent {best:g} was used",
                        "exponent_replaced")


def head_window_samples(t_hi: float, t_end: float, ds: float, parameters: int) -> int:
    """Samples (the impulse's included) of a head-wave window ending at ``t_hi``, lengthened to hold
    :data:`EXTRA_HEAD_SAMPLES` more than ``parameters`` as far as :data:`HEAD_END`: a coarsely
    sampled record (the model is simulated on its own grid) is fitted from as few samples as that.

    Raises
    ------
    EstimateError
        When even :data:`HEAD_END` holds too few samples (naming the sampling interval needed), or the record
        is shorter than the window (``parameter="signal"``).
    """
    need = parameters + EXTRA_HEAD_SAMPLES + 1
    if (need - 1) * ds > HEAD_END + 1e-9 * ds:
        raise EstimateError(f"the record is sampled every {ds:.3g} time units: its head wave's first {HEAD_END:g} "
                            f"time unit holds {int(HEAD_END / ds + 1e-9)} samples after the impulse, and fitting "
                            f"its {parameters} medium parameters needs {need - 1} (a sampling interval of at most "
                            f"{HEAD_END / (need - 1):.3g})", parameter="signal")
    m = int(math.floor(min(max(t_hi, (need - 1) * ds), t_end) / ds + 1e-9)) + 1
    if m < need:
        raise EstimateError(f"the record ({t_end:.3g} time units) is shorter than the head-wave window "
                            f"({(need - 1) * ds:.3g})", parameter="signal")
    return m


def start_speed(scene, t, v, vi=None):
    """The first guess of the source's speed: ``vi`` when given; ``−v(0)`` for a record that starts at the kick;
    for one that starts at rest (a striker or an instrument the medium ``scene`` describes), the scene's source
    speed scaled to the record's head wave (:func:`~.source.first_speed`)."""
    if vi is not None:
        return float(vi)
    if scene is None or not first_motion(t, v)[0]:
        return -float(v[0])
    s0 = float(scene.impulse.speed)
    sel = t <= t[0] + HEAD_END
    head = RecordModel(scene, s0, t[sel]).signal([], HEAD_GRAINS)
    return first_speed(t[sel], v[sel], head, s0)
