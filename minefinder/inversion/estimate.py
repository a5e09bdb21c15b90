"""The two entry points of the inversion: :func:`estimate` (from a record) and :func:`estimate_from_features`.

:func:`estimate` validates its inputs once and runs, in the medium it is given, :func:`.known_medium.estimate_known`
(:func:`.multiecho.invert`, the simulator in the loop) or, with ``medium="fit"``,
:func:`.medium_estimate.estimate_in_medium`;
:func:`estimate_from_features` needs only the table's interpolants and the posterior (:mod:`.posterior`):
nothing is compiled and nothing simulated.
"""

from __future__ import annotations

import math

from ..base.validate import number, positive
from ..base.errors import EstimateError
from ..io.signal import as_signal
from ..tables.model import table_model
from .detection import FALSE_ALARM
from .posterior import AMPLITUDE_MODEL_ERROR, TIME_MODEL_ERROR, posterior
from .known_medium import estimate_known, load_estimate_table
from .noise_model import with_noise_model
from .noise_prior import model_residual, with_noise_choice, with_noise_prior
from .result import Estimate
from .runcache import single_threaded_blas
from .sensor_fit import SENSORS, estimate_at_rest, reads_at_rest
from .source import SOURCES, check_start

def estimate(signal, vi: float | None = None, *, table=None, exponent: float | None = None,
             noise: float | None = None, false_alarm: float = FALSE_ALARM, medium=None,
             echo_test=None, source: str = "auto", sensor: str = "auto") -> Estimate:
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
        (``t[0] = 0``); at least 8 samples. Converted by :func:`minefinder.io.signal.as_signal`.
    vi : float, optional
        Impulse velocity (table units); must lie in the table's calibrated range.
    table : Table, path or None
        Calibration table (templates, first guesses, medium); ``None``: the shipped tables.
    exponent : float, optional
        Contact-law exponent selecting the shipped table; default chosen from the head wave.
    noise : float, optional
        Noise standard deviation (velocity units, >= 0), a prior: used when the white noise of the residual
        it leaves (:mod:`.noise_prior`) is consistent with it, else replaced by that residual's, with a warning
        (``noise_source``); measured from the residual when omitted.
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
    source : {"auto", "kick", "striker"}
        The record's source when no ``medium`` scene describes it: ``"kick"``, the paper's (a record that starts
        at rest is refused, :class:`~.source.LateStartError`); ``"striker"``, a striker whose mass and speed are
        fitted to the head wave (:mod:`.striker_fit`; the result's ``source`` block, ``vi`` its speed, the
        table's medium); ``"auto"``: the striker when the record starts at rest, else the kick.
    sensor : {"auto", "fit", "ideal"}
        The record's sensor when no ``medium`` scene describes it: ``"fit"``, a velocity sensor's Butterworth
        cutoff, delay and gain (the gain only with ``vi``: without, ``vi`` carries it) fitted to the head wave
        (:mod:`.sensor_fit`; the result's ``sensor`` block, the table's medium); ``"ideal"``, the paper's;
        ``"auto"``: for a record that starts at rest (with ``source`` ``"auto"``), the fitted sensor when its head
        wave shows a response and the fit beats the ideal sensor and a striker by the detection threshold².

    Returns
    -------
    Estimate
        In the table's units; ``echoes`` lists every object, the top-level fields describe the shallowest.

    Raises
    ------
    SignalError
        If ``signal`` is not a valid record.
    EstimateError
        If an argument is out of range, the record does not start at the impulse, or a ``medium`` scene is not
        in program units (``parameter="medium"``). A record that starts at rest which neither a given bench
        (``medium``) nor a striker explains is a :class:`~.source.LateStartError` (code
        ``record_starts_at_rest``, with the time of its first motion).
    TableError
        If the table cannot be loaded.
    """
    if noise is not None:
        noise = number(noise, "noise", error=EstimateError, minimum=0.0, parameter="noise")
    if source not in SOURCES:
        raise EstimateError(f"source must be one of {', '.join(map(repr, SOURCES))}, got {source!r}",
                            parameter="source")
    if sensor not in SENSORS or (sensor == "fit" and medium is not None and not isinstance(medium, str)):
        raise EstimateError(f"sensor must be one of {', '.join(map(repr, SENSORS))} (and a scene's medium keeps its "
                            f"own sensor), got {sensor!r}", parameter="sensor")
    if isinstance(medium, str) and medium not in ("fit", "table"):
        raise EstimateError(f'medium must be "fit", "table" or a Scene, got {medium!r}', parameter="medium")
    if medium is None or isinstance(medium, str):
        sig = as_signal(signal)
        if reads_at_rest(sig.t, sig.v, source, sensor):
            return estimate_at_rest(sig, vi, source=source, sensor=sensor, table=table, exponent=exponent,
                                    noise=noise, false_alarm=false_alarm, echo_test=echo_test)
        if medium == "fit":
            from .medium_estimate import estimate_in_medium    # the fitted medium runs the table path itself

            check_start(sig.t, sig.v, noise or 0.0)     # a kick recorded at t = 0 is what the medium fit models
            return estimate_in_medium(signal, vi, table=table, exponent=exponent, noise=noise,
                                      false_alarm=false_alarm).result()
        medium = None
    elif medium is not None and getattr(medium, "units", "program") != "program":
        # its SI times and velocities would be read as the table's program units: every echo would be misplaced
        raise EstimateError(f"the medium is a scene in {medium.units!r} units; estimate works in the table's "
                            "program units: pass medium.converted('program') with a record in program units, or "
                            "use estimate_record(signal, vi, units='si', medium=...) for an SI record",
                            parameter="medium")
    sig = as_signal(signal)
    with single_threaded_blas():
        coloured = with_noise_model(
            sig, vi, lambda t, v, sigma: estimate_known((t, v), vi, table=table, exponent=exponent, noise=sigma,
                                                        false_alarm=false_alarm, medium=medium, echo_test=echo_test),
            table=table, exponent=exponent)
        if coloured is not None:
            return coloured
        est, choice = with_noise_prior(
            lambda sigma: estimate_known(sig, vi, table=table, exponent=exponent, noise=sigma,
                                         false_alarm=false_alarm, medium=medium, echo_test=echo_test),
            noise, lambda e: model_residual(e, sig.v))
    return with_noise_choice(est, choice)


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
    model = table_model(load_estimate_table(table, exponent))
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
