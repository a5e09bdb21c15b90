"""The two entry points of the inversion: :func:`estimate` (from a record) and :func:`estimate_from_features`.

:func:`estimate` validates its inputs once and runs :func:`.multiecho.invert` (the simulator in the loop);
:func:`estimate_from_features` needs only the table's interpolants and the posterior (:mod:`.posterior`):
nothing is compiled and nothing simulated.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import number, positive, probability
from ..errors import EstimateError
from ..signal_io import as_signal
from ..table_model import table_model
from .detection import FALSE_ALARM
from .posterior import AMPLITUDE_MODEL_ERROR, TIME_MODEL_ERROR, posterior
from .result import BottomEstimate, EchoEstimate, Estimate

#: Fewest samples of a record that can be searched.
MIN_SAMPLES = 8

#: Fields of an :class:`Estimate` that stay None when the data support no reflector.
_NOTHING = dict(depth=None, depth_interval=None, depth_m=None, depth_m_interval=None, arrival_time=None,
                arrival_time_sigma=None, peak_velocity=None, peak_velocity_sigma=None, polarity=None,
                reflector=None, mass_ratio=None, mass_ratio_interval=None, depth_powerlaw=None)


def _load(table, exponent):
    from ..tables import resolve_table

    return resolve_table(table, exponent if table is None else None)    # a given table is used as it is


def estimate(signal, vi: float | None = None, *, table=None, exponent: float | None = None,
             noise: float | None = None, false_alarm: float = FALSE_ALARM, medium=None,
             echo_test=None) -> Estimate:
    """Every buried object of a surface record (shallowest first), and the chain's bottom.

    The model of the record is the simulator (:mod:`.multiecho`): ``simulate(medium + objects, N, vᵢ)`` with
    fractional depths by time-aligned blending of neighbouring integer depths.

    1. **Checks.** ``vᵢ`` (default ``−v(0)``) is refined on the head wave; a given one the record
       contradicts is replaced, with a warning. A record that does not start at the impulse is refused.
       Without ``table`` and ``exponent`` the exponent is the shipped medium's whose head wave fits best; a
       given exponent that fits clearly worse is replaced, with a warning naming both.
    2. **Sequential detection.** The residual (record minus the model of everything found so far) is scanned
       with a matched filter (table templates, noise + model floor); the earliest significant echo is fitted
       as an object or, if wall-like and better explained so, as the bottom; repeat until nothing
       significant remains. ``detected`` means at least one object; the first detection's level has
       false-alarm probability ``false_alarm`` on pure noise (Rice's formula over the whole scan).
    3. **Fit.** Depth and ln mass of each object by Gauss–Newton with the simulator in the loop (jointly
       where echoes overlap); 90 % intervals from the Jacobian, scaled by the misfit, with model floors.

    Parameters
    ----------
    signal : Signal, SimulationResult or (t, v)
        Uniformly sampled top-grain velocity in the table's units (positive upward), from the impulse on
        (``t[0] = 0``); at least 8 samples. Converted by :func:`minefinder.signal_io.as_signal`.
    vi : float, optional
        Impulse velocity (table units); must lie in the table's calibrated range.
    table : Table, path or None
        Calibration table (templates, first guesses, medium); ``None``: the shipped tables.
    exponent : float, optional
        Contact-law exponent selecting the shipped table; default chosen from the head wave.
    noise : float, optional
        Noise standard deviation (velocity units, >= 0); estimated from the residual when omitted.
    false_alarm : float
        False-alarm probability of ``detected`` on a record with no object, in (0, 1).
    medium : "fit", "table", minefinder.scene.Scene or None
        ``"fit"``: fit stiffness, damping and vᵢ to the head wave and estimate in that medium, with clutter-aware
        detection and the medium's uncertainty in the intervals (:mod:`.medium_estimate`); ``"table"`` or None
        (the default, so that a record known to be of the table's medium is not refitted): the table's base
        scene; a Scene: that medium (program units of the table). ``minefinder estimate`` fits by default.
    echo_test : callable, optional
        Judges each fitted echo on the record minus every other object's model (see
        :func:`~.multiecho.invert`); the fitted medium's clutter test uses it.

    Returns
    -------
    Estimate
        In the table's units; ``echoes`` lists every object, the top-level fields describe the shallowest.

    Raises
    ------
    SignalError
        If ``signal`` is not a valid record.
    EstimateError
        If an argument is out of range, or the record does not start at the impulse.
    TableError
        If the table cannot be loaded.
    """
    from .multiecho import invert

    if isinstance(medium, str):
        if medium == "fit":
            from .medium_estimate import estimate_in_medium

            return estimate_in_medium(signal, vi, table=table, exponent=exponent, noise=noise,
                                      false_alarm=false_alarm).result()
        if medium != "table":
            raise EstimateError(f'medium must be "fit", "table" or a Scene, got {medium!r}', parameter="medium")
        medium = None
    sig = as_signal(signal)
    t, v = sig.t, sig.v
    if t.size < MIN_SAMPLES:
        raise EstimateError(f"the signal needs at least {MIN_SAMPLES} samples, has {t.size}", parameter="signal")
    if noise is not None:
        noise = number(noise, "noise", error=EstimateError, minimum=0.0, parameter="noise")
    false_alarm = probability(false_alarm, "false_alarm", error=EstimateError, parameter="false_alarm")
    tab = None
    if table is not None:
        tab = _load(table, None)
    if vi is not None:
        vi = positive(vi, "vi", error=EstimateError, parameter="vi")
        if tab is not None:
            table_model(tab).check_vi(vi)
    if exponent is not None and tab is None:
        exponent = number(exponent, "exponent", error=EstimateError, parameter="exponent")
        from ..tables import available_default_tables

        if exponent not in available_default_tables():           # (loading one to check would cost ~50 ms)
            _load(None, exponent)                                # raises the TableError listing what ships
    res = invert(t, v, vi, table=tab, exponent=exponent, noise=noise, false_alarm=false_alarm, medium=medium,
                 echo_test=echo_test)
    return _to_estimate(res)


def _to_estimate(res) -> Estimate:
    """The :class:`Estimate` of :func:`~.multiecho.invert`'s result."""
    model, vi = res["model"], res["vi"]
    echoes = tuple(EchoEstimate(**{k: e[k] for k in EchoEstimate.__dataclass_fields__}) for e in res["echoes"])
    bottom = BottomEstimate(**res["bottom"]) if res["bottom"] is not None else None
    common = dict(noise_sigma=res["noise_sigma"], detection_statistic=res["detection_statistic"],
                  detection_threshold=res["detection_threshold"], false_alarm=res["false_alarm"], vi=vi,
                  exponent=res["exponent"], echoes=echoes, bottom=bottom, warnings=tuple(res["warnings"]),
                  searched_depths=tuple(res["searched_depths"]), vi_source=res["vi_source"],
                  notes=tuple(res["notes"]), timing=res["timing"], curves=res.get("curves", {}))
    if not echoes:
        return Estimate(detected=False, snr=res["detection_statistic"], **_NOTHING, **common)
    e, raw = echoes[0], res["echoes"][0]
    d, (lo, hi) = e.depth, e.depth_interval
    sd = raw["depth_sigma"]
    T0, _ = model.features(vi, np.clip(d, model.depth[0], model.depth[-1]), 1.0)
    T1, _ = model.features(vi, np.clip(d + 1, model.depth[0], model.depth[-1]), 1.0)
    grid = np.linspace(d - 5 * sd, d + 5 * sd, 201)
    pdf = np.exp(-0.5 * ((grid - d) / sd) ** 2) / (sd * math.sqrt(2 * math.pi))
    A = e.peak_velocity
    mismatch = [w for w in res["warnings"] if "differs from the table" in w]
    message = mismatch[0] if mismatch else ("" if raw["converged"] else "the fit had not fully converged")
    return Estimate(
        detected=True, depth=d, depth_interval=(lo, hi), depth_m=e.depth_m,
        depth_m_interval=(model.depth_in_metres(lo), model.depth_in_metres(hi)), arrival_time=e.arrival_time,
        arrival_time_sigma=abs(float(T1 - T0)) * sd, peak_velocity=A,
        peak_velocity_sigma=math.sqrt(res["noise_sigma"] ** 2 + res["model_floor"] ** 2),
        polarity=-1 if e.reflector == "light" else 1, reflector=e.reflector, mass_ratio=e.mass_ratio,
        mass_ratio_interval=e.mass_ratio_interval, snr=e.snr,
        depth_powerlaw=model.powerlaw_depth(vi, A) if A else None, fit_rchi2=raw["rchi2"], fit_misfit=None,
        converged=raw["converged"], message=message, posterior_depth=grid, posterior_pdf=pdf, **common)


def estimate_from_features(peak_velocity: float, arrival_time: float, vi: float, *, table=None,
                           exponent: float = 2.5, velocity_sigma: float | None = None,
                           time_sigma: float | None = None) -> Estimate:
    """Invert features measured elsewhere: the echo's signed leading-peak velocity and its arrival time.

    Only the posterior step of :func:`estimate` runs. ``depth`` is None when no calibrated (depth, mass)
    reproduces the features (χ² of the posterior median ≥ 25).

    Parameters
    ----------
    peak_velocity : float
        Signed returned leading-peak velocity ``v_r`` (table units; negative: the top grain moved down first).
    arrival_time : float
        Time of that leading peak after the impulse (table units, > 0).
    vi : float
        Impulse velocity (table units).
    table : Table, path or None
        Calibration table; ``None`` uses the shipped table for ``exponent``.
    exponent : float
        Contact-law exponent selecting the shipped table.
    velocity_sigma, time_sigma : float, optional
        Standard errors of the two features (> 0); default 2 % of ``|v_r|`` and 1e-3 time units.

    Returns
    -------
    Estimate
        ``detection_threshold`` and ``false_alarm`` are 0 (nothing was scanned); ``snr`` is
        ``|v_r| / velocity_sigma``.
    """
    peak_velocity = number(peak_velocity, "peak_velocity", error=EstimateError, parameter="vr")
    if peak_velocity == 0:
        raise EstimateError("peak_velocity must be non-zero (its sign is the echo's polarity)", parameter="vr")
    arrival_time = positive(arrival_time, "arrival_time", error=EstimateError, parameter="tr")
    if velocity_sigma is not None:
        velocity_sigma = positive(velocity_sigma, "velocity_sigma", error=EstimateError, parameter="noise")
    if time_sigma is not None:
        time_sigma = positive(time_sigma, "time_sigma", error=EstimateError, parameter="time_sigma")
    model = table_model(_load(table, exponent))
    vi = model.check_vi(vi)
    var_A = (velocity_sigma if velocity_sigma is not None else 0.02 * abs(peak_velocity)) ** 2
    var_T = (time_sigma if time_sigma is not None else 1e-3) ** 2
    T, A = float(arrival_time), float(peak_velocity)
    post = posterior(model, vi, T, A, var_T, var_A)
    d_lo, d_med, d_hi = post.depth_quantiles()
    m_lo, m_med, m_hi = post.log_mass_quantiles()
    Tm, Am = model.features(vi, d_med, math.exp(m_med))
    chi2 = (T - float(Tm)) ** 2 / (var_T + TIME_MODEL_ERROR**2) + (A - float(Am)) ** 2 / (
        var_A + (AMPLITUDE_MODEL_ERROR * float(Am)) ** 2)
    ok = chi2 < 25.0
    snr = abs(A) / math.sqrt(var_A)
    return Estimate(
        detected=True, depth=d_med if ok else None, depth_interval=(d_lo, d_hi) if ok else None,
        depth_m=model.depth_in_metres(d_med) if ok else None,
        depth_m_interval=(model.depth_in_metres(d_lo), model.depth_in_metres(d_hi)) if ok else None,
        arrival_time=T, arrival_time_sigma=math.sqrt(var_T), peak_velocity=A, peak_velocity_sigma=math.sqrt(var_A),
        polarity=1 if A > 0 else -1, reflector=("light" if post.light_fraction() >= 0.5 else "heavy") if ok else None,
        mass_ratio=math.exp(m_med) if ok else None,
        mass_ratio_interval=(math.exp(m_lo), math.exp(m_hi)) if ok else None, snr=snr,
        noise_sigma=math.sqrt(var_A), detection_statistic=snr, detection_threshold=0.0, false_alarm=0.0,
        depth_powerlaw=model.powerlaw_depth(vi, A), vi=vi, exponent=model.exponent, converged=ok,
        message="" if ok else f"no calibrated (depth, mass) reproduces these features (chi2 = {chi2:.1f})",
        posterior_depth=post.depths, posterior_pdf=post.depth_density())
