"""A sensor's low-pass response, delay and gain fitted to the head wave of a record given without its bench,
then the objects read through that sensor (:func:`estimate_with_sensor`).

A velocity sensor with a response (an analog Butterworth low-pass of order :data:`ORDER`) or a delay reports
a kicked grain's motion from rest: its record rises from zero instead of starting at ``−vᵢ``
(:func:`~.source.first_motion`), and every echo's leading peak is lowered and broadened the same way, so a
reading with the ideal sensor would take a low-passed echo for a deeper or lighter object. The cutoff, the delay
and the amplitude are fitted by Levenberg–Marquardt on the record's first :data:`~.headwave.HEAD_END` time
unit: the kick's head wave is simulated (a :data:`~.headwave.HEAD_GRAINS`-grain chain, the simulator in the
loop for ``vᵢ``) and passed through the instrument (:func:`minefinder.forward.sensor.apply_sensor`, as the
record model does), from the best of a grid of cutoffs and delays (each shipped medium screened by its grid,
the best one fitted, and every one when that fit is beyond the noise). The 90 % intervals come from the Jacobian, scaled by the misfit, with model floors.

The kick's ``vᵢ`` and the gain scale the head wave alike (the chain's response is close to linear in ``vᵢ``
over the head wave's span): the record cannot tell them apart. With ``vᵢ`` given the gain is fitted; without,
the gain is held at 1 and the fitted ``vᵢ`` carries it (a note says so).

Which reading a record that starts at rest gets (:func:`estimate_at_rest`) is decided on the head wave by the
rule the sequential fit uses between an object and its rivals: a description is preferred to a simpler one when
it lowers the head wave's χ² by more than the detection threshold² (the single-trial level of the false-alarm
probability); the kick recorded ideally is the simplest, a striker (:mod:`.striker_fit`, fitted in the medium
the sensor chose) and this sensor are rivals of one another, and a near tie keeps the striker. A pure delay of an unfiltered kick is a trigger
offset, which the record's own trigger settles: without a response in the head wave, the sensor is fitted only
when asked for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..base.errors import EstimateError, MinefinderError
from ..base.stats import Z90
from ..echo.noise import robust_sigma
from ..forward.sensor import butterworth, delayed
from .codes import CodedWarning
from .detection import threshold
from .headwave import CONTRADICT_RCHI2, HEAD_END, HEAD_GRAINS, fit_vi
from .known_medium import estimate_known, load_estimate_table
from .noise_prior import model_residual, with_noise_choice, with_noise_prior
from .scan import FLOOR_HEAD
from .simmodel import RecordModel
from .source import LateStartError, first_motion, read_as_striker
from .striker_fit import EXPLAINED_RCHI2, estimate_with_striker, fit_striker

#: How the sensor of a record without its bench is read: chosen by the head wave, fitted, or taken as ideal.
SENSORS = ("auto", "fit", "ideal")
#: Order of the Butterworth low-pass fitted.
ORDER = 2
#: Lowest cutoff fitted (cycles per time unit): slower than this, the head wave is no longer in the window.
LOWEST_CUTOFF = 0.5
#: Highest cutoff fitted, as a fraction of the record's sampling rate: faster, the response is within a sample.
HIGHEST_CUTOFF_PER_RATE = 0.2
#: Largest delay fitted (time units): the head wave's rise must lie in its window.
LARGEST_DELAY = 0.5 * HEAD_END
#: Cutoffs of the starting grid.
CUTOFF_GRID = 16
#: A cutoff interval wider than this factor (hi / lo), or reaching the highest cutoff, leaves it unresolved.
RESOLVED_CUTOFF_FACTOR = 1.5
#: Model floors of the fitted cutoff (relative) and delay (record samples), in quadrature with the fit's errors:
#: a fractional delay is interpolated (a cubic spline of the samples) over the whole record by the instrument and
#: over the head-wave window by the model, which moves the fitted delay by up to 0.04 sample (measured on the
#: low-pass family) and the cutoff with it.
CUTOFF_FLOOR, DELAY_FLOOR_SAMPLES = 0.005, 0.1
#: Model floor of the fitted gain (relative), for the same reason (its intervals held the truth by 0.02 % on the
#: family).
GAIN_FLOOR = 0.002
#: Largest steps of one iteration: in ln cutoff, in delay (time units) and in the amplitude relative to it.
MAX_LN_STEP, MAX_DELAY_STEP, MAX_AMPLITUDE_STEP = 0.5, 0.02, 0.3


@dataclass(frozen=True)
class SensorFit:
    """The velocity sensor the head wave shows (program units of the table's medium).

    Attributes
    ----------
    cutoff, cutoff_interval : float, (float, float)
        The low-pass's -3 dB frequency (cycles per time unit), with a 90 % interval (its upper end infinite
        when the head wave shows no response up to the highest cutoff fitted).
    delay, delay_interval : float, (float, float)
        Its delay (time units), with a 90 % interval.
    gain, gain_interval : float, (float, float) or None
        Its gain, with a 90 % interval; None when the gain was held at 1 (``vᵢ`` not given: it carries it).
    speed : float
        The kick's ``vᵢ`` the fit used (velocity units).
    chi2, ideal_chi2 : float
        Head-wave χ² (noise plus the head-wave model floor) of this sensor and of the ideal one.
    samples : int
        Head-wave samples fitted.
    highest_cutoff : float
        The highest cutoff the fit could reach.
    scene : minefinder.scene.Scene
        The medium with this sensor and the kick at ``speed``.
    """

    cutoff: float
    cutoff_interval: tuple
    delay: float
    delay_interval: tuple
    gain: float
    gain_interval: tuple | None
    speed: float
    chi2: float
    ideal_chi2: float
    samples: int
    highest_cutoff: float
    scene: object

    @property
    def rchi2(self) -> float:
        """Reduced χ² of the head-wave fit (three parameters)."""
        return self.chi2 / max(self.samples - 3, 1)

    @property
    def explains(self) -> bool:
        """Whether the head wave fits within :data:`~.striker_fit.EXPLAINED_RCHI2`."""
        return self.rchi2 <= EXPLAINED_RCHI2

    @property
    def response_seen(self) -> bool:
        """Whether the head wave shows a response: the cutoff's interval ends below the highest cutoff."""
        return self.cutoff_interval[1] < self.highest_cutoff

    @property
    def resolved(self) -> bool:
        """Whether the head wave constrains the cutoff to within :data:`RESOLVED_CUTOFF_FACTOR`."""
        lo, hi = self.cutoff_interval
        return self.response_seen and hi <= RESOLVED_CUTOFF_FACTOR * lo

    def to_dict(self) -> dict:
        """The estimate's ``sensor`` block: ``{basis: "fitted", quantity, kind, order, cutoff, cutoff_interval,
        delay, delay_interval, gain, gain_interval, gain_fitted, rchi2, ideal_rchi2}`` (``kind``, ``order`` and
        ``cutoff`` None when the head wave shows no response up to ``cutoff_interval[0]``)."""
        nu = max(self.samples - 3, 1)
        seen = math.isfinite(self.cutoff)              # (no response seen: none is reported)
        return dict(basis="fitted", quantity="velocity", kind="butterworth" if seen else None,
                    order=ORDER if seen else None,
                    cutoff=float(self.cutoff), cutoff_interval=[float(x) for x in self.cutoff_interval],
                    delay=float(self.delay), delay_interval=[float(x) for x in self.delay_interval],
                    gain=float(self.gain),
                    gain_interval=None if self.gain_interval is None else [float(x) for x in self.gain_interval],
                    gain_fitted=self.gain_interval is not None, rchi2=float(self.rchi2),
                    ideal_rchi2=float(self.ideal_chi2 / nu))


def ideal_sensor_block(rchi2: float | None = None) -> dict:
    """The ``sensor`` block of a record read with the ideal sensor after a sensor was tried: ``{basis: "ideal",
    quantity, gain: 1, delay: 0, cutoff: None}`` and, when a fit was tried, its head-wave ``fitted_rchi2``."""
    out = dict(basis="ideal", quantity="velocity", kind=None, cutoff=None, delay=0.0, gain=1.0)
    if rchi2 is not None:
        out["fitted_rchi2"] = float(rchi2)
    return out


def scene_sensor_block(sensor) -> dict:
    """The ``sensor`` block of a record read with its scene's instrument (the table's program units)."""
    response = sensor.response
    return dict(basis="scene", quantity=sensor.quantity, kind=None if response is None else response.kind,
                order=None if response is None else response.order,
                cutoff=None if response is None else float(response.cutoff), delay=float(sensor.delay),
                gain=float(sensor.gain))


def _ideal(scene):
    return scene.with_(sensor={"quantity": "velocity", "response": None, "delay": 0.0, "gain": 1.0})


def _with_sensor(scene, cutoff, delay, gain, speed):
    response = {"kind": "butterworth", "order": ORDER, "cutoff": float(cutoff)} if math.isfinite(cutoff) else None
    return _ideal(scene).with_(impulse={"velocity": float(speed)}, sensor={
        "response": response, "delay": float(delay), "gain": float(gain)})


class _HeadWave:
    """The ideal kick's head wave on the model's fine grid (simulated once per ``vᵢ``) and the instrument applied
    to it, at the record's head-wave times ``tt``."""

    def __init__(self, base_scene, tt, speed):
        self.base = _ideal(base_scene)
        self.tt = tt
        rm = RecordModel(self.base, speed, tt)
        self.dt, self.fine = rm.dt, rm.fine
        self.duration = float(tt[-1]) + 2 * rm.fine

    def ideal(self, speed):
        """Fine-grid ideal head wave at kick ``speed`` (None beyond the solver step's stability)."""
        try:
            rm = RecordModel(self.base, speed, self.tt, dt=self.dt)
            return rm, rm.fine_signal([], HEAD_GRAINS, self.duration)
        except MinefinderError:
            return None, None

    def through(self, rm, y_fine, cutoff, delay, gain):
        """``y_fine`` through the instrument (no response for an infinite ``cutoff``), at the record's times."""
        y = butterworth(y_fine[:, None], self.fine, ORDER, cutoff) if math.isfinite(cutoff) else y_fine[:, None]
        if delay > 0:
            y = delayed(y, self.fine, delay)
        return rm.at(gain * y[:, 0], self.tt)


def fit_sensor(base_scene, t, v, sigma: float, vi: float | None = None, iterations: int = 12) -> SensorFit:
    """Fit a velocity sensor's Butterworth cutoff, delay and gain (or, without ``vi``, the kick's ``vᵢ`` with
    the gain 1) to the head wave of the record ``(t, v)`` in the medium ``base_scene``.

    Parameters
    ----------
    base_scene : Scene
        The medium (program units); its own sensor is replaced.
    t, v : ndarray, shape (M,)
        The record from t = 0.
    sigma : float
        Noise σ of ``v`` (>= 0).
    vi : float, optional
        The kick's velocity, when known: then the gain is fitted.
    iterations : int
        Largest number of Levenberg–Marquardt steps; 0: the start the grid gives (a screen of the medium).

    Returns
    -------
    SensorFit
    """
    sel = t <= HEAD_END + 1e-9
    tt, vv = t[sel], v[sel]
    ds = float(t[1] - t[0])
    top = min(HIGHEST_CUTOFF_PER_RATE / ds, 0.45 / ds)
    peak = max(float(np.max(np.abs(vv))), 1e-12)
    speed0 = float(vi) if vi is not None else peak
    unexplained = SensorFit(math.nan, (0.0, math.inf), math.nan, (0.0, math.inf), 1.0, None, speed0, math.inf,
                            math.inf, int(tt.size), top, _ideal(base_scene))
    try:
        head = _HeadWave(base_scene, tt, speed0)
    except MinefinderError:         # a head wave beyond the medium's supported speeds: no kick explains it
        return unexplained
    gain_free = vi is not None
    bounds_lo = np.array([math.log(LOWEST_CUTOFF), 0.0, 0.0])
    bounds_hi = np.array([math.log(top), LARGEST_DELAY, math.inf])
    sims = {}

    def ideal(speed):
        key = round(speed, 15)
        if key not in sims:
            sims[key] = head.ideal(speed)
        return sims[key]

    def model(p):
        cutoff, delay, amp = math.exp(p[0]), p[1], p[2]
        rm, y = ideal(speed0 if gain_free else amp)
        if y is None:
            return None
        return head.through(rm, y, cutoff, delay, amp if gain_free else 1.0)

    def variance(p):
        return sigma**2 + (FLOOR_HEAD * (speed0 if gain_free else p[2])) ** 2

    def chi2(p):
        y = model(p)
        return float(np.sum((vv - y) ** 2) / variance(p)) if y is not None else math.inf

    # the start: the best cutoff (or none) and whole-sample delay of a grid, the amplitude scaled to the record's
    rm0, y0 = ideal(speed0)
    t_first = min(first_motion(tt, vv, sigma)[1], LARGEST_DELAY)
    delays = np.arange(0, int(t_first / head.fine + 1e-9) + 1, max(1, int(t_first / head.fine / 40)))
    best = (math.inf, None)
    grid = (*np.geomspace(LOWEST_CUTOFF, top, CUTOFF_GRID), math.inf) if y0 is not None else ()
    shifted = (tt[None, :] - delays[:, None] * head.fine).ravel()       # (every delay at once: zero before it)
    for cutoff in grid:
        y_f = butterworth(y0[:, None], head.fine, ORDER, cutoff)[:, 0] if math.isfinite(cutoff) else y0
        Y = rm0.at(y_f, shifted).reshape(delays.size, tt.size)
        yy = np.einsum("ij,ij->i", Y, Y)
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.where(yy > 0, Y @ vv / yy, 0.0)
        c = np.where(scale > 0, float(vv @ vv) - scale * (Y @ vv), math.inf)    # the residual at the best scale
        i = int(np.argmin(c))
        if c[i] < best[0]:
            best = (float(c[i]), (math.log(cutoff), delays[i] * head.fine,
                                  float(scale[i]) * (1.0 if gain_free else speed0)))
    if best[1] is None:             # no kick through a low-pass has the head wave's sign: nothing to fit
        return unexplained
    p = np.array(best[1], float)
    # an unfiltered kick fitting best: its delay and amplitude alone are fitted (no response up to the top)
    free = [0, 1, 2] if math.isfinite(p[0]) else [1, 2]
    (p, c), J = _levenberg_marquardt(vv, p, free, model, chi2, variance, gain_free, (bounds_lo, bounds_hi),
                                     iterations)
    n = int(tt.size)
    rchi2 = c / max(n - 3, 1)
    cov = np.full((3, 3), np.inf)
    try:
        cov[np.ix_(free, free)] = np.linalg.inv(J.T @ J / variance(p)) * max(1.0, rchi2)
    except (np.linalg.LinAlgError, AttributeError):     # (no Jacobian: the first trials were unstable)
        pass
    s_ln, s_delay, s_amp = (math.sqrt(x) if x >= 0 else math.inf for x in np.diag(cov))
    s_ln, s_delay = math.hypot(s_ln, CUTOFF_FLOOR), math.hypot(s_delay, DELAY_FLOOR_SAMPLES * ds)
    if gain_free:
        s_amp = math.hypot(s_amp, GAIN_FLOOR * float(p[2]))
    cutoff, delay, amp = math.exp(float(p[0])), float(p[1]), float(p[2])
    lo = cutoff * math.exp(-min(Z90 * s_ln, 50.0)) if math.isfinite(cutoff) else top
    hi = cutoff * math.exp(min(Z90 * s_ln, 50.0))
    if hi >= top or cutoff >= top * math.exp(-2 * MAX_LN_STEP):   # at the edge: no response seen up to there
        hi = math.inf
    gain, speed = (amp, speed0) if gain_free else (1.0, amp)
    gain_interval = (amp - Z90 * s_amp, amp + Z90 * s_amp) if gain_free else None
    ideal_rchi2 = fit_vi(head.base, t, v, speed, sigma)[2] if iterations else math.nan    # (not for a screen)
    return SensorFit(cutoff=cutoff, cutoff_interval=(lo, hi), delay=delay,
                     delay_interval=(max(delay - Z90 * s_delay, 0.0), delay + Z90 * s_delay), gain=gain,
                     gain_interval=gain_interval, speed=speed, chi2=float(c), ideal_chi2=ideal_rchi2 * max(n - 1, 1),
                     samples=n, highest_cutoff=top, scene=_with_sensor(base_scene, cutoff, delay, gain, speed))


def _levenberg_marquardt(vv, p, free, model, chi2, variance, gain_free, bounds, iterations):
    """``((p, χ²), J)``: Levenberg–Marquardt of ``model(p)`` to the head wave ``vv`` from ``p`` on the parameters
    ``free`` (indices into ``(ln cutoff, delay, amplitude)``), within ``bounds``; ``J`` the last Jacobian (free
    columns), None if none was formed."""
    c, lam, J = chi2(p), 1e-3, None
    k_free = len(free)
    lo = np.array([-MAX_LN_STEP, -MAX_DELAY_STEP, -MAX_AMPLITUDE_STEP])
    for _ in range(iterations):
        y = model(p)
        if y is None:
            break
        h = np.array([1e-3, 1e-4, 1e-4 * p[2]])
        cols = []
        for k in free:
            if k == 2 and gain_free:
                cols.append(y / p[2])              # the gain scales the record exactly
                continue
            shifted = model(p + np.eye(3)[k] * h[k])
            if shifted is None:
                break
            cols.append((shifted - y) / h[k])
        if len(cols) < k_free:
            break
        J = np.column_stack(cols)
        var = variance(p)
        A, g = J.T @ J / var, J.T @ (vv - y) / var
        limit = np.abs(lo) * np.array([1.0, 1.0, p[2]])
        while True:
            try:
                step = np.linalg.solve(A + lam * np.diag(np.diag(A)), g)
            except np.linalg.LinAlgError:
                step = np.zeros(k_free)
            trial = p.copy()
            trial[free] = np.clip(p[free] + np.clip(step, -limit[free], limit[free]), bounds[0][free], bounds[1][free])
            c_trial = chi2(trial) if trial[2] > 0 else math.inf
            if c_trial <= c or lam > 1e6:
                break
            lam *= 10.0
        if c_trial > c:
            break
        done = np.all(np.abs(trial[free] - p[free]) <= np.array([1e-5, 1e-6, 1e-6 * p[2]])[free])
        p, c, lam = trial, c_trial, max(lam / 10.0, 1e-6)
        if done:
            break
    return (p, c), J


def reads_at_rest(t, v, source: str, sensor: str) -> bool:
    """Whether a record without its bench is read from its head wave (:func:`estimate_at_rest`): a striker's
    (:func:`~.source.read_as_striker`) or through a fitted sensor (``sensor="fit"``).

    Raises
    ------
    EstimateError
        For an unknown ``sensor`` (``parameter="sensor"``), or a striker asked for with a fitted sensor.
    """
    if sensor not in SENSORS:
        raise EstimateError(f"sensor must be one of {', '.join(map(repr, SENSORS))}, got {sensor!r}",
                            parameter="sensor")
    if sensor == "fit" and source == "striker":
        raise EstimateError("a striker and a fitted sensor are not fitted together: the head wave is either a "
                            "striker's or a kick's through a sensor", parameter="sensor")
    return read_as_striker(t, v, source) or sensor == "fit"


def estimate_at_rest(sig, vi, *, source="auto", sensor="auto", table=None, exponent=None, noise=None,
                     false_alarm, echo_test=None):
    """:func:`~.estimate.estimate` of a record given without its bench whose head wave sets how it was excited
    and recorded (see the module docstring): a striker's (:func:`~.striker_fit.estimate_with_striker`) or a
    kick's through a fitted sensor (:func:`estimate_with_sensor`).

    Raises
    ------
    LateStartError
        When neither explains the head wave (or, ``sensor="fit"``, when the sensor does not).
    """
    t, v = sig.t - sig.t[0], sig.v
    if source == "striker" or sensor == "ideal":
        return estimate_with_striker(sig, vi, table=table, exponent=exponent, noise=noise, false_alarm=false_alarm,
                                     echo_test=echo_test)
    sigma = float(noise) if noise is not None else robust_sigma(v[t <= HEAD_END])
    tables = _tables(table, exponent)
    # each medium screened by its grid's best start, the one whose head wave it fits best then fitted; every
    # other one too when that fit is beyond the noise (a coarse grid can favour another exponent's medium)
    screen = sorted(tables, key=lambda tb: fit_sensor(tb.base_scene, t, v, sigma, vi, iterations=0).chi2
                    if len(tables) > 1 else 0.0)
    fit, tab = fit_sensor(screen[0].base_scene, t, v, sigma, vi), screen[0]
    if fit.rchi2 > CONTRADICT_RCHI2:
        fit, tab = min([(fit, tab)] + [(fit_sensor(tb.base_scene, t, v, sigma, vi), tb) for tb in screen[1:]],
                       key=lambda f: f[0].chi2)
    z2 = threshold(false_alarm, 0.0) ** 2
    if sensor == "fit":
        if not fit.explains:
            raise LateStartError(f"no velocity sensor with a Butterworth response explains the record's head wave "
                                 f"(reduced chi2 {fit.rchi2:.3g} at best)",
                                 first_motion=first_motion(t, v, sigma)[1])
        return estimate_with_sensor(sig, vi, fit, tab, noise=noise, false_alarm=false_alarm, echo_test=echo_test)
    evident = fit.explains and fit.response_seen and fit.ideal_chi2 - fit.chi2 > z2
    if evident:             # the striker as the rival, in the medium the sensor chose (a cheaper check)
        striker = fit_striker(tab.base_scene, t, v, sigma)
        striker_chi2 = striker.rchi2 * max(int(np.count_nonzero(t <= HEAD_END + 1e-9)) - 2, 1)
        if not (striker.rchi2 <= EXPLAINED_RCHI2 and striker_chi2 < fit.chi2 + z2):
            return estimate_with_sensor(sig, vi, fit, tab, noise=noise, false_alarm=false_alarm,
                                        echo_test=echo_test)
    est = estimate_with_striker(sig, vi, table=table, exponent=exponent, noise=noise, false_alarm=false_alarm,
                                echo_test=echo_test)
    return replace(est, sensor=ideal_sensor_block(fit.rchi2))


def _tables(table, exponent):
    if table is not None or exponent is not None:
        return [load_estimate_table(table, exponent)]
    from .multiecho import shipped_tables

    return list(shipped_tables().values())


def estimate_with_sensor(sig, vi, fit: SensorFit, tab, *, noise=None, false_alarm, echo_test=None):
    """The objects of the record ``sig`` read through the fitted sensor ``fit`` in the medium of table ``tab``
    (:func:`~.known_medium.estimate_known`, ``vᵢ`` refitted on the head wave through it); the result's
    ``sensor`` block gives the sensor, a ``sensor_unresolved`` warning a cutoff the head wave does not pin."""
    est, choice = with_noise_prior(
        lambda s: estimate_known(sig, vi, table=tab, noise=s, false_alarm=false_alarm, medium=fit.scene,
                                 echo_test=echo_test), noise, lambda e: model_residual(e, sig.v))
    est = with_noise_choice(est, choice)
    lo, hi = fit.cutoff_interval
    notes = est.notes + (f"the record starts at rest: read through a velocity sensor with a Butterworth low-pass "
                         f"of order {ORDER}, cutoff {fit.cutoff:.4g} [{lo:.4g}, {hi:.4g}] and delay {fit.delay:.4g} "
                         "fitted to the head wave (in the table's medium)",)
    warnings = est.warnings
    if fit.gain_interval is None:
        # a gain g read as vi·g moves the objects slightly (the chain is not linear in vi): measured, g = 1.5 put
        # an object at 150 at 150.09 with mass 0.513 for 0.5, outside their intervals
        warnings += (CodedWarning("the sensor's gain cannot be told from the kick's vi on the head wave and no vi "
                                  f"was given: the gain is taken as 1, and vi ({est.vi:.4g}) carries it; the objects' "
                                  "depths and masses assume it (give vi to fit the gain)", "sensor_gain_in_vi"),)
    if not fit.resolved:
        warnings += (CodedWarning(f"the head wave does not resolve the sensor's cutoff ({lo:.3g} to {hi:.3g} cycles "
                                  "per time unit): the objects' depths and masses assume the fitted one",
                                  "sensor_unresolved"),)
    return replace(est, sensor=fit.to_dict(), notes=notes, warnings=warnings)
