"""Coloured noise and slow baseline drift: seeded test draws, and the model of both fitted to a residual.

A sensor's record is rarely the simulator's response plus white noise: geophones and vibrometers add a noise
whose spectrum falls with frequency (1/f, 1/f², an AR process) and a baseline that wanders slowly. The model
here has two components, each chosen by evidence (BIC) and off when the residual does not need it:

* **drift** — a smooth baseline with few degrees of freedom, a cubic B-spline with knots every
  ``spacing`` time units (:data:`DRIFT_SPACINGS`; ``spacing=None`` is a constant), fitted by iteratively
  reweighted least squares (Tukey's biweight) so that an echo, short against the knot spacing, is an outlier
  to it rather than a part of it;
* **colour** — an AR(p) model of what the drift leaves (Yule–Walker, ``p ≤`` :data:`MAX_AR_ORDER`) and its
  prewhitening filter (:meth:`NoiseModel.whiten`).

:func:`coloured_noise` and :func:`smooth_drift` draw the test records' noise and drift from a seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .noise import MAD_TO_SIGMA

#: Knot spacings (time units) of the drift's B-spline, coarsest first; the evidence picks one or none.
DRIFT_SPACINGS = (None, 40.0, 20.0, 10.0, 6.0, 4.0, 3.0, 2.0)
#: Highest AR order fitted to the detrended residual.
MAX_AR_ORDER = 4
#: Longest correlation time (time units) of the AR noise: slower wandering is drift (an echo lasts ~1–2).
MAX_CORRELATION_TIME = 0.5
#: Tukey biweight tuning constant (in robust σ): an echo several σ out carries no weight in the drift fit.
BIWEIGHT_C = 4.685


def coloured_noise(kind: str, size: int, rng, *, phi: float = 0.95) -> np.ndarray:
    """Unit-variance coloured noise of ``size`` samples (shape (size,)).

    Parameters
    ----------
    kind : {"white", "pink", "brown", "ar1"}
        ``"pink"``: power ∝ 1/f; ``"brown"``: ∝ 1/f² (both by spectral shaping of white noise with the FFT, the
        zero frequency removed); ``"ar1"``: ``x[k] = φ·x[k−1] + e[k]`` started in its stationary state.
    rng : numpy.random.Generator
    phi : float
        The AR(1) coefficient, in (−1, 1).
    """
    if kind == "white":
        return rng.standard_normal(size)
    if kind == "ar1":
        from scipy.signal import lfilter

        e = rng.standard_normal(size)
        e[0] /= math.sqrt(1.0 - phi * phi)
        x = lfilter([1.0], [1.0, -phi], e)
        return x / x.std()
    power = {"pink": 1.0, "brown": 2.0}[kind]
    spec = np.fft.rfft(rng.standard_normal(size))
    f = np.fft.rfftfreq(size)
    f[0] = np.inf                       # no DC: a constant offset is a separate effect
    x = np.fft.irfft(spec * f ** (-0.5 * power), size)
    return x / x.std()


def smooth_drift(t, amplitude: float, rng, *, components: int = 3, min_period: float = 5.0) -> np.ndarray:
    """A slow baseline (shape like ``t``): a sum of ``components`` sinusoids of periods ``min_period`` to four
    record lengths, random phases, scaled so its largest magnitude is ``amplitude`` (velocity units)."""
    t = np.asarray(t, float)
    span = max(float(t[-1] - t[0]), min_period)
    periods = np.exp(rng.uniform(math.log(min_period), math.log(4.0 * span), components))
    d = sum(rng.uniform(0.3, 1.0) * np.sin(2 * np.pi * t / p + rng.uniform(0, 2 * np.pi)) for p in periods)
    return amplitude * d / np.max(np.abs(d))


def spline_basis(t, spacing: float | None) -> np.ndarray:
    """Design matrix (shape (M, K)) of a cubic B-spline with knots every ``spacing`` time units over ``t``
    (``None``: one constant column)."""
    t = np.asarray(t, float)
    if spacing is None:
        return np.ones((t.size, 1))
    from scipy.interpolate import BSpline

    lo, hi = float(t[0]), float(t[-1])
    n = max(1, int(math.ceil((hi - lo) / spacing)))
    inner = np.linspace(lo, hi, n + 1)
    knots = np.r_[[lo] * 3, inner, [hi] * 3]
    return BSpline.design_matrix(np.clip(t, lo, hi), knots, 3).toarray()


def robust_baseline(t, r, spacing: float | None, *, iterations: int = 8, mask=None):
    """The drift of ``r`` (shape (M,)) on the spline of ``spacing``: ``(baseline, scale)`` with the biweight
    IRLS fit and the robust σ of what it leaves (velocity units). Samples where ``mask`` (bool, shape (M,)) is
    False carry no weight; the baseline is evaluated there too."""
    B = spline_basis(t, spacing)
    fit = np.ones(r.size, bool) if mask is None else np.asarray(mask, bool)
    w = fit.astype(float)
    base = np.zeros(r.size)
    scale = 0.0
    for _ in range(iterations):
        sw = np.sqrt(w)
        coef, *_ = np.linalg.lstsq(B * sw[:, None], r * sw, rcond=None)
        base = B @ coef
        e = r - base
        ef = e[fit]
        scale = MAD_TO_SIGMA * float(np.median(np.abs(ef - np.median(ef)))) or 1e-300
        u = e / (BIWEIGHT_C * scale)
        w = np.where(fit & (np.abs(u) < 1.0), (1.0 - u * u) ** 2, 0.0)
    return base, scale


def ar_fit(x, order: int):
    """Yule–Walker AR(``order``) of ``x`` (shape (M,)): ``(a, σ_e)``, the whitening filter's coefficients
    ``[1, −φ₁, …, −φ_p]`` and the innovation σ."""
    x = np.asarray(x, float) - np.mean(x)
    n = x.size
    acf = np.array([np.dot(x[: n - k], x[k:]) / n for k in range(order + 1)])
    if order == 0 or acf[0] <= 0:
        return np.array([1.0]), math.sqrt(max(acf[0], 0.0))
    from scipy.linalg import solve_toeplitz

    phi = solve_toeplitz(acf[:order], acf[1: order + 1])
    var = float(acf[0] - np.dot(phi, acf[1: order + 1]))
    return np.r_[1.0, -phi], math.sqrt(max(var, 1e-300))


def correlation_time(a, dt: float) -> float:
    """e-folding time (time units) of the slowest pole of the AR whitening filter ``a`` at sample interval ``dt``
    (0 for white; ∞ for a unit or explosive root)."""
    if len(a) < 2:
        return 0.0
    rho = float(np.max(np.abs(np.roots(a))))
    return math.inf if rho >= 1.0 else (-dt / math.log(rho) if rho > 0 else 0.0)


@dataclass(frozen=True)
class NoiseModel:
    """A residual's noise: its drift (``baseline``, shape (M,)) and its AR whitening filter ``ar``.

    Attributes
    ----------
    baseline : ndarray, shape (M,)
        The fitted drift (zeros when off), velocity units.
    spacing : float or None
        The drift spline's knot spacing (time units); None with ``drift_order`` 0 is a constant, and
        ``drift_order`` −1 means no drift.
    drift_order : int
        Drift coefficients fitted (0: none).
    ar : ndarray, shape (p + 1,)
        Whitening filter ``[1, −φ₁, …]`` (``[1]``: white).
    innovation_sigma : float
        σ of the whitened residual (velocity units).
    """

    baseline: np.ndarray
    spacing: float | None
    drift_order: int
    ar: np.ndarray
    innovation_sigma: float

    @property
    def coloured(self) -> bool:
        return self.ar.size > 1

    @property
    def has_drift(self) -> bool:
        return self.drift_order > 0

    def whiten(self, x) -> np.ndarray:
        """``x`` (shape (M,)) through the whitening filter (unchanged when white)."""
        if not self.coloured:
            return np.asarray(x, float)
        from scipy.signal import lfilter

        return lfilter(self.ar, [1.0], np.asarray(x, float))


def fit_noise_model(t, r, *, spacings=DRIFT_SPACINGS, max_order: int = MAX_AR_ORDER) -> NoiseModel:
    """The drift and colour of a residual ``r`` (record minus model, shape (M,)) chosen by BIC.

    The drift's knot spacing (or none) and the AR order are chosen jointly: each candidate's Gaussian
    log-likelihood is that of its AR innovations on the detrended residual (clipped at 4 robust σ, so echoes
    left in it do not decide), penalised by ``k·ln M`` for its drift coefficients and AR order. With neither needed the model
    is white and drift-free.
    """
    from scipy.signal import lfilter

    t = np.asarray(t, float)
    r = np.asarray(r, float)
    n = r.size
    dt = float(t[1] - t[0])
    best, best_bic = None, math.inf
    for spacing in ("off",) + tuple(spacings):
        if spacing == "off":
            base, k_drift = np.zeros(n), 0
        else:
            base, _ = robust_baseline(t, r, spacing)
            k_drift = 1 if spacing is None else int(math.ceil((t[-1] - t[0]) / spacing)) + 3
        e = r - base
        ec = _clipped(e)
        for p in range(max_order + 1):
            a, _ = ar_fit(ec, p)
            if correlation_time(a, dt) > MAX_CORRELATION_TIME:
                continue            # a near-unit root is a drift, and the spline's to model
            w = lfilter(a, [1.0], ec)[p:]
            s = float(np.sqrt(np.mean(w * w)))
            bic = w.size * math.log(max(s, 1e-300) ** 2) + (k_drift + p) * math.log(n)
            if bic < best_bic:
                best_bic, best = bic, (spacing, k_drift, p, base, a, s)
    spacing, k_drift, p, base, a, s = best
    return NoiseModel(base, None if spacing == "off" else spacing, k_drift, a, s)


def _clipped(e):
    """``e`` with samples beyond 4 robust σ clipped (an echo left in it must not set the AR model)."""
    c = np.median(e)
    s = MAD_TO_SIGMA * float(np.median(np.abs(e - c))) or 1e-300
    return np.clip(e, c - 4 * s, c + 4 * s)
