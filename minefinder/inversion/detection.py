"""Detection: the matched-filter scan over arrival times and the threshold that scan must exceed for a given
false-alarm probability (the residual's noise level is :func:`minefinder.echo.noise.robust_sigma`)."""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

#: Default false-alarm probability of a detection over one whole record.
FALSE_ALARM = 1e-3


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


def bank_entry(k0: int, s, lo: float, hi: float, dt: float, tag) -> dict:
    """One template of a :class:`TemplateBank`: samples ``s`` at ``(k0 + i)·dt`` relative to its leading peak,
    normalised to a unit leading peak, tried for peak times in ``[lo, hi]``; ``tag`` says what it stands for."""
    s = np.asarray(s, dtype=float)
    k_peak = -k0
    lead = float(s[k_peak]) if 0 <= k_peak < s.size else 0.0
    if lead == 0:
        lead = float(np.max(np.abs(s))) or 1.0
    s = s / lead
    sd = np.gradient(s, dt)
    lam = math.sqrt(float(sd @ sd) / max(float(s @ s), 1e-300))
    return dict(k0=int(k0), s=s, lo=float(lo), hi=float(hi), tag=tag, lam=lam)


class TemplateBank:
    """Echo templates on a record's sample grid, each tried over its own range of leading-peak times.

    Parameters
    ----------
    dt : float
        The record's sample interval.
    entries : list of dict
        From :func:`bank_entry`.
    """

    def __init__(self, dt, entries):
        self.dt = float(dt)
        self.entries = list(entries)

    @classmethod
    def objects(cls, model, vi, dt, masses=(0.5, 2.0)):
        """Light and heavy templates of every depth of a table (nearest calibrated vᵢ), each covering the
        arrival times halfway to its neighbours'."""
        iv = int(np.argmin(np.abs(model.log_vi - math.log(vi))))
        entries = []
        length = model.template.shape[-1] * model.template_dt
        for mass in masses:
            jm = int(np.argmin(np.abs(model.log_m - math.log(mass))))
            T = model.peak_time[iv, :, jm]
            for jd in range(model.depth.size):
                lo = 0.5 * (T[jd - 1] + T[jd]) if jd > 0 else T[0] - 0.5 * (T[1] - T[0])
                hi = 0.5 * (T[jd] + T[jd + 1]) if jd + 1 < T.size else T[jd] + 0.5 * (T[jd] - T[jd - 1])
                k0 = int(math.floor((model.onset_time[iv, jd, jm] - model.template_pre - T[jd]) / dt))
                tk = (k0 + np.arange(int(length / dt) + 2)) * dt
                s = model.template_at(iv, jd, jm, tk + T[jd])
                entries.append(bank_entry(k0, s, lo, hi, dt, ("object", jd, jm)))
        return cls(dt, entries)

    def trials(self, t_lo, t_hi, t_end):
        """Expected crossings of a unit level (Rice) of a scan over peak times ``[t_lo, t_hi]`` (for
        :func:`threshold`), the record ending at ``t_end``."""
        total = 0.0
        for e in self.entries:
            lo, hi = max(e["lo"], t_lo), min(e["hi"], t_hi, t_end)
            if hi > lo:
                total += (hi - lo + self.dt) * e["lam"] / math.pi
        return total

    def scan(self, r, w, floor, t_lo, t_hi):
        """Best statistic per shift over the bank, for leading-peak times in ``[t_lo, t_hi]``.

        Parameters
        ----------
        r, w : ndarray, shape (M,)
            Residual and inverse per-sample variance.
        floor : ndarray, shape (M,) or None
            Model-error floor of a unit-peak echo's amplitude at each arrival time (see :func:`scan`).
        t_lo, t_hi : float

        Returns
        -------
        dict or None
            Arrays over shifts: ``t`` (peak time), ``z``, ``a`` (fitted leading-peak amplitude), ``idx``
            (entry); None when nothing lies in the range.
        """
        dt = self.dt
        n = r.size
        n0 = max(int(math.floor(t_lo / dt)), 0)
        n1 = min(int(math.ceil(t_hi / dt)), n - 1)
        if n1 <= n0:
            return None
        z = np.zeros(n1 - n0 + 1)
        a = np.zeros_like(z)
        idx = np.full(z.size, -1)
        rw = r * w
        for i, e in enumerate(self.entries):
            m_lo = max(int(math.floor(max(e["lo"], t_lo) / dt)), n0)
            m_hi = min(int(math.ceil(min(e["hi"], t_hi) / dt)), n1)
            if m_hi < m_lo:
                continue
            s = e["s"]
            aa, bb = m_lo + e["k0"], m_hi + e["k0"] + s.size
            pad = (max(0, -aa), max(0, bb - n))
            num = np.correlate(np.pad(rw[max(aa, 0):min(bb, n)], pad), s, mode="valid")
            den = np.correlate(np.pad(w[max(aa, 0):min(bb, n)], pad), s * s, mode="valid")
            fl2 = 0.0 if floor is None else floor[m_lo:m_hi + 1] ** 2
            with np.errstate(invalid="ignore", divide="ignore"):
                ahat = np.where(den > 0, num / den, 0.0)
                zz = np.where(den > 0, ahat / np.sqrt(1.0 / den + fl2), 0.0)
            sl = slice(m_lo - n0, m_hi - n0 + 1)
            better = np.abs(zz) > np.abs(z[sl])
            z[sl] = np.where(better, zz, z[sl])
            a[sl] = np.where(better, ahat, a[sl])
            idx[sl] = np.where(better, i, idx[sl])
        return dict(z=z, a=a, idx=idx, t=(n0 + np.arange(z.size)) * dt)


def local_peaks(z, level):
    """Indices of the local maxima of ``|z|`` (shape (K,)) above ``level``, strongest first."""
    az = np.abs(np.asarray(z))
    if az.size < 3:
        return np.flatnonzero(az > level)
    pk = np.flatnonzero((az[1:-1] >= az[:-2]) & (az[1:-1] >= az[2:]) & (az[1:-1] > level)) + 1
    return pk[np.argsort(-az[pk])]
