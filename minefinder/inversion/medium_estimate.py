"""Estimate in a fitted medium (:func:`estimate_in_medium`, ``estimate(..., medium="fit")``): fit the medium
from the head wave, estimate in it, detect in its clutter and carry its uncertainty into the depth intervals:

0. a constant baseline seen in the record's median (:func:`~.headwave.median_offset`) is removed, and what
   the fitted medium's pristine response shows of it too, before the medium is fitted again;
1. :func:`~minefinder.inversion.medium_fit.fit_medium` on the head wave (stiffness scale s, damping γ, vᵢ), a
   damped medium's law (dashpot or viscoelastic) chosen by evidence (:mod:`.damping_law`); a
   disordered medium whose head-wave s the table's stiffness explains as well (Bayes factor,
   :func:`~minefinder.inversion.medium_select.choose_stiffness`) is read with the table's stiffness;
2. :func:`~minefinder.inversion.estimate` on the record mapped onto the table's medium by the exact
   similarity ``t·f``, ``v·f`` (``f = s^(1/(2p))``), with the mapped fitted medium
   (:meth:`MediumFit.mapped_scene`: the table's, with dashpot ``γ/f`` or viscoelastic ``η/f²``) as the simulator's
   medium;
3. :func:`~minefinder.inversion.clutter.clutter_scan` on the record minus the fitted medium's pristine response:
   a detection stands only above the clutter threshold; in a disordered medium every echo must reach it on its
   own, on the record minus the other objects (:class:`ClutterEchoTest`), and the warning says what it hides;
4. every depth interval is combined in quadrature with ``1.645·|∂d/∂ln s|·σ_ln s`` (in a disordered medium the
   larger of that and a seeded disorder ensemble's RMS reading error, :func:`disorder_ensemble`).

A coloured record is read in the table's medium when its head wave does not establish another
(:mod:`.medium_evidence`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..base.stats import Z90
from ..io.signal import as_signal
from ..physics.equilibrium import chain_travel_time
from ..tables.model import table_model
from .clutter import CLUTTER_FLOOR, THRESHOLD_FACTOR, ClutterResult, clutter_scan
from .codes import CodedWarning
from .damping_law import choose_damping_law
from .detection import FALSE_ALARM
from .headwave import median_offset, residual_offset
from .known_medium import estimate_known, load_estimate_table
from .medium_fit import MediumFit, fit_medium, pristine_background
from .medium_evidence import read_coloured
from .medium_select import choose_exponent, choose_stiffness
from .noise_model import IN_MEDIUM, with_noise_model
from .noise_prior import model_residual, with_noise_choice, with_noise_prior
from .multiecho import vi_contradicted, vi_warning
from .result import Estimate, report_stage, widened_depths
from .runcache import map_pairwise, single_threaded_blas


@dataclass(frozen=True)
class MediumEstimate:
    """An estimate in a fitted medium.

    Attributes
    ----------
    estimate : Estimate
        Intervals widened by the medium's uncertainty; the clutter's verdict and warning applied.
    medium : MediumFit
        The fitted medium (``clutter_level`` set).
    clutter : ClutterResult or None
        None for a coloured record read in the table's medium (:mod:`.medium_evidence`) whose fit failed.
    ensemble : DisorderEnsemble or None
        A disordered medium's ensemble (when an object was detected).
    offset : float
        The constant baseline removed from the record before the medium fit (velocity units of the record).
    """

    estimate: Estimate
    medium: MediumFit
    clutter: ClutterResult
    ensemble: DisorderEnsemble | None = None
    offset: float = 0.0

    def result(self) -> Estimate:
        """The estimate with the ``medium`` block attached (what ``estimate(..., medium="fit")`` returns)."""
        return replace(self.estimate, medium=self.medium.to_dict())


def clutter_of(fit: MediumFit, t, v, table, *, false_alarm: float = FALSE_ALARM,
               threshold_factor: float = THRESHOLD_FACTOR, background=None) -> ClutterResult:
    """:func:`clutter_scan` of a record (table medium's units, shape (M,)) against the fitted medium
    (``background``: its :func:`pristine_background` on ``t``, if already simulated)."""
    model = table_model(table)
    f = fit.time_factor
    t, v = np.asarray(t, float), np.asarray(v, float)
    r = (v - (pristine_background(fit, t) if background is None else background)) * f
    tm = t * f
    keep = tm <= model.pristine_t_end
    return clutter_scan(tm[keep], r[keep], fit.vi * f, model, false_alarm=false_alarm,
                        threshold_factor=threshold_factor)


def clutter_noise(cl: ClutterResult, dt: float) -> float:
    """White-noise σ equivalent to the clutter at the candidate echo: ``σ_c(T)·√(1 + 2τ_c/dt)``.

    Parameters
    ----------
    cl : ClutterResult
    dt : float
        The record's sample interval in the table's time (``τ_c`` is measured there).

    Returns
    -------
    float
        Velocity units of the table's medium; ``T`` is the clutter detector's arrival (t = 10 without one).
    """
    T = cl.arrival_time if cl.arrival_time is not None else 10.0
    return float(cl.level(T)) * math.sqrt(1.0 + 2.0 * cl.corr_time / dt)


#: Clutter RMS at t = 10 per vᵢ per unit of (uniform) mass spread, measured on pristine disordered chains
#: (1.3e-3·vᵢ at 1 %, 4.0e-3 at 3 %, 1.3e-2 at 10 %): turns a fitted clutter level into the ensemble's spread.
CLUTTER_PER_MASS_SPREAD = 0.13
#: Disordered chains simulated for a disordered record's depth intervals.
ENSEMBLE_SIZE = 8


@dataclass(frozen=True)
class DisorderEnsemble:
    """Depth errors of the fitted medium's estimator over seeded disordered chains at the fitted disorder level.

    Each member is the fitted (mean) medium with uniform mass spread :attr:`mass_spread` and its own seed. Its head
    wave is fitted (:func:`fit_medium`), and an echo from depth ``d`` of that chain (its linear round trip) is
    read in the member's fitted ordered medium: the error of that reading is what disorder does to a depth at
    a detected arrival time, through both the top grains' pull on the fitted stiffness and the travel-time
    scatter of the grains above ``d``.

    Attributes
    ----------
    mass_spread : float
        Relative (uniform ±) mass spread of the members, from the clutter level.
    log_s : ndarray, shape (K,)
        ``ln(ŝ_k / ŝ)`` of each member's fit against the fitted medium it was drawn around.
    travel : ndarray, shape (K, N)
        Each member's linear travel time from grain 1 to every grain (record time).
    ordered : ndarray, shape (N,)
        The same for the fitted ordered medium.
    exponent : float
    """

    mass_spread: float
    log_s: np.ndarray
    travel: np.ndarray
    ordered: np.ndarray
    exponent: float

    def errors(self, depth: float) -> np.ndarray:
        """Reading errors (grains, shape (K,)) at ``depth``: ordered-medium depth of each member's arrival from
        ``depth``, seen through the member's fitted time scale, minus ``depth``."""
        j = np.arange(self.ordered.size, dtype=float)
        f = np.exp(self.log_s / (2.0 * (self.exponent - 1.0)))
        tk = np.array([np.interp(depth, j, T) for T in self.travel]) * f
        return np.interp(tk, self.ordered, j) - depth

    def sigma(self, depth: float) -> float:
        """RMS reading error (grains) at ``depth`` (offset and spread together)."""
        e = self.errors(depth)
        return float(np.sqrt(np.mean(e**2)))


def mean_travel_time(sc):
    """Linear travel time from grain 1 to each grain of a scene's chain (shape (N,)): across each contact
    ``sqrt(m̄/k)`` with ``m̄`` the pair's mean mass (the wave's own speed, not a bound)."""
    ch = sc.chain
    return chain_travel_time(sc.masses(), sc.contact_coefficients(), ch.exponent, ch.gravity, ch.top_load,
                             pair_mass="mean")


def disorder_ensemble(fit: MediumFit, *, size: int = ENSEMBLE_SIZE, seed: int = 0) -> DisorderEnsemble:
    """Seeded disordered chains around the fitted medium at its clutter's disorder level, each head-wave fitted.

    Parameters
    ----------
    fit : MediumFit
        With ``clutter_level`` set.
    size : int
        Members ``K`` (each costs one head-wave fit started from ``fit``, ~0.3–0.5 s CPU; two run at once).
    seed : int
        First member's seed (members use ``seed .. seed + K − 1``).

    Returns
    -------
    DisorderEnsemble
    """
    from ..forward.simulate import simulate

    spread = float(fit.clutter_level or 0.0) / CLUTTER_PER_MASS_SPREAD
    base = fit.scene(duration=1.3)

    def member(k):
        # Members are independent: they run two at a time, each fit starting from the medium they were
        # drawn around (their own fit lands within a few σ of it, so the coarse scan would only repeat it).
        sc = replace(base, chain=replace(base.chain, mass_spread=min(spread, 0.5), seed=seed + k))
        r = simulate(sc)
        fk = fit_medium((r.t, r.v), fit.vi, fit.exponent, table_scene=fit.table_scene, start=fit, parallel=False)
        return math.log(fk.stiffness_scale / fit.stiffness_scale), mean_travel_time(sc)

    out = map_pairwise(member, range(size))
    return DisorderEnsemble(spread, np.asarray([o[0] for o in out]), np.asarray([o[1] for o in out]),
                            mean_travel_time(base), fit.exponent)


#: A fit within ``SHOULDER_SPAN·depth + SHOULDER_GRAINS`` grains of an echo whose ``|ln m|`` is at least
#: ``SHOULDER_RATIO`` times its own is that echo's shoulder (disordered media only; see :class:`ClutterEchoTest`).
SHOULDER_SPAN, SHOULDER_GRAINS, SHOULDER_RATIO = 0.05, 5.0, 4.0


class ClutterEchoTest:
    """Keeps a disordered medium's echo only if the prewhitened matched filter sees it above the clutter.

    The estimate's white-noise model, even with the clutter's level as its σ, can fit a stretch of scattering
    as an object (a strong, early stretch where the clutter is larger than at the candidate echo, or the coda
    right behind a real echo). Each echo is therefore scanned again with :func:`clutter_scan` on the record
    minus every other object's model, its own and the other echoes' spans left out of the clutter estimate (a
    strong echo must not raise the clutter level that judges it), and must reach the clutter threshold at its
    own depth (:meth:`ClutterResult.z_at`), with a leading peak no weaker than the clutter lets through there
    (:meth:`ClutterResult.detectable_at`). A weak fit on the shoulder of a far stronger echo (within
    :data:`SHOULDER_SPAN` of its depth, a quarter of its ``|ln m|`` or less) is dropped first: the ordered
    model's echo shape differs from a disordered medium's, and the inversion fits the difference as a neighbour.

    Parameters
    ----------
    model : TableModel
    vi : float
        Impulse in the table's medium.
    false_alarm, threshold_factor : float
        As for :func:`clutter_scan`.
    """

    def __init__(self, model, vi: float, false_alarm: float, threshold_factor: float):
        self.model, self.vi = model, vi
        self.false_alarm, self.threshold_factor = false_alarm, threshold_factor

    def __call__(self, t, residual, echo, others) -> str:
        what = f"a fit at depth {echo['depth']:.1f} ({echo['reflector']}, mass ratio {echo['mass_ratio']:.3g})"
        lnm = abs(math.log(echo["mass_ratio"]))
        for o in others:
            # A weak fit on the shoulder of a far stronger echo: in a disordered medium that is the strong
            # echo's shape differing from the ordered model's (scattering, an unmodelled dashpot), not an object.
            if (abs(o["depth"] - echo["depth"]) <= SHOULDER_SPAN * echo["depth"] + SHOULDER_GRAINS
                    and abs(math.log(o["mass_ratio"])) >= SHOULDER_RATIO * lnm):
                return CodedWarning(f"{what} lies on the shoulder of the far stronger echo of the object at "
                                    f"{o['depth']:.1f} (mass ratio {o['mass_ratio']:.3g}): that echo's shape differs "
                                    "from the model's; not reported as an object", "echo_on_shoulder")
        keep = t <= self.model.pristine_t_end
        spans = [(T - 0.5, T + 3.0) for T in [echo["arrival_time"], *(o["arrival_time"] for o in others)]]
        cl = clutter_scan(t[keep], residual[keep], self.vi, self.model, false_alarm=self.false_alarm,
                          threshold_factor=self.threshold_factor, exclude=spans)
        if cl.below_scan(echo["depth"]):
            return ""                     # deeper than the clutter scan reaches: it has no verdict there
        z = cl.z_at(echo["depth"])
        if z < cl.threshold:
            return CodedWarning(f"{what} lies within the medium's own clutter (prewhitened statistic {z:.3g} < "
                                f"{cl.threshold:.3g}): not reported as an object", "echo_in_clutter")
        # A weak fit beside a strong echo inherits the strong one's statistic; its own echo must be one the
        # clutter lets through at its depth (the level the scattering warning announces).
        amp, a_min = abs(float(echo.get("peak_velocity", math.inf))), cl.detectable_at(echo["depth"])
        if amp < a_min:
            return CodedWarning(f"{what} has an echo of {amp / self.vi:.2g}·vi, weaker than the "
                                f"{a_min / self.vi:.2g}·vi the medium's own scattering lets through at that depth: "
                                "not reported as an object", "echo_below_floor")
        return ""


class _Background:
    """:func:`pristine_background` of ``fit`` on ``t``, simulated on a thread of its own from construction."""

    def __init__(self, fit, t):
        import threading

        self._out, self._err = None, None
        self._thread = threading.Thread(target=self._run, args=(fit, t), daemon=True)
        self._thread.start()

    def _run(self, fit, t):
        try:
            self._out = pristine_background(fit, t)
        except BaseException as e:       # re-raised in the caller's thread by result()
            self._err = e

    def result(self) -> np.ndarray:
        self._thread.join()
        if self._err is not None:
            raise self._err
        return self._out


def apply_medium(est: Estimate, fit: MediumFit, cl: ClutterResult, table,
                 ensemble: DisorderEnsemble | None = None) -> Estimate:
    """``est`` with the clutter's verdict and warning and depth intervals widened by the medium's ``σ_ln s``
    (a disordered medium: by the larger of that and its disorder ensemble's RMS reading error)."""
    model = table_model(table)
    warnings = list(est.warnings) + list(fit.warnings) + ([cl.warning] if cl.warning else [])
    if est.detected and not cl.detected and not cl.below_scan(est.depth):
        warnings.append(CodedWarning(f"the echo-like residual (prewhitened statistic {cl.z:.3g}) lies within the "
                                     f"medium's own clutter (threshold {cl.threshold:.3g}): not reported as an "
                                     "object", "echo_in_clutter"))
        blank = {k: None for k in _DEPTH_FIELDS}
        return replace(est, detected=False, echoes=(), warnings=tuple(warnings), posterior_depth=None,
                       posterior_pdf=None, **blank)
    if not est.detected or est.depth is None:
        return replace(est, warnings=tuple(warnings))
    def sigma(d):
        return max(fit.depth_sigma(d), ensemble.sigma(d)) if ensemble is not None else fit.depth_sigma(d)

    def shift(d):
        # read with the table's stiffness: the head wave's own reading stays inside the interval
        if fit.stiffness_basis != "table" or not fit.head_wave_stiffness:
            return 0.0
        return fit.depth_log_s(d) * math.log(fit.head_wave_stiffness / fit.stiffness_scale)

    wide = widened_depths(est, lambda d: Z90 * sigma(d), model.depth_in_metres, shift)
    return replace(wide, warnings=tuple(warnings))


def estimate_in_medium(signal, vi: float | None = None, *, table=None, exponent: float | None = None,
                       noise: float | None = None, false_alarm: float = FALSE_ALARM,
                       threshold_factor: float = THRESHOLD_FACTOR, fit: MediumFit | None = None,
                       ensemble: int = ENSEMBLE_SIZE, progress=None) -> MediumEstimate:
    """Fit the medium from the record's head wave, then estimate in it (see the module docstring).

    Parameters
    ----------
    signal : Signal, SimulationResult or (t, v)
        Top-grain velocity from the impulse, in the table medium's program units.
    vi : float, optional
        Told impulse velocity (a start value: it is fitted); default ``-v(0)``.
    table, exponent : Table, path or None; float or None
        Calibration table (None: the shipped table of ``exponent``; both None: chosen by head-wave misfit).
    noise : float, optional
        White-noise σ of the record, a prior: replaced, with a warning, when the residual it leaves
        contradicts it; a coloured or drifting record is read with its own noise model (:mod:`.noise_model`).
    false_alarm, threshold_factor : float
        Of the detection, and of the clutter detector.
    fit : MediumFit, optional
        A medium fit already made (skips step 1).
    ensemble : int
        Disorder ensemble members for a disordered medium's intervals (0: none, the ``σ_ln s`` rule only).
    progress : callable, optional
        ``progress(stage, name)`` as each stage begins (:data:`~.result.ESTIMATE_STAGES`).

    Returns
    -------
    MediumEstimate
        ``estimate.noise_source``: a given ``noise`` used, or replaced (:mod:`.noise_prior`).
    """
    sig, runs = as_signal(signal), []

    def run(sigma, s=sig):    # the stages are told once: a run again repeats none of them
        runs.append(sigma)
        return _estimate_in_medium(s, vi, table=table, exponent=exponent, noise=sigma, false_alarm=false_alarm,
                                   threshold_factor=threshold_factor, fit=fit, ensemble=ensemble,
                                   progress=progress if len(runs) == 1 else None)

    def fitted():
        coloured = with_noise_model(sig, vi, lambda t, v, sigma: run(sigma, as_signal((t, v))), table=table,
                                    exponent=exponent, **IN_MEDIUM)
        if coloured is not None:
            return coloured
        res, choice = with_noise_prior(run, noise, lambda r: model_residual(r.estimate, sig.v, r.medium.time_factor))
        return replace(res, estimate=with_noise_choice(res.estimate, choice))

    def in_table():   # the table's medium under the record's coloured noise model, as estimate() reads it
        return with_noise_model(sig, vi, lambda t, v, sigma: estimate_known(
            (t, v), vi, table=table, exponent=exponent, noise=sigma, false_alarm=false_alarm), table=table,
            exponent=exponent)

    with single_threaded_blas():
        return read_coloured(sig, vi, fitted, in_table, MediumEstimate, table=table, exponent=exponent)


def _estimate_in_medium(sig, vi, *, table, exponent, noise, false_alarm, threshold_factor, fit, ensemble,
                        progress) -> MediumEstimate:
    """:func:`estimate_in_medium` with ``noise`` used as it is."""
    report_stage(progress, 0)
    exponent_replaced = None
    t, v = np.asarray(sig.t, float), np.asarray(sig.v, float)
    # a constant baseline would bias the head wave's fit: removed first (the estimate removes what remains)
    offset = median_offset(t, v, float(vi) if vi is not None else abs(float(v[0])))
    v = v - offset
    if fit is None:
        tab0 = load_estimate_table(table, 2.5 if exponent is None else exponent)
        n_fit = tab0.exponent if (table is not None or exponent is not None) else None
        fit = fit_medium((t, v), vi, n_fit, table_scene=tab0.base_scene, noise=noise)
        if exponent is not None and table is None:
            fit, exponent_replaced = choose_exponent(fit, t, v, vi, noise)
        if offset:
            # The record's median holds the medium's own tail as well: the fitted medium's pristine response
            # shows what of it is baseline, and the medium is fitted again without that rest.
            rest, _ = residual_offset(v - pristine_background(fit, t), t, noise or fit.residual_rms, 0.0)
            if rest:
                v, offset = v - rest, offset + rest
                fit = fit_medium((t, v), vi, fit.exponent, table_scene=tab0.base_scene, noise=noise, start=fit)
        fit = choose_damping_law(fit, t, v, noise)
    fit = choose_stiffness(fit)
    report_stage(progress, 1)
    tab = load_estimate_table(table, fit.exponent)
    est, cl, background = _estimate_in(fit, t, v, tab, noise, false_alarm, threshold_factor)
    if cl is None:
        cl = clutter_of(fit, t, v, tab, false_alarm=false_alarm, threshold_factor=threshold_factor,
                        background=background.result())
    cl = _clutter_without_objects(cl, est, fit, t, v, tab, false_alarm, threshold_factor)
    fit = replace(fit, clutter_level=cl.clutter_level)
    ens = disorder_ensemble(fit, size=ensemble) if (fit.disordered and est.detected and ensemble) else None
    if offset:
        est = replace(est, notes=tuple(est.notes) + (f"a constant offset of {offset:.4g} ({offset / fit.vi:.3g}·vi) "
                                                     "was removed from the record before the medium fit",))
    if exponent_replaced is not None:
        est = replace(est, warnings=tuple(est.warnings) + (exponent_replaced,))
    return MediumEstimate(apply_medium(_vi_judged(est, vi, fit), fit, cl, tab, ens), fit, cl, ens, offset)


def _vi_judged(est: Estimate, vi: float | None, fit: MediumFit) -> Estimate:
    """``est`` with ``vi_source`` "fitted" (none given), "given" (the head wave's fit agrees with it) or
    "replaced" (with a warning: the head wave contradicts it). ``vi``, ``fit.vi``: the record's units."""
    if vi is None:
        return replace(est, vi_source="fitted")
    if not vi_contradicted(float(vi), fit.vi, fit.sigma_vi):
        return replace(est, vi_source="given")
    warnings = tuple(est.warnings) + (vi_warning(float(vi), fit.vi, fit.sigma_vi),)
    return replace(est, vi_source="replaced", warnings=warnings)


def _estimate_in(fit: MediumFit, t, v, tab, noise, false_alarm, threshold_factor):
    """The estimate of a record (its own units) in ``fit``'s medium: ``(Estimate, ClutterResult or None,
    _Background)``; the clutter is scanned first only in a disordered medium (the estimate's noise)."""
    # The record mapped onto the table's medium (exact for stiffness): the table's templates and first
    # guesses then line up with it, and only the mapped dashpot differs from the table's medium.
    f = fit.time_factor
    # The fitted medium's pristine response (one full-chain run, in the kernel without the GIL) simulates on
    # its own thread while the estimate runs: an ordered medium's estimate does not need the clutter.
    background = _Background(fit, t)
    noise_t = None if noise is None else noise * f
    cl = None
    if fit.disordered:
        # The estimate's white-noise model would fit the scattering itself as shallow objects: give it the
        # clutter's level at the candidate echo, inflated by its correlation (the variance of a sum of
        # correlated samples), as the noise.
        cl = clutter_of(fit, t, v, tab, false_alarm=false_alarm, threshold_factor=threshold_factor,
                        background=background.result())
        sigma_c = clutter_noise(cl, (t[1] - t[0]) * f)
        noise_t = sigma_c if noise_t is None else max(noise_t, sigma_c)
    judge = ClutterEchoTest(table_model(tab), fit.vi * f, false_alarm, threshold_factor) if fit.disordered else None
    est = estimate_known((t * f, v * f), fit.vi * f, table=tab, noise=noise_t, false_alarm=false_alarm,
                         medium=fit.mapped_scene(), echo_test=judge)
    return est, cl, background


def _clutter_without_objects(cl: ClutterResult, est: Estimate, fit: MediumFit, t, v, table, false_alarm,
                             threshold_factor) -> ClutterResult:
    """``cl`` with its level, correlation and warning measured on the record minus the estimate's whole model.

    The clutter scan leaves one candidate out of its level estimate (enough for one object); with two or more
    objects the others' echoes and tails count as a correlated "clutter" (measured: a × 1.25 with objects at 300
    and 520 under white noise read "echoes weaker than 0.052·vi are hidden … growing as t^1.63"). The verdict
    on the first echo (``detected``, ``z``) stays the first scan's. ``t``, ``v``: the record in its own units.
    """
    model_fn = est.curves.get("model") if est.curves else None
    if len(est.echoes) < 2 or model_fn is None or not (cl.warning or cl.clutter_level > 10 * CLUTTER_FLOOR):
        return cl
    # the estimate's model is in the table's medium (t·f, v·f): back to the record's units as the background
    clean = clutter_of(fit, t, v, table, false_alarm=false_alarm, threshold_factor=threshold_factor,
                       background=model_fn() / fit.time_factor)
    return replace(cl, level_coef=clean.level_coef, level_exponent=clean.level_exponent, corr_time=clean.corr_time,
                   hidden_level=clean.hidden_level, hidden_depth=clean.hidden_depth, warning=clean.warning)


def record_in_medium(t, v, vi, mapping, *, table=None, exponent=None, noise=None, false_alarm=FALSE_ALARM,
                     progress=None):
    """:func:`estimate_in_medium` of a record ``t, v`` (shape (M,)) already in the table's units (``vi``,
    ``noise`` too) through the unit ``mapping``, for :func:`estimate_record`.

    Returns ``(Estimate, RecordMapping, ndarray, ndarray)``: the estimate with its ``medium`` block; the mapping
    composed with the fitted medium's similarity (times :attr:`MediumFit.time_factor`, so results convert back
    to the record's units); the record mapped onto the table's medium, its baseline removed.
    """
    res = estimate_in_medium((t, v), vi, table=table, exponent=exponent, noise=noise, false_alarm=false_alarm,
                             progress=progress)
    f = res.medium.time_factor
    composed = replace(mapping, time_factor=mapping.time_factor * f, velocity_factor=mapping.velocity_factor * f)
    return res.result(), composed, np.asarray(t, float) * f, (np.asarray(v, float) - res.offset) * f


_DEPTH_FIELDS = ("depth", "depth_interval", "depth_m", "depth_m_interval", "arrival_time", "arrival_time_sigma",
                 "peak_velocity", "peak_velocity_sigma", "polarity", "reflector", "mass_ratio",
                 "mass_ratio_interval", "depth_powerlaw")
