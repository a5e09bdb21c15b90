"""How the record was excited and recorded: the source (a kick or a striker) and the instrument, as the record
model needs them.

The inversion's default model is the paper's: the top grain kicked down at ``vᵢ`` at t = 0 and its velocity
recorded by an ideal sensor, so the record's first sample is ``−vᵢ``, the largest motion of the head wave. A
striker (grain 1 at rest until it is hit), an instrument's delay or low-pass response (the output rises after
t = 0) and an acceleration or displacement sensor break that: such a record starts at rest. Without a
description of the bench it is refused (:class:`LateStartError`, :func:`check_start`); with one (a scene whose
impulse is a striker or whose sensor is not ideal) the record model simulates it (:func:`model_probe`,
:func:`probe_medium`), and the source's speed is fitted from the head wave as ``vᵢ`` is for a kick.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace

import numpy as np

from ..base.errors import EstimateError

#: A record "starts at rest" unless its first sample lies this fraction of the head wave's largest motion below
#: the sensor's baseline (a kicked grain's first sample is its largest: −vᵢ, up to noise).
REST_FRACTION = 0.5
#: Time units from the start in which the head wave's largest motion is sought.
HEAD_SPAN = 2.0
#: The first motion is the first sample beyond this fraction of that largest motion (and 5 noise σ).
MOTION_FRACTION = 0.05
#: Time units after the first motion from which the head span's baseline is fitted (a kick's top grain moves
#: at ~0.015·vᵢ by then).
BASELINE_FROM = 0.3

#: The sources ``estimate(source=...)`` takes: the kick, a fitted striker, or the striker when the record starts
#: at rest.
SOURCES = ("auto", "kick", "striker")

#: The sensor fields a record model sets itself (:func:`model_probe` and the model's grid): the recorded grain,
#: the sample interval, the duration and the striker's trace.
MODEL_SENSOR_FIELDS = ("grains", "sample_interval", "duration", "record_striker")

#: The code of :class:`LateStartError` (``error.code``; the command line's JSON error names it too).
LATE_START = "record_starts_at_rest"


class LateStartError(EstimateError):
    """The record starts at rest and its motion begins later (a striker, or an instrument's delay or response)
    while the model is of a kick recorded ideally at t = 0.

    Attributes
    ----------
    code : str
        :data:`LATE_START`.
    first_motion : float
        Time (record units) of the record's first significant motion.
    """

    code = LATE_START

    def __init__(self, message: str, *, first_motion: float, parameter: str | None = "signal"):
        super().__init__(message, parameter=parameter)
        self.first_motion = float(first_motion)


def _head_baseline(t, v, start: float) -> np.ndarray:
    """The sensor's slow baseline under the head span (shape (M,)): a quadratic fitted from ``start`` (the
    first motion plus :data:`BASELINE_FROM`, where a kick's head wave has settled to a few thousandths of vᵢ),
    extrapolated to the start; zero when the span holds too few samples for it."""
    late = t >= start
    if np.count_nonzero(late) < 8:
        return np.zeros_like(v)
    return np.polyval(np.polyfit(t[late], v[late], 2), t)


def first_motion(t, v, sigma: float = 0.0):
    """Whether the record starts at rest, and the time of its first significant motion.

    Parameters
    ----------
    t, v : ndarray, shape (M,)
        The record from t = 0 (any units).
    sigma : float
        Noise σ of ``v`` (its units; >= 0).

    Returns
    -------
    at_rest : bool
        ``v(0)`` is not :data:`REST_FRACTION` of the largest motion within :data:`HEAD_SPAN` of the start below
        the record's baseline there (:func:`_head_baseline`, a drift of the impulse's size included).
    t_first : float
        Time of the first sample that differs from ``v(0)`` by :data:`MOTION_FRACTION` of the span's largest
        difference and 5 σ (``t[0]`` for a record that does not start at rest).
    """
    t, v = np.asarray(t, float), np.asarray(v, float)
    keep = t <= t[0] + HEAD_SPAN
    tt, vv = t[keep] - t[0], v[keep]
    dev = np.abs(vv - vv[0])
    moving = np.flatnonzero(dev > max(MOTION_FRACTION * float(np.max(dev)), 5.0 * sigma))
    t_move = float(tt[moving[0]]) if moving.size else 0.0
    span = vv - _head_baseline(tt, vv, t_move + BASELINE_FROM)
    peak = float(np.max(np.abs(span)))
    # a kick is the top grain's fastest downward motion, at t = 0, far below the level the record then keeps
    if not peak > 0 or span[0] <= -REST_FRACTION * peak:
        return False, float(t[0])
    return True, float(t[0]) + t_move


def check_start(t, v, sigma: float = 0.0, probe_known: bool = False) -> None:
    """Refuse a record that starts at rest when the model is a kick recorded ideally (``probe_known`` False).

    Raises
    ------
    LateStartError
        Naming the first motion's time and what would let the record be read.
    """
    if probe_known:
        return
    at_rest, t_first = first_motion(t, v, sigma)
    if at_rest:
        raise LateStartError(
            f"the record starts at rest (v(0) = {float(v[0]):.3g}) and its first motion is at t = {t_first:.3g}, "
            "not at t = 0: it is not a kick recorded at the impulse (a striker, or an instrument's delay or "
            "low-pass response). Give the trigger time of the impulse, or the bench (a scene whose impulse is "
            "the striker and whose sensor has its response, delay, gain and quantity)",
            first_motion=t_first)


def read_as_striker(t, v, source: str) -> bool:
    """Whether a record without a bench scene is read as a striker's: ``source="striker"``, or ``"auto"`` and the
    record starts at rest (:func:`first_motion`). An unknown ``source`` is an :class:`EstimateError`."""
    if source not in SOURCES:
        raise EstimateError(f"source must be one of {', '.join(map(repr, SOURCES))}, got {source!r}",
                            parameter="source")
    return source == "striker" or (source == "auto" and first_motion(t, v)[0])


def probe_known(scene) -> bool:
    """Whether ``scene`` (or None) describes a source or instrument other than a kick recorded ideally."""
    return scene is not None and (scene.impulse.has_striker or not scene.sensor.ideal)


def model_probe(scene, speed: float):
    """``(impulse, sensor)`` sections for :meth:`Scene.with_` of a record model of ``scene`` at source speed
    ``speed``: the striker's speed (its mass and contact kept) or the kick's velocity; the sensor's instrument
    (quantity, response, delay, gain) is kept and only its grid is the model's (set by the caller), the
    striker's own trace off."""
    impulse = {"striker_speed": float(speed)} if scene.impulse.has_striker else {"velocity": float(speed)}
    return impulse, {"record_striker": False}


def instrument_key(sensor) -> tuple:
    """The part of ``sensor`` a record model of it simulates, as a short hashable tuple of ``(field, value)``
    pairs: every field but :data:`MODEL_SENSOR_FIELDS` (the instrument: quantity, response, delay, gain).

    Sensors with equal keys give the same model record whatever grains, grid or duration they list, so the
    key stays a few values long however many grains a sensor records."""
    return tuple((f.name, getattr(sensor, f.name)) for f in fields(sensor) if f.name not in MODEL_SENSOR_FIELDS)


def probe_medium(record_scene, table_scene):
    """The table's medium probed as ``record_scene`` probes its own: its striker and instrument mapped onto the
    table's program units by the chain's exact similarity (masses by the grain mass, times by τ, contact
    coefficients by the host's), or None when ``record_scene`` has a kick and an ideal sensor (or is None).

    Parameters
    ----------
    record_scene : minefinder.scene.Scene or None
        The record's medium and bench, in its own units.
    table_scene : minefinder.scene.Scene
        The table's base scene (program units).
    """
    if not probe_known(record_scene):
        return None
    ch = table_scene.chain
    mapped = record_scene.similar(mass=ch.mass, contact_coefficient=ch.contact_coefficient, gravity=ch.gravity)
    sensor = mapped.sensor
    return table_scene.with_(impulse=mapped.impulse, sensor={
        "quantity": sensor.quantity, "response": sensor.response, "delay": sensor.delay, "gain": sensor.gain,
        "record_striker": False})


def first_speed(t, v, model_head, speed0: float) -> float:
    """A first guess of the source speed of a record that starts at rest: ``speed0`` scaled by the ratio of the
    record's largest head-wave motion to the model's at ``speed0`` (``model_head``: the model's samples at the
    record's times within :data:`HEAD_SPAN`). The head wave is close to linear in the source speed over the
    30 % steps the head-wave fit then takes."""
    t, v = np.asarray(t, float), np.asarray(v, float)
    sel = t <= t[0] + HEAD_SPAN
    ref = float(np.max(np.abs(model_head)))
    return float(speed0) * float(np.max(np.abs(v[sel]))) / ref if ref > 0 else float(speed0)


def instrument_banks(sensor, *banks):
    """Each of ``banks`` (:class:`~.detection.TemplateBank` or None) with its templates passed through the
    instrument of ``sensor`` (quantity, response, delay and gain, :func:`minefinder.forward.sensor.apply_sensor`),
    so that the scan matches echoes as the record shows them; the templates keep their leading-peak index and
    scale, so a match's time and amplitude are the echo's own at the grain. The banks themselves for an ideal
    sensor."""
    if sensor.ideal:
        return banks
    from ..forward.sensor import apply_sensor
    from .detection import TemplateBank

    out = []
    for bank in banks:
        if bank is None:
            out.append(None)
            continue
        dt = bank.dt
        response = sensor.response
        # the instrument's tail (five time constants of the response) and its delay lengthen each template
        tail = int(math.ceil((sensor.delay + (5.0 / (2 * math.pi * response.cutoff) if response else 0.0)) / dt)) + 2
        instrument = replace(sensor, sample_interval=dt, duration=1.0, grains=(1,))
        entries = []
        for e in bank.entries:
            s = apply_sensor(np.concatenate((e["s"], np.zeros(tail)))[:, None], instrument)[:, 0]
            sd = np.gradient(s, dt)
            entries.append(dict(e, s=s, lam=math.sqrt(float(sd @ sd) / max(float(s @ s), 1e-300))))
        out.append(TemplateBank(dt, entries))
    return tuple(out)
