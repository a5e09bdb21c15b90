"""Detection: the noise level of a residual, the matched-filter scan over arrival times, and the threshold
that scan must exceed for a given false-alarm probability."""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

#: Default false-alarm probability of a detection over one whole record.
FALSE_ALARM = 1e-3


def robust_sigma(residual) -> float:
    """White-noise σ of ``residual`` (shape (M,)) from the median absolute deviation of its first differences.

    The smooth echo barely changes the differences, so σ is not inflated by the signal being sought.
    Returns 0 for fewer than 4 samples.
    """
    d = np.diff(residual)
    if d.size < 3:
        return 0.0
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2.0))


def threshold(false_alarm: float, crossings: float) -> float:
    """Level ``u`` that the scan's ``max |z|`` exceeds with probability ``false_alarm`` on pure noise.

    Parameters
    ----------
    false_alarm : float
        False-alarm probability over the whole scan, in (0, 1).
    crossings : float
        Expected number of crossings of a unit level per ``exp(-u²/2)`` by the matched filter's output
        (Rice's formula: ``Σ T_j·√λ₂_j / π`` over scanned stretches ``T_j``, with ``λ₂ = Σṡ²/Σs²`` the
        template's mean-square angular frequency), so ``P(max|z| > u) ≈ crossings·e^(-u²/2)`` for large ``u``.

    Returns
    -------
    float
        The level; never below the single-trial two-sided level.
    """
    single = NormalDist().inv_cdf(1.0 - false_alarm / 2.0)
    if crossings <= false_alarm:
        return single
    return max(single, math.sqrt(2.0 * math.log(crossings / false_alarm)))


@dataclass(frozen=True)
class ScanPeak:
    """Best match of the scan: normalised correlation ``z`` at leading-peak time ``time`` against the template
    of grid point (``depth_index``, ``mass_index``); the indices are None when nothing was scanned."""

    z: float
    time: float | None
    depth_index: int | None
    mass_index: int | None


def scan(model, vi: float, t, r, w) -> tuple[ScanPeak, float]:
    """Matched-filter scan of arrival times with the calibrated light and heavy echo templates.

    Each grid depth's template is tried over the arrival times it stands for (halfway to its neighbours).

    Parameters
    ----------
    model : minefinder.table_model.TableModel
        The table's interpolants.
    vi : float
        Impulse velocity; the templates of the nearest calibrated vᵢ are used.
    t, r, w : ndarray, shape (M,)
        Uniform sample times, residual (record minus pristine response) and weights 1/σ² per sample.

    Returns
    -------
    (ScanPeak, float)
        The best ``|z|`` and the expected level crossings of the whole scan (for :func:`threshold`).
    """
    dt = t[1] - t[0]
    iv, wv = model.vi_weights(vi)
    iv = iv + (1 if wv > 0.5 else 0)
    light = int(np.argmin(np.abs(model.log_m - math.log(0.5))))
    heavy = int(np.argmin(np.abs(model.log_m - math.log(2.0))))
    masses = sorted({light, heavy})
    T = model.peak_time[iv]                                             # (D, M)
    best = ScanPeak(0.0, None, None, None)
    crossings = 0.0
    rw = r * w
    t_end = t[-1]
    for jd in range(model.depth.size):
        for jm in masses:
            # Arrival times this grid depth stands for: halfway to its neighbours.
            lo = 0.5 * (T[jd - 1, jm] + T[jd, jm]) if jd > 0 else T[jd, jm] - 0.5 * (T[1, jm] - T[0, jm])
            hi = 0.5 * (T[jd, jm] + T[jd + 1, jm]) if jd + 1 < model.depth.size else \
                T[jd, jm] + 0.5 * (T[jd, jm] - T[jd - 1, jm])
            if lo > t_end:
                continue
            # Template on the signal's time grid; sample i of s sits at (k0 + i)·dt relative to the peak.
            t0 = model.onset_time[iv, jd, jm] - model.template_pre
            length = model.template.shape[-1] * model.template_dt
            k0 = int(math.floor((t0 - T[jd, jm]) / dt))
            tk = (k0 + np.arange(int(length / dt) + 2)) * dt
            s = model.template_at(iv, jd, jm, tk + T[jd, jm])
            # Correlate: shift n puts the leading peak at time n·dt (zero padding outside the record).
            n_lo = max(int(math.floor(lo / dt)), 0)
            n_hi = min(int(math.ceil(hi / dt)), t.size - 1)
            if n_hi <= n_lo:
                continue
            a, b = n_lo + k0, n_hi + k0 + s.size
            pad_lo, pad_hi = max(0, -a), max(0, b - t.size)
            seg_rw = np.pad(rw[max(a, 0):min(b, t.size)], (pad_lo, pad_hi))
            seg_w = np.pad(w[max(a, 0):min(b, t.size)], (pad_lo, pad_hi))
            num = np.correlate(seg_rw, s, mode="valid")
            den = np.sqrt(np.correlate(seg_w, s * s, mode="valid"))
            shifts = np.arange(n_lo, n_hi + 1)
            with np.errstate(invalid="ignore", divide="ignore"):
                z = np.where(den > 0, num / den, 0.0)
            k = int(np.argmax(np.abs(z)))
            if abs(z[k]) > abs(best.z):
                best = ScanPeak(float(z[k]), float(shifts[k] * dt), jd, jm)
            # Light and heavy templates differ in shape: count each as its own process (an upper bound).
            sd = np.gradient(s, dt)
            lam2 = float(sd @ sd) / max(float(s @ s), 1e-300)
            crossings += (n_hi - n_lo + 1) * dt * math.sqrt(lam2) / math.pi
    return best, crossings
