"""Inversion: is something buried, how deep, how heavy, and how sure are we?

Given the top grain's velocity after an impulse ``vᵢ`` and a calibration table (:mod:`minefinder.tables`),
:func:`estimate` proceeds in four steps, all numpy (nothing is compiled, nothing simulated):

1. **Background.** The pristine chain's response for the exact ``vᵢ`` is interpolated from the table
   (4-point Lagrange in ``log vᵢ`` on ``v/vᵢ``, cubic in time) and subtracted, so shallow echoes buried in
   the initial ringing are found too. Its interpolation error, estimated by leave-one-out on the table's
   ``vᵢ`` grid, is part of the noise model.
2. **Detection.** A matched filter against the calibrated echo templates (light and heavy shapes, nearest
   calibrated depth for each arrival time) scans arrival times up to just before the bottom wall's echo
   (whose time the table knows). The noise σ comes from ``--noise`` or, by default, from the median
   absolute first difference of the residual (robust to the echo itself). ``detected`` means the largest
   normalised correlation exceeds the threshold for a false-alarm probability ``false_alarm`` over the
   whole scan (Šidák correction over the effectively independent arrival times).
3. **Features.** The echo's amplitude ``A`` (its signed leading-peak velocity ``v_r``) and arrival time
   ``T`` (leading-peak time) are fitted by Gauss–Newton against the table's interpolated echo waveform at
   the current depth and mass; their covariance is the inverse Fisher matrix of that fit.
4. **Posterior.** On a fine (depth, mass-ratio) grid, the likelihood of ``(T, A)`` under the table's smooth
   interpolants (cubic in depth, linear in ``log vᵢ`` and ``log m``; model errors added in quadrature)
   gives a posterior (flat prior in depth, log-flat in mass). ``depth`` is its median, ``depth_interval``
   its 5–95 % quantiles. Polarity and mass classify the reflector: light (``m < 1``) or heavy.

Arrival time carries depth far better than amplitude: the paper's amplitude-only power law
``v_r/vᵢ = R(vᵢ)·d^-(α+β)`` is reported beside the estimate as ``depth_powerlaw`` for comparison.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from statistics import NormalDist

import numpy as np

from ..errors import EstimateError
from ..table_model import catmull_rom, table_model

#: Relative model error of the interpolated echo amplitude (calibration grid, count and vᵢ interpolation).
AMPLITUDE_MODEL_ERROR = 0.03
#: Model error of the interpolated arrival time (time units), from leave-one-out tests on the tables.
TIME_MODEL_ERROR = 1.5e-3
#: Default false-alarm probability of a detection over one whole record.
FALSE_ALARM = 1e-3
#: Note a model mismatch when the fitted echo's RMS misfit exceeds this fraction of its peak (and the noise).
MISFIT_NOTE = 0.1
#: Stop the search this long before the bottom wall's echo onset (time units).
WALL_MARGIN = 0.2


@dataclass(frozen=True)
class Estimate:
    """Result of :func:`estimate`. Depths are 1-based grain indices of the shallowest impurity grain.

    Numbers the data do not support are ``None``: no depth without a detection, no depth from a fit that
    did not converge.
    """

    detected: bool
    depth: float | None
    depth_interval: tuple | None
    depth_m: float | None
    depth_m_interval: tuple | None
    arrival_time: float | None
    arrival_time_sigma: float | None
    peak_velocity: float | None
    peak_velocity_sigma: float | None
    polarity: int | None
    reflector: str | None
    mass_ratio: float | None
    mass_ratio_interval: tuple | None
    snr: float
    noise_sigma: float
    detection_statistic: float
    detection_threshold: float
    false_alarm: float
    depth_powerlaw: float | None
    vi: float
    exponent: float
    converged: bool = True
    fit_rchi2: float | None = None
    fit_misfit: float | None = None
    message: str = ""
    posterior_depth: np.ndarray | None = field(default=None, repr=False)
    posterior_pdf: np.ndarray | None = field(default=None, repr=False)

    def to_dict(self, posterior: bool = False) -> dict:
        """JSON-ready dict (the posterior grid only with ``posterior=True``)."""
        d = asdict(self)
        d.pop("posterior_depth")
        d.pop("posterior_pdf")
        if posterior and self.posterior_depth is not None:
            d["posterior"] = {"depth": self.posterior_depth.tolist(), "pdf": self.posterior_pdf.tolist()}
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
            elif isinstance(v, np.generic):
                d[k] = v.item()
        return d

    def summary(self) -> str:
        """A short human summary."""
        if not self.detected:
            return (f"no echo detected (statistic {self.detection_statistic:.2f} < threshold "
                    f"{self.detection_threshold:.2f} at false-alarm probability {self.false_alarm:g}; "
                    f"noise σ = {self.noise_sigma:.3g})")
        if self.depth is None:
            return f"echo detected (SNR {self.snr:.1f}) but no trustworthy depth: {self.message}"
        lo, hi = self.depth_interval
        mlo, mhi = self.mass_ratio_interval
        lines = [
            f"echo detected: SNR {self.snr:.1f}, {self.reflector} reflector "
            f"(polarity {'down' if self.polarity < 0 else 'up'} first)",
            f"depth {self.depth:.2f} grains, 90 % interval [{lo:.2f}, {hi:.2f}]"
            + (f"  ({self.depth_m * 1e3:.2f} mm)" if self.depth_m is not None else ""),
            f"mass ratio {self.mass_ratio:.3g}, 90 % interval [{mlo:.3g}, {mhi:.3g}]",
            f"arrival {self.arrival_time:.4f} ± {self.arrival_time_sigma:.2g}, leading peak "
            f"{self.peak_velocity:+.4e} ± {self.peak_velocity_sigma:.2g}",
        ]
        if self.depth_powerlaw is not None:
            lines.append(f"paper's amplitude-only power law would say depth {self.depth_powerlaw:.1f}")
        if self.message:
            lines.append(f"note: {self.message}")
        return "\n".join(lines)


# -- estimation ----------------------------------------------------------------------------------------------

def _robust_sigma(r):
    """White-noise σ from the median absolute first difference (the smooth echo barely contributes)."""
    d = np.diff(r)
    if d.size < 3:
        return 0.0
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2.0))


def _threshold(false_alarm, crossings):
    """Level ``u`` that ``|z|`` exceeds with probability ``false_alarm`` over the scan.

    ``crossings`` is the expected number of crossings of a unit level per ``exp(-u²/2)`` by the matched
    filter's output (Rice's formula: ``Σ T_j·√λ₂_j / π`` over scanned stretches ``T_j``, with
    ``λ₂ = Σṡ²/Σs²`` the template's mean-square angular frequency), so P(max|z| > u) ≈ crossings·e^(-u²/2)
    for large ``u``. It never goes below the single-trial two-sided level.
    """
    single = NormalDist().inv_cdf(1.0 - false_alarm / 2.0)
    if crossings <= false_alarm:
        return single
    return max(single, math.sqrt(2.0 * math.log(crossings / false_alarm)))


def _scan(model, vi, t, r, w):
    """Matched-filter scan of arrival times: (z, time, grid depth, grid mass) of the best |z|, and the
    expected level crossings of the scan (see :func:`_threshold`)."""
    dt = t[1] - t[0]
    iv, wv = model._vi_weights(vi)
    iv = iv + (1 if wv > 0.5 else 0)
    light = int(np.argmin(np.abs(model.log_m - math.log(0.5))))
    heavy = int(np.argmin(np.abs(model.log_m - math.log(2.0))))
    masses = sorted({light, heavy})
    T = model.peak_time[iv]                                             # (D, M)
    best = (0.0, None, None, None)
    trials = 0.0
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
            if abs(z[k]) > abs(best[0]):
                best = (float(z[k]), float(shifts[k] * dt), jd, jm)
            # Light and heavy templates differ in shape: count each as its own process (an upper bound).
            sd = np.gradient(s, dt)
            lam2 = float(sd @ sd) / max(float(s @ s), 1e-300)
            trials += (n_hi - n_lo + 1) * dt * math.sqrt(lam2) / math.pi
    return best, trials


def _fit_features(model, vi, t, r, w, depth, mass, iterations=25):
    """Gauss–Newton fit of amplitude scale and time shift of the model echo at (depth, mass).

    Returns (T, A, cov(T, A), converged) with T the leading-peak time and A the signed peak velocity.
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
    T = T0 + shift
    A = A0 * scale
    var_T = float(cov[1, 1]) * inflate
    var_A = float(cov[0, 0]) * A0 * A0 * inflate
    return T, A, var_T, var_A, converged, rchi2, misfit


def _posterior(model, vi, T, A, var_T, var_A):
    """Posterior over (depth, mass) from the features; returns grids, joint pdf."""
    dmin, dmax = model.depth[0], model.depth[-1]
    masses = np.exp(np.linspace(model.log_m[0], model.log_m[-1], 121))
    # Coarse pass over the whole depth range to find where the likelihood lives, then a fine pass.
    depths = np.linspace(dmin, dmax, int(dmax - dmin) + 1)
    for refine in range(2):
        Tm, Am = model.features(vi, depths[:, None], masses[None, :])
        sT2 = var_T + TIME_MODEL_ERROR**2
        sA2 = var_A + (AMPLITUDE_MODEL_ERROR * Am) ** 2
        logl = -0.5 * ((T - Tm) ** 2 / sT2 + (A - Am) ** 2 / sA2 + np.log(sA2))
        logl -= logl.max()
        pdf = np.exp(logl)
        if refine == 0:
            marg = pdf.sum(axis=1)
            cdf = np.cumsum(marg) / marg.sum()
            lo = depths[max(int(np.searchsorted(cdf, 1e-6)) - 2, 0)]
            hi = depths[min(int(np.searchsorted(cdf, 1 - 1e-6)) + 2, depths.size - 1)]
            lo, hi = max(dmin, lo - 1.0), min(dmax, hi + 1.0)
            depths = np.linspace(lo, hi, 801)
    return depths, masses, pdf


def _quantiles(x, pdf, qs):
    c = np.cumsum(pdf)
    c = c / c[-1]
    return [float(np.interp(q, c, x)) for q in qs]


def _load(table, exponent):
    if table is None:
        from ..tables import load_default_table

        return load_default_table(exponent)
    if isinstance(table, (str, bytes)) or hasattr(table, "__fspath__"):
        from ..tables import load_table

        return load_table(table)
    return table


def estimate(signal, vi: float, *, table=None, exponent: float = 2.5, noise: float | None = None,
             false_alarm: float = FALSE_ALARM) -> Estimate:
    """Estimate a buried reflector's depth, mass ratio and type from a surface signal.

    Parameters
    ----------
    signal : Signal or tuple (t, v)
        Uniformly sampled top-grain velocity (program units, positive upward), starting at the impulse.
    vi : float
        Impulse velocity (program units); must lie in the table's calibrated range.
    table : Table, path or None
        Calibration table; ``None`` uses the shipped table of the paper's medium for ``exponent``.
    exponent : float
        Contact-law exponent selecting the shipped table.
    noise : float, optional
        Noise standard deviation of the record; estimated from the record when omitted.
    false_alarm : float
        False-alarm probability of ``detected`` over the whole record.

    Returns
    -------
    Estimate
    """
    t, v = (signal.t, signal.v) if hasattr(signal, "t") else (np.asarray(signal[0]), np.asarray(signal[1]))
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    if t.ndim != 1 or t.shape != v.shape or t.size < 8:
        raise EstimateError("the signal needs at least 8 samples of t and v of equal length")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise EstimateError("the signal contains NaN or inf")
    if noise is not None and not (math.isfinite(noise) and noise >= 0):
        raise EstimateError(f"noise must be a non-negative number, got {noise!r}")
    if not (0 < false_alarm < 1):
        raise EstimateError(f"false_alarm must lie in (0, 1), got {false_alarm!r}")
    tab = _load(table, exponent)
    model = table_model(tab)
    model.check_vi(float(vi))
    vi = float(vi)

    # 1. background
    wall = float(np.interp(math.log(vi), model.log_vi, model.wall_echo_time))
    t_stop = min(wall - WALL_MARGIN, model.pristine_t_end, t[-1])
    keep = t <= t_stop
    t, v = t[keep], v[keep]
    if t.size < 8:
        raise EstimateError("the signal ends before any calibrated echo could arrive")
    p, p_err = model.pristine(vi, t)
    r = v - p
    sigma_n = float(noise) if noise is not None else _robust_sigma(r)
    sigma2 = sigma_n**2 + p_err**2 + (1e-9 * vi) ** 2
    w = 1.0 / sigma2

    # 2. detection
    (z, t_arr, jd, jm), trials = _scan(model, vi, t, r, w)
    z_th = _threshold(false_alarm, trials)
    common = dict(noise_sigma=sigma_n, detection_statistic=abs(z), detection_threshold=z_th,
                  false_alarm=false_alarm, vi=vi, exponent=model.exponent)
    none = dict(depth=None, depth_interval=None, depth_m=None, depth_m_interval=None, arrival_time=None,
                arrival_time_sigma=None, peak_velocity=None, peak_velocity_sigma=None, polarity=None,
                reflector=None, mass_ratio=None, mass_ratio_interval=None, depth_powerlaw=None)
    if jd is None or abs(z) < z_th:
        return Estimate(detected=False, snr=abs(z), **none, **common)

    # 3. features, iterating depth and mass with the posterior's best point
    depth = float(np.clip(model.depth[jd], model.depth[0], model.depth[-1]))
    mass = float(model.mass[jm])
    # first guess of depth from the scanned arrival time at this mass
    dgrid = np.linspace(model.depth[0], model.depth[-1], 2000)
    Tg, _ = model.features(vi, dgrid, np.full_like(dgrid, mass))
    depth = float(dgrid[np.argmin(np.abs(Tg - t_arr))])
    fit = None
    converged = False
    for _ in range(10):
        fit = _fit_features(model, vi, t, r, w, depth, mass)
        if fit is None:
            break
        T, A, var_T, var_A, converged, rchi2, misfit = fit
        depths, masses, pdf = _posterior(model, vi, T, A, var_T, var_A)
        k = np.unravel_index(np.argmax(pdf), pdf.shape)
        new_depth, new_mass = float(depths[k[0]]), float(masses[k[1]])
        moved = abs(new_depth - depth) < 0.01 and abs(math.log(new_mass / mass)) < 0.01
        depth, mass = new_depth, new_mass
        if moved and converged:
            break
    if fit is None or not converged:
        return Estimate(detected=True, snr=abs(z), converged=False,
                        message="the echo fit did not converge", **none, **common)
    T, A, var_T, var_A, _, rchi2, misfit = fit
    pd = pdf.sum(axis=1)
    pm = pdf.sum(axis=0)
    d_lo, d_med, d_hi = _quantiles(depths, pd, (0.05, 0.5, 0.95))
    m_lo, m_med, m_hi = _quantiles(np.log(masses), pm, (0.05, 0.5, 0.95))
    light = float(pm[masses < 1].sum() / pm.sum())
    polarity = 1 if A > 0 else -1
    snr = abs(A) / math.sqrt(sigma_n**2 + float(np.median(p_err)) ** 2 + (1e-9 * vi) ** 2)
    notes = []
    if rchi2 > 4.0 and misfit > MISFIT_NOTE:
        notes.append(f"the echo differs from the table's waveforms beyond the noise (reduced chi2 {rchi2:.3g}, "
                     f"RMS misfit {misfit:.0%} of the echo's peak): a reflector unlike the table's? intervals "
                     "were widened accordingly")
    if m_lo <= model.log_m[0] + 1e-3 or m_hi >= model.log_m[-1] - 1e-3:
        notes.append("the mass ratio reaches the edge of the table's grid "
                     f"[{model.mass[0]:g}, {model.mass[-1]:g}]")
    return Estimate(
        detected=True, depth=d_med, depth_interval=(d_lo, d_hi),
        depth_m=model.depth_in_metres(d_med),
        depth_m_interval=(model.depth_in_metres(d_lo), model.depth_in_metres(d_hi)),
        arrival_time=T, arrival_time_sigma=math.sqrt(var_T), peak_velocity=A,
        peak_velocity_sigma=math.sqrt(var_A), polarity=polarity,
        reflector="light" if light >= 0.5 else "heavy", mass_ratio=math.exp(m_med),
        mass_ratio_interval=(math.exp(m_lo), math.exp(m_hi)), snr=snr,
        depth_powerlaw=model.powerlaw_depth(vi, A), fit_rchi2=rchi2, fit_misfit=misfit, message="; ".join(notes),
        posterior_depth=depths, posterior_pdf=pd / np.trapezoid(pd, depths), **common)


def estimate_from_features(peak_velocity: float, arrival_time: float, vi: float, *, table=None,
                           exponent: float = 2.5, velocity_sigma: float | None = None,
                           time_sigma: float | None = None) -> Estimate:
    """Invert features measured elsewhere: the echo's signed leading-peak velocity and its arrival time.

    Parameters
    ----------
    peak_velocity : float
        Signed returned leading-peak velocity ``v_r`` (negative: the top grain moved down first).
    arrival_time : float
        Time of that leading peak after the impulse.
    vi : float
        Impulse velocity.
    velocity_sigma, time_sigma : float, optional
        Uncertainties of the two features; default 2 % of ``|v_r|`` and 1e-3 time units.
    """
    for name, x in (("peak velocity (--vr)", peak_velocity), ("arrival time (--tr)", arrival_time)):
        if not (isinstance(x, (int, float)) and math.isfinite(x)):
            raise EstimateError(f"{name} must be a finite number, got {x!r}")
    if peak_velocity == 0:
        raise EstimateError("peak velocity (--vr) must be non-zero (its sign is the echo's polarity)")
    if arrival_time <= 0:
        raise EstimateError(f"arrival time (--tr) must be positive, got {arrival_time!r}")
    tab = _load(table, exponent)
    model = table_model(tab)
    model.check_vi(float(vi))
    vi = float(vi)
    var_A = (velocity_sigma if velocity_sigma is not None else 0.02 * abs(peak_velocity)) ** 2
    var_T = (time_sigma if time_sigma is not None else 1e-3) ** 2
    T, A = float(arrival_time), float(peak_velocity)
    depths, masses, pdf = _posterior(model, vi, T, A, var_T, var_A)
    pd = pdf.sum(axis=1)
    pm = pdf.sum(axis=0)
    d_lo, d_med, d_hi = _quantiles(depths, pd, (0.05, 0.5, 0.95))
    m_lo, m_med, m_hi = _quantiles(np.log(masses), pm, (0.05, 0.5, 0.95))
    Tm, Am = model.features(vi, d_med, math.exp(m_med))
    chi2 = (T - float(Tm)) ** 2 / (var_T + TIME_MODEL_ERROR**2) + (A - float(Am)) ** 2 / (
        var_A + (AMPLITUDE_MODEL_ERROR * float(Am)) ** 2)
    ok = chi2 < 25.0
    light = float(pm[masses < 1].sum() / pm.sum())
    snr = abs(A) / math.sqrt(var_A)
    return Estimate(
        detected=True, depth=d_med if ok else None, depth_interval=(d_lo, d_hi) if ok else None,
        depth_m=model.depth_in_metres(d_med) if ok else None,
        depth_m_interval=(model.depth_in_metres(d_lo), model.depth_in_metres(d_hi)) if ok else None,
        arrival_time=T, arrival_time_sigma=math.sqrt(var_T), peak_velocity=A, peak_velocity_sigma=math.sqrt(var_A),
        polarity=1 if A > 0 else -1, reflector=("light" if light >= 0.5 else "heavy") if ok else None,
        mass_ratio=math.exp(m_med) if ok else None,
        mass_ratio_interval=(math.exp(m_lo), math.exp(m_hi)) if ok else None, snr=snr,
        noise_sigma=math.sqrt(var_A), detection_statistic=snr, detection_threshold=0.0, false_alarm=0.0,
        depth_powerlaw=model.powerlaw_depth(vi, A), vi=vi, exponent=model.exponent, converged=ok,
        message="" if ok else f"no calibrated (depth, mass) reproduces these features (chi2 = {chi2:.1f})",
        posterior_depth=depths, posterior_pdf=pd / np.trapezoid(pd, depths))
