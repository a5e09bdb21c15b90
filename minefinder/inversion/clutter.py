"""Clutter of disordered media: its level and time correlation, and a prewhitened matched filter.

A chain whose grains differ by a few % in mass or size scatters the down-going pulse at every grain: the
surface sees a smooth, correlated *clutter*. It is not white noise, so a white-noise detector (σ from the
median absolute first difference) reads a disordered pristine chain's clutter as an echo. :func:`clutter_scan`

1. takes the residual ``r = record − background`` in the table's medium (background: the fitted ordered
   medium's pristine response, :func:`~minefinder.inversion.medium_fit.pristine_background`), decimated to
   ``dt_c`` (0.005) by a boxcar;
2. estimates its level ``σ_c(t)`` outside the candidate echo: the larger of a power law ``c·t^q`` (log-log
   least squares on 1-time-unit running RMS values) and the running RMS itself, over a floor ``floor·vᵢ``;
3. models ``r/σ_c`` as a stationary AR(``order``) process whose coefficients come from the covariance of
   lag-embedded vectors, estimated with scikit-learn's :class:`~sklearn.covariance.LedoitWolf` (default) or
   :class:`~sklearn.covariance.OAS` shrinkage: the lag covariance of smooth clutter is nearly singular, and
   the plain sample covariance (``"none"``) whitens it badly (pristine statistics 8–34, mislocated echoes);
4. correlates the whitened residual with the table's light and heavy echo templates (standardised and
   whitened the same way) over the arrival times each depth stands for; ``z`` is the largest normalised
   correlation (unit variance under pure clutter), compared with Rice's level for ``false_alarm`` times
   ``threshold_factor`` (:data:`THRESHOLD_FACTOR`, measured on an ensemble of pristine disordered chains:
   clutter is heavier-tailed and less stationary than Gaussian noise);
5. masks the strongest candidate's span ``[T − 0.5, T + mask_after]`` and repeats 2–4 (three passes), so an
   echo does not inflate the clutter estimate that judges it.

``hidden_level`` is the smallest leading-peak amplitude per ``vᵢ`` that would pass the threshold at the
deepest scanned arrival: the warning "echoes weaker than X·vi are hidden by the medium's own scattering".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
import numpy as np

from .codes import CodedWarning
from .detection import threshold as _threshold

#: Decimated sample interval of the clutter analysis (table time units).
CLUTTER_DT = 0.005
#: AR order of the clutter's correlation model (0.1 time units at CLUTTER_DT).
AR_ORDER = 20
#: A residual counts as the medium's scattering when its correlation time exceeds this many samples (of the
#: decimated series or the record, the coarser): white noise measures 0.003–0.005 time units, the fit's own
#: residual around two fitted echoes under white noise 0.011, disorder of 0.5–1 % 0.024–0.03.
CORRELATED = 3.0

#: Clutter floor per vᵢ: below this the record is as clean as the simulator itself.
CLUTTER_FLOOR = 1e-5
#: Multiplies the Gaussian (Rice) threshold; see the README's disorder table for the ensemble it comes from.
THRESHOLD_FACTOR = 3.0
#: Stop this long before the wall's echo.
WALL_MARGIN = 0.2


@dataclass
class ClutterResult:
    """Outcome of :func:`clutter_scan` (table medium's units).

    Attributes
    ----------
    detected : bool
    z, threshold : float
        Largest prewhitened matched-filter statistic and its detection threshold.
    arrival_time : float or None
        Leading-peak time of the best candidate.
    level_coef, level_exponent : float
        ``σ_c(t) = level_coef · t**level_exponent`` (velocity units).
    corr_time : float
        Clutter correlation time (integral of the autocorrelation to its first zero).
    hidden_level : float
        Smallest detectable leading-peak amplitude at the last scanned arrival, per vᵢ.
    hidden_depth : float or None
        Shallowest table depth whose mass-0.5 echo falls below the detectable amplitude.
    warning : str
    ar : ndarray
        Whitening filter ``[1, -φ1, ..., -φp]``.
    profile_depth, profile_z : ndarray, shape (D,)
        Scanned table depths and, at each, the largest ``|z|`` of the light and heavy templates over the
        arrivals that depth stands for (the last pass's).
    profile_amin : ndarray, shape (D,)
        The smallest leading-peak amplitude (velocity units) that would reach the threshold at each scanned
        depth (the light template's; ``hidden_level`` is its last entry per vᵢ).
    """

    detected: bool
    z: float
    threshold: float
    arrival_time: float | None
    level_coef: float
    level_exponent: float
    corr_time: float
    hidden_level: float
    hidden_depth: float | None
    warning: str
    ar: np.ndarray = field(repr=False)
    vi: float = 0.0
    profile_depth: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    profile_z: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    profile_amin: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    def below_scan(self, depth: float) -> bool:
        """Whether ``depth`` lies below every scanned depth (the scan stops at the table's deepest depth and
        before the table's wall echo), so the scan has no verdict on an echo from there."""
        d = self.profile_depth
        return d.size > 0 and depth > d[-1] + 1.0

    def z_at(self, depth: float) -> float:
        """Largest scanned ``|z|`` of the two scanned depths that bracket ``depth`` (0 outside the scan)."""
        d = self.profile_depth
        if d.size == 0 or depth < d[0] - 1.0 or depth > d[-1] + 1.0:
            return 0.0
        k = int(np.searchsorted(d, depth))
        return float(self.profile_z[max(k - 1, 0): k + 1].max())

    def detectable_at(self, depth: float) -> float:
        """Smallest leading-peak amplitude (velocity units) the threshold lets through at ``depth`` (0 outside
        the scan): interpolated between the scanned depths."""
        d = self.profile_depth
        if d.size == 0 or self.profile_amin.size != d.size or depth < d[0] - 1.0 or depth > d[-1] + 1.0:
            return 0.0
        return float(np.interp(depth, d, self.profile_amin))

    def level(self, t):
        """Clutter RMS ``σ_c(t)`` (velocity units)."""
        t = np.maximum(np.asarray(t, float), 0.5)
        return np.maximum(self.level_coef * t**self.level_exponent, CLUTTER_FLOOR * self.vi)

    @property
    def clutter_level(self) -> float:
        """σ_c at t = 10 per vᵢ (one number for the ``medium`` block)."""
        return float(self.level(10.0) / self.vi)


def _decimate(t, r, dt_c):
    ds = float(t[1] - t[0])
    k = max(1, int(round(dt_c / ds)))
    n = (r.size // k) * k
    rd = r[:n].reshape(-1, k).mean(axis=1)
    td = t[:n].reshape(-1, k).mean(axis=1)
    return td, rd, k * ds


def _window(td, win):
    """Samples of a running window of ``win`` time units, at most the series' length: a longer kernel would
    make ``np.convolve(..., "same")`` return the kernel's length instead of the series'."""
    return min(max(2, int(round(win / (td[1] - td[0])))), td.size)


def _level_fit(td, rd, keep, vi, win=1.0, t_min=1.2):
    if td.size < 4:
        return CLUTTER_FLOOR * vi, 0.0
    h = _window(td, win)
    x2 = np.where(keep, rd * rd, 0.0)
    c = np.convolve(x2, np.ones(h), "same")
    nk = np.convolve(keep.astype(float), np.ones(h), "same")
    ok = (nk > 0.5 * h) & (td > t_min)
    rms = np.sqrt(c[ok] / nk[ok])
    tt = td[ok]
    if tt.size < 4 or not np.any(rms > 0):
        return CLUTTER_FLOOR * vi, 0.0
    rms = np.maximum(rms, 1e-3 * CLUTTER_FLOOR * vi)
    A = np.stack([np.ones(tt.size), np.log(tt)], 1)
    coef, *_ = np.linalg.lstsq(A, np.log(rms), rcond=None)
    # Root-mean-square level of the power law matches the data's (log fit is biased low for spiky envelopes).
    pred = np.exp(A @ coef)
    corr = math.sqrt(np.mean(rms**2) / np.mean(pred**2))
    return float(math.exp(coef[0]) * corr), float(coef[1])


def _running_rms(td, rd, keep, win=1.0):
    """RMS over ``win`` of the kept samples, interpolated across excluded spans."""
    if td.size < 2:
        return np.zeros_like(td)
    h = _window(td, win)
    c = np.convolve(np.where(keep, rd * rd, 0.0), np.ones(h), "same")
    nk = np.convolve(keep.astype(float), np.ones(h), "same")
    ok = nk > 0.25 * h
    if not np.any(ok):
        return np.zeros_like(td)
    return np.interp(td, td[ok], np.sqrt(c[ok] / nk[ok]))


def _ar_filter(x, keep, order, shrinkage):
    """Whitening filter of a standardised series from a (shrunk) lag-embedded covariance."""
    from sklearn.covariance import OAS, LedoitWolf, empirical_covariance   # loaded only for a clutter scan

    n = x.size
    idx = np.arange(order, n)
    rows = idx[np.all(np.stack([keep[idx - j] for j in range(order + 1)]), axis=0)]
    X = np.stack([x[rows - j] for j in range(order + 1)], 1)      # column 0: now, 1..p: the past
    if X.shape[0] < 2 * (order + 1):
        return np.array([1.0])
    if shrinkage == "lw":
        S = LedoitWolf(assume_centered=True).fit(X).covariance_
    elif shrinkage == "oas":
        S = OAS(assume_centered=True).fit(X).covariance_
    else:
        S = empirical_covariance(X, assume_centered=True)
    phi = np.linalg.solve(S[1:, 1:] + 1e-12 * np.eye(order) * S[0, 0], S[1:, 0])
    return np.concatenate(([1.0], -phi))


def _whiten(ar, x):
    """FIR prediction-error filter ``y_k = Σ_j ar_j·x_(k−j)`` (zero history before the first sample)."""
    from scipy.signal import lfilter

    return lfilter(ar, [1.0], x)


def _corr_time(x, keep, dt):
    y = np.where(keep, x, 0.0)
    f = np.fft.rfft(y, 2 * y.size)
    ac = np.fft.irfft(f * np.conj(f))[: y.size]
    if ac[0] <= 0:
        return 0.0
    ac = ac / ac[0]
    s = 0.5
    for a in ac[1: y.size // 4]:
        if a <= 0:
            break
        s += a
    return float(s * dt)


def _templates(model, vi, depths, mass, td):
    """Unit-peak echo templates (table model) on the decimated grid around each depth's arrival."""
    out = []
    Ts, As = model.features(vi, np.asarray(depths, float), mass)      # all depths at once
    for d, T, A in zip(depths, np.ravel(Ts), np.ravel(As)):
        T, A = float(T), float(A)
        if A == 0:
            continue
        t0, step, y = model.echo_waveform(vi, float(d), mass)
        out.append((float(d), T, t0, step, y / abs(A), A))
    return out


def clutter_scan(t, r, vi, model, *, false_alarm=1e-3, shrinkage="lw", order=AR_ORDER, dt_c=CLUTTER_DT,
                 threshold_factor=THRESHOLD_FACTOR, mask_after=3.0, floor=CLUTTER_FLOOR, exclude=None) -> ClutterResult:
    """Prewhitened matched-filter detection of an echo in clutter.

    Parameters
    ----------
    t, r : ndarray, shape (M,)
        Residual record (record minus background) in the table's medium, uniformly sampled from 0.
    vi : float
        Impulse in the table's medium.
    model : minefinder.tables.model.TableModel
        Supplies echo templates (``echo_waveform``), arrival times and the wall's echo time.
    false_alarm : float
        False-alarm probability over the scan (Rice's formula on the whitened templates).
    shrinkage : {"lw", "oas", "none"}
        Covariance estimator of the AR fit (scikit-learn's LedoitWolf or OAS, or the sample covariance).
    order : int
        AR order at the decimated interval ``dt_c``; a coarser record's is cut to span the same time.
    threshold_factor : float
        Multiplies the Gaussian threshold.
    mask_after : float
        Span after a candidate's arrival excluded from the clutter estimate.
    floor : float
        Clutter floor per vᵢ.
    exclude : list of (float, float), optional
        Extra time spans to leave out of the clutter estimate.

    Returns
    -------
    ClutterResult
    """
    t = np.asarray(t, float)
    r = np.asarray(r, float)
    wall = float(np.interp(math.log(vi), model.log_vi, model.wall_echo_time))
    t_stop = min(wall - WALL_MARGIN, t[-1])
    sel = t <= t_stop
    td, rd, dtd = _decimate(t[sel], r[sel], dt_c)
    # the AR model's memory is a time span: a record coarser than dt_c holds it in fewer samples (more
    # would whiten the echoes themselves)
    order = max(1, min(int(order), int(round(order * dt_c / dtd))))
    if td.size < 4:     # a record shorter than a few decimated samples has no clutter to measure or scan
        return ClutterResult(detected=False, z=0.0, threshold=threshold_factor * _threshold(false_alarm, 0.0),
                             arrival_time=None, level_coef=floor * vi, level_exponent=0.0, corr_time=0.0,
                             hidden_level=math.inf, hidden_depth=None, warning="", ar=np.array([1.0]), vi=vi)
    keep0 = td > 0.9 * model.round_trip(model.depth[0]) - 0.3
    for lo, hi in exclude or []:
        keep0 &= ~((td >= lo) & (td <= hi))
    depths = np.unique(np.concatenate([model.depth, np.geomspace(model.depth[0], model.depth[-1], 60)]))
    depths = depths[model.round_trip(depths) < t_stop]
    tmpl = {m: _templates(model, vi, depths, m, td) for m in (0.5, 2.0)}
    keep = keep0.copy()
    best = (0.0, None)
    for _ in range(3):
        c, q = _level_fit(td, rd, keep, vi)
        sig = np.maximum(np.maximum(c * np.maximum(td, 0.5) ** q, floor * vi), _running_rms(td, rd, keep))
        x = rd / sig
        ar = _ar_filter(x, keep, order, shrinkage)
        xw = _whiten(ar, x)
        if keep.sum() > order + 4:
            # innovation scale relative to the series' own RMS; a series below its floor is not scaled up
            rms_x = math.sqrt(np.mean(x[keep] ** 2))
            sw = math.sqrt(np.mean(xw[keep][order:] ** 2)) / max(rms_x, 1e-300) * max(rms_x, 1.0)
        else:
            sw = 1.0
        xw = xw / max(sw, 1e-300)
        best = (0.0, None)
        profile = {}
        crossings = 0.0
        amin_last = (np.inf, None)
        norms_light = []
        for m, items in tmpl.items():
            for j, (d, T, t0, step, y, A) in enumerate(items):
                T_prev = items[j - 1][1] if j > 0 else T - 0.05
                T_next = items[j + 1][1] if j + 1 < len(items) else T + 0.05
                lo, hi = 0.5 * (T_prev + T), min(0.5 * (T + T_next), t_stop)
                # template on the decimated grid with its leading peak at shift 0
                k0 = int(math.floor((t0 - T) / dtd))
                tk = T + (k0 + np.arange(int((y.size * step) / dtd) + 2)) * dtd
                s = np.interp(tk, t0 + step * np.arange(y.size), y, left=0.0, right=0.0)
                s_std = s / np.interp(tk, td, sig)
                s_w = _whiten(ar, s_std) / max(sw, 1e-300)
                norm = math.sqrt(float(s_w @ s_w))
                if norm == 0:
                    continue
                n_lo = max(int(math.floor(lo / dtd)) + k0, 0)
                n_hi = min(int(math.ceil(hi / dtd)) + k0, td.size - s_w.size)
                if n_hi <= n_lo:
                    continue
                seg = xw[n_lo: n_hi + s_w.size]
                z = np.correlate(seg, s_w, "valid") / norm
                kk = int(np.argmax(np.abs(z)))
                profile[d] = max(profile.get(d, 0.0), float(abs(z[kk])))
                if abs(z[kk]) > abs(best[0]):
                    best = (float(z[kk]), float(td[0] + (n_lo + kk - k0) * dtd))
                sd = np.gradient(s_w, dtd)
                crossings += (hi - lo) * math.sqrt(float(sd @ sd) / (norm * norm)) / math.pi
                if m == 0.5:
                    amin_last = (1.0 / norm, d)    # per unit amplitude, at the deepest scanned depth
                    norms_light.append((d, norm, A))
        z_th = threshold_factor * _threshold(false_alarm, crossings)
        amin = {d: z_th / norm for d, norm, _ in norms_light}
        if best[1] is None:
            break
        keep = keep0 & ~((td >= best[1] - 0.5) & (td <= best[1] + mask_after))
    z, T = best
    detected = T is not None and abs(z) >= z_th
    hidden = z_th * amin_last[0] / vi if np.isfinite(amin_last[0]) else np.inf
    # depth beyond which a mass-0.5 echo would be hidden (per-depth detectable amplitude)
    hidden_depth = None
    for d, norm, A in norms_light:
        if abs(A) * norm < z_th:
            hidden_depth = float(d)
            break
    ctime = _corr_time(x, keep, dtd)
    warning = ""
    # White noise decorrelates within a sample of the decimated series (or of a coarser record); a medium's
    # scattering stays correlated over several (see CORRELATED): only a correlated residual is called scattering.
    dt_rec = float(np.median(np.diff(t[sel]))) if np.count_nonzero(sel) > 1 else dtd
    if math.isfinite(hidden) and hidden > 10 * floor and ctime > CORRELATED * max(dtd, dt_rec):
        deep = f"; a mass-0.5 object below grain {hidden_depth:.0f} would be hidden" if hidden_depth else ""
        warning = CodedWarning(f"echoes weaker than {hidden:.2g}·vi are hidden by the medium's own scattering"
                               f"{deep} (clutter {c * 10.0 ** q / vi:.2g}·vi at t = 10, growing as t^{q:.2f}, "
                               f"correlation time {ctime:.3g})", "clutter_floor")
    return ClutterResult(detected=bool(detected), z=abs(z), threshold=z_th, arrival_time=T, level_coef=c,
                         level_exponent=q, corr_time=ctime, hidden_level=float(hidden), hidden_depth=hidden_depth,
                         warning=warning, ar=ar, vi=vi, profile_depth=np.array(sorted(profile), float),
                         profile_z=np.array([profile[d] for d in sorted(profile)], float),
                         profile_amin=np.array([amin.get(d, np.inf) for d in sorted(profile)], float))
