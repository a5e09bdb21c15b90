"""The one definition of an echo: its search window, onset, leading peak and features.

Calibration, inversion, ``simulate``'s summary and the benchmarks all use this module.

Definitions (program units; velocity positive upward):

* **echo** — the surface signal minus the pristine chain's signal for the same impulse.
* **onset** — the first sample at which ``|echo|`` exceeds the detection threshold
  ``max(threshold_fraction · max|echo|, noise_factor · σ)``.
* **leading peak** ``v_r`` — the first local extremum of the echo after the onset (signed; a light
  reflector's echo first moves the top grain *down*, so its ``v_r < 0``; a heavy one's moves it up), located
  to sub-sample precision by a parabola through the three samples around it. This is the paper's returned
  leading-peak velocity. Taking the echo's largest excursion instead mixes in later, differently scaled
  lobes and gives a wrong depth exponent (≈ 0.3 instead of ≈ 0.42 for Hertz).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..base.errors import SignalError
from ..base.peaks import parabolic_vertex

#: Default onset threshold as a fraction of the echo's largest excursion.
THRESHOLD_FRACTION = 0.1


@dataclass(frozen=True)
class EchoFeatures:
    """Features of one echo (times in the signal's time unit, velocities in its velocity unit)."""

    onset_time: float
    peak_time: float
    peak_velocity: float
    polarity: int          # sign of the leading peak: -1 (top grain pushed down: light) or +1
    max_abs: float         # largest |echo| in the searched window

    def to_dict(self) -> dict:
        return asdict(self)


def parabolic_peak(t, y, i):
    """Sub-sample time and value of the extremum at sample ``i`` of ``y`` on the uniform times ``t``.

    The vertex of the parabola through samples ``i-1, i, i+1`` (:func:`~minefinder.base.peaks.parabolic_vertex`,
    offset clipped to one step); at either end of the record, sample ``i`` itself. Returns ``(time, value)``.
    """
    if i <= 0 or i >= len(y) - 1:
        return float(t[i]), float(y[i])
    off, value = parabolic_vertex(y[i - 1], y[i], y[i + 1])
    dt = t[1] - t[0]
    return float(t[i] + off * dt), float(value)


def lead_time(echo, dt, span=1.0):
    """Leading-extremum time of an echo sampled on a uniform grid from 0 (time units).

    Parameters
    ----------
    echo : ndarray, shape (M,)
        The echo (signal minus pristine signal), ``echo[k]`` at time ``k·dt``.
    dt : float
        Sample step (time units).
    span : float
        After the onset (the first sample above 1e-6 of the largest ``|echo|``), the extremum sought is the
        first one above 30 % of the largest ``|echo|`` within ``span`` time units.

    Returns
    -------
    float
        Time of that extremum of ``|echo|``, located by the parabola through its neighbours (sub-sample,
        unclipped); 0 for an echo that is zero everywhere.
    """
    a = np.abs(echo)
    top = float(a.max()) if a.size else 0.0
    if top == 0:
        return 0.0
    k0 = int(np.flatnonzero(a > 1e-6 * top)[0])
    w = a[k0:k0 + int(span / dt) + 1]
    k = k0 + int(np.flatnonzero(w > 0.3 * float(w.max()))[0])
    while k + 1 < a.size and a[k + 1] >= a[k]:
        k += 1
    off = 0.0
    if 0 < k < a.size - 1:
        off = parabolic_vertex(a[k - 1], a[k], a[k + 1], clip=None)[0]
    return (k + off) * dt


def leading_extremum(t, echo, start, threshold):
    """First local extremum of ``echo`` at or after index ``start`` where ``|echo| > threshold``.

    Returns ``(onset_index, peak_index)`` or ``None`` when the echo never crosses the threshold.
    """
    above = np.flatnonzero(np.abs(echo[start:]) > threshold)
    if above.size == 0:
        return None
    i0 = start + int(above[0])
    sign = 1.0 if echo[i0] > 0 else -1.0
    s = sign * echo
    i = i0
    n = len(echo)
    while i + 1 < n and s[i + 1] >= s[i]:
        i += 1
    return i0, i


def echo_features(t, echo, *, t_min=0.0, t_max=None, threshold_fraction=THRESHOLD_FRACTION,
                  noise_sigma=0.0, noise_factor=5.0) -> EchoFeatures | None:
    """Onset, leading peak and polarity of an echo within ``[t_min, t_max]``.

    Parameters
    ----------
    t, echo : ndarray, shape (M,)
        Uniform sample times and the echo (signal minus pristine signal).
    t_min, t_max : float
        Search window (defaults: the whole record).
    threshold_fraction : float
        Onset threshold as a fraction of the window's largest ``|echo|``.
    noise_sigma, noise_factor : float
        The threshold is at least ``noise_factor * noise_sigma``.

    Returns
    -------
    EchoFeatures or None
        None when nothing in the window exceeds the threshold.
    """
    t = np.asarray(t, dtype=float)
    echo = np.asarray(echo, dtype=float)
    if t.shape != echo.shape or t.ndim != 1:
        raise SignalError("time and echo arrays must be 1-D and of equal length")
    lo = int(np.searchsorted(t, t_min, side="left"))
    hi = len(t) if t_max is None else int(np.searchsorted(t, t_max, side="right"))
    if hi - lo < 3:
        return None
    window = echo[lo:hi]
    max_abs = float(np.max(np.abs(window)))
    threshold = max(threshold_fraction * max_abs, noise_factor * noise_sigma)
    if max_abs <= threshold or max_abs == 0.0:
        return None
    found = leading_extremum(t[lo:hi], window, 0, threshold)
    if found is None:
        return None
    i0, ip = found
    tp, vp = parabolic_peak(t[lo:hi], window, ip)
    return EchoFeatures(onset_time=float(t[lo + i0]), peak_time=tp, peak_velocity=vp,
                        polarity=1 if vp > 0 else -1, max_abs=max_abs)


# -- the search window ----------------------------------------------------------------------------------------
BOTTOM_GUARD = 0.1
"""Time units before the bottom echo's onset where the search for buried objects' echoes ends."""

PREDICTED_ONSET_FRACTION = 0.97
"""The bottom echo's onset as a fraction of the linear round-trip time to the bottom (the dispersed front
runs ahead of the small-amplitude sound speed's travel time)."""


def predicted_bottom_onset(round_trip_time: float) -> float:
    """Onset of the bottom's echo predicted from the linear round-trip time to the bottom (time units)."""
    return PREDICTED_ONSET_FRACTION * float(round_trip_time)


def search_end(record_end: float, bottom_onset: float | None = None) -> float:
    """Last time (time units) at which echoes of buried objects are searched.

    Parameters
    ----------
    record_end : float
        Last sample time of the record.
    bottom_onset : float or None
        Onset of the bottom's echo (measured, or :func:`predicted_bottom_onset`); None or inf when the
        record has no bottom echo.

    Returns
    -------
    float
        ``min(record_end, bottom_onset - BOTTOM_GUARD)``: after the bottom's echo the top contacts are hit
        again and the signal no longer carries the buried objects alone.
    """
    end = float(record_end)
    if bottom_onset is not None and math.isfinite(bottom_onset):
        end = min(end, float(bottom_onset) - BOTTOM_GUARD)
    return end


POLARITY_NAMES = {-1: "downward first: light reflector", 1: "upward first: heavy reflector"}


def first_echo(t, v, pristine_v, *, bottom_onset: float | None = None) -> dict | None:
    """Features of the first echo of a record against its pristine twin (``None`` when there is none).

    Parameters
    ----------
    t, v : ndarray, shape (M,)
        Record times and top-grain velocities.
    pristine_v : ndarray, shape (>= M,)
        The pristine twin's top-grain velocity on the same times.
    bottom_onset : float or None
        Onset of the bottom's echo; the search ends :data:`BOTTOM_GUARD` before it.

    Returns
    -------
    dict or None
        :class:`EchoFeatures` as a dict plus ``polarity_name``.
    """
    t = np.asarray(t, dtype=float)
    echo = np.asarray(v, dtype=float) - np.asarray(pristine_v, dtype=float)[: t.size]
    feats = echo_features(t, echo, t_max=search_end(t[-1], bottom_onset))
    if feats is None:
        return None
    d = feats.to_dict()
    d["polarity_name"] = POLARITY_NAMES[feats.polarity]
    return d
