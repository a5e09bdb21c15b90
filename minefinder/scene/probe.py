"""How a scene probes its chain: the source (a velocity kick or a striker) and the sensor (grains, sampling and
the instrument's response). :mod:`minefinder.scene.schema` holds the rest of the scene and re-exports these.

Program units throughout, like the rest of a scene; :meth:`Impulse.scaled` and :meth:`Sensor.scaled` give the
same source and sensor with every number of one kind rescaled (the scene's change of units and its
dynamically similar copies).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..base.errors import SceneError
from ..base.validate import number, shown

#: The quantities a sensor may report (``sensor.quantity``), all of the sensor grain's motion, positive upward.
QUANTITIES = ("velocity", "acceleration", "displacement")
#: The instrument responses ``sensor.response.kind`` may name, and the orders a Butterworth response may have.
RESPONSE_KINDS = ("butterworth",)
BUTTERWORTH_ORDERS = (1, 8)
STRIKER_KEYS = ("striker_mass", "striker_speed", "striker_contact_coefficient")


def _positive(key: str, value, *, integer=False):
    return number(value, key, error=SceneError, minimum=0, strict_min=True, integer=integer)


@dataclass(frozen=True)
class Impulse:
    """The source: grain 1 starts moving down at ``velocity`` (the kick), or a striker hits it.

    Attributes
    ----------
    velocity : float
        The kick's downward speed of grain 1 from static equilibrium. Unused with a striker (grain 1 then
        starts at rest); a velocity other than the default beside a striker is refused, and a scene file may not
        give both (:func:`check_impulse_table`): one of two contradictory sources would be ignored.
    striker_mass, striker_speed : float or None
        A striker body of this mass touching grain 1 at t = 0 (zero overlap) and moving down at this speed;
        both or neither. It interacts with grain 1 by the chain's contact law (same exponent) and feels its
        weight (``striker_mass·gravity``): see :mod:`minefinder.forward.striker`.
    striker_contact_coefficient : float or None
        ``a`` of the striker's contact with grain 1 (default: the chain's ``contact_coefficient``).
    """

    velocity: float = 0.1
    striker_mass: float | None = None
    striker_speed: float | None = None
    striker_contact_coefficient: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "velocity", _positive("impulse.velocity", self.velocity))
        for key in STRIKER_KEYS:
            if getattr(self, key) is not None:
                object.__setattr__(self, key, _positive(f"impulse.{key}", getattr(self, key)))
        if (self.striker_mass is None) != (self.striker_speed is None):
            given, missing = ("striker_mass", "striker_speed")[:: 1 if self.striker_mass is not None else -1]
            raise SceneError(f"impulse.{given} needs impulse.{missing} (a striker has both a mass and a speed)")
        if self.striker_contact_coefficient is not None and self.striker_mass is None:
            raise SceneError("impulse.striker_contact_coefficient needs a striker (impulse.striker_mass and "
                             "impulse.striker_speed)")
        if self.striker_mass is not None and self.velocity != Impulse.velocity:
            raise SceneError("impulse.velocity and impulse.striker_mass exclude each other: with a striker grain 1 "
                             "starts at rest (give the striker's speed as impulse.striker_speed)")

    @property
    def has_striker(self) -> bool:
        """Whether the source is a striker (else the kick)."""
        return self.striker_mass is not None

    @property
    def speed(self) -> float:
        """The downward speed the source starts with: the striker's, or the kick's (velocity units)."""
        return self.striker_speed if self.has_striker else self.velocity

    def scaled(self, mass, velocity, contact_coefficient) -> "Impulse":
        """The same source with masses, velocities and contact coefficients mapped by these functions."""
        if not self.has_striker:
            return Impulse(velocity(self.velocity))
        a = self.striker_contact_coefficient
        return replace(self, striker_mass=mass(self.striker_mass), striker_speed=velocity(self.striker_speed),
                       striker_contact_coefficient=None if a is None else contact_coefficient(a))

    def table(self) -> dict:
        """The ``[impulse]`` table: ``velocity`` for the kick, the striker's keys (those set) for a striker."""
        if not self.has_striker:
            return {"velocity": self.velocity}
        return {key: getattr(self, key) for key in STRIKER_KEYS if getattr(self, key) is not None}


def check_impulse_table(raw) -> None:
    """Refuse an ``[impulse]`` table that gives ``velocity`` beside striker keys (:class:`SceneError`)."""
    if isinstance(raw, dict) and "velocity" in raw and any(key in raw for key in STRIKER_KEYS):
        striker = next(key for key in STRIKER_KEYS if key in raw)
        raise SceneError(f"impulse.velocity and impulse.{striker} exclude each other: with a striker grain 1 starts "
                         "at rest (give the striker's speed as impulse.striker_speed)")


@dataclass(frozen=True)
class SensorResponse:
    """An instrument's low-pass response: a causal analog Butterworth filter.

    Attributes
    ----------
    kind : {"butterworth"}
    order : int
        1 to 8.
    cutoff : float
        The -3 dB frequency in cycles per time unit (not angular), below the Nyquist frequency
        ``1 / (2·sample_interval)`` (checked by :class:`Sensor`).
    """

    kind: str = "butterworth"
    order: int = 2
    cutoff: float = 1.0

    def __post_init__(self):
        if self.kind not in RESPONSE_KINDS:
            raise SceneError(f'sensor.response.kind must be "butterworth", got {shown(self.kind)}')
        lo, hi = BUTTERWORTH_ORDERS
        object.__setattr__(self, "order", number(self.order, "sensor.response.order", error=SceneError, minimum=lo,
                                                 maximum=hi, integer=True))
        object.__setattr__(self, "cutoff", _positive("sensor.response.cutoff", self.cutoff))

    @classmethod
    def from_value(cls, value) -> "SensorResponse":
        """A response from its TOML inline table (or itself); unknown keys are a :class:`SceneError`."""
        if isinstance(value, SensorResponse):
            return value
        if not isinstance(value, dict):
            raise SceneError(f"sensor.response must be a table such as {{kind = \"butterworth\", order = 2, "
                             f"cutoff = 50.0}}, got {shown(value)}")
        unknown = sorted(set(value) - {"kind", "order", "cutoff"})
        if unknown:
            raise SceneError(f"unknown key sensor.response.{unknown[0]} (known: cutoff, kind, order)")
        if "cutoff" not in value:
            raise SceneError("sensor.response needs its cutoff (the -3 dB frequency, cycles per time unit)")
        return cls(**value)

    def table(self) -> dict:
        return {"kind": self.kind, "order": self.order, "cutoff": self.cutoff}


@dataclass(frozen=True)
class Sensor:
    """Recorded grains (1-based), sample interval, duration (a time or ``"auto"``) and the instrument.

    Attributes
    ----------
    grains : tuple of int
        1-based grains recorded (grain 1 on top).
    sample_interval : float
        Time between samples.
    duration : float or "auto"
    quantity : {"velocity", "acceleration", "displacement"}
        What the instrument reports of each grain's motion (positive upward; displacement from equilibrium).
    response : SensorResponse or None
        The instrument's low-pass response (None: ideal). A TOML inline table is accepted.
    delay : float
        The instrument's delay (time, >= 0): its output at t is its input at t - delay (0 before).
    gain : float
        The instrument's gain (> 0).
    record_striker : bool
        Also record the striker's velocity (needs a striker; the striker is no grain: grain indices keep their
        meaning). The striker's record is its true velocity, not passed through the instrument.

    All instrument fields at their defaults are an ideal velocity sensor: the record is the integrator's,
    bit for bit (:mod:`minefinder.forward.sensor`).
    """

    grains: tuple = (1,)
    sample_interval: float = 0.002
    duration: float | str = 30.0
    quantity: str = "velocity"
    response: SensorResponse | None = None
    delay: float = 0.0
    gain: float = 1.0
    record_striker: bool = False

    def __post_init__(self):
        grains = self.grains
        if isinstance(grains, (int, np.integer)) and not isinstance(grains, bool):
            grains = (grains,)
        if not isinstance(grains, (list, tuple)) or len(grains) == 0:
            raise SceneError(f"sensor.grains must be a non-empty list of grain indices, got {shown(self.grains)}")
        grains = tuple(number(g, "sensor.grains", error=SceneError, minimum=1, integer=True) for g in grains)
        if len(set(grains)) != len(grains):
            raise SceneError(f"sensor.grains has duplicates: {list(grains)}")
        object.__setattr__(self, "grains", grains)
        object.__setattr__(self, "sample_interval", _positive("sensor.sample_interval", self.sample_interval))
        if isinstance(self.duration, str):
            if self.duration != "auto":
                raise SceneError(f'sensor.duration must be a positive number or "auto", got {shown(self.duration)}')
        else:
            object.__setattr__(self, "duration", _positive("sensor.duration", self.duration))
        self._check_instrument()

    def _check_instrument(self):
        if self.quantity not in QUANTITIES:
            raise SceneError(f"sensor.quantity must be one of {', '.join(QUANTITIES)}, got {shown(self.quantity)}")
        if self.response is not None:
            response = SensorResponse.from_value(self.response)
            nyquist = 0.5 / self.sample_interval
            if response.cutoff >= nyquist:
                raise SceneError(f"sensor.response.cutoff = {response.cutoff:g} must lie below the Nyquist frequency "
                                 f"1/(2·sensor.sample_interval) = {nyquist:g}")
            object.__setattr__(self, "response", response)
        object.__setattr__(self, "delay", number(self.delay, "sensor.delay", error=SceneError, minimum=0))
        object.__setattr__(self, "gain", _positive("sensor.gain", self.gain))
        if not isinstance(self.record_striker, (bool, np.bool_)):
            raise SceneError(f"sensor.record_striker must be true or false, got {shown(self.record_striker)}")
        object.__setattr__(self, "record_striker", bool(self.record_striker))

    @property
    def ideal(self) -> bool:
        """Whether the instrument reports the grains' velocity unchanged (every instrument field at its default)."""
        return self.quantity == "velocity" and self.response is None and self.delay == 0 and self.gain == 1

    def scaled(self, time) -> "Sensor":
        """The same sensor with every time mapped by ``time`` (frequencies by its reciprocal)."""
        response = self.response
        if response is not None:
            response = replace(response, cutoff=1.0 / time(1.0 / response.cutoff))
        return replace(self, sample_interval=time(self.sample_interval),
                       duration=self.duration if self.duration == "auto" else time(self.duration),
                       response=response, delay=time(self.delay) if self.delay else 0.0)

    def table(self) -> dict:
        """The ``[sensor]`` table; instrument fields at their defaults are left out (an ideal sensor's table is
        what it was before the instrument had fields)."""
        out = {"grains": list(self.grains), "sample_interval": self.sample_interval, "duration": self.duration}
        if self.quantity != "velocity":
            out["quantity"] = self.quantity
        if self.response is not None:
            out["response"] = self.response.table()
        if self.delay:
            out["delay"] = self.delay
        if self.gain != 1:
            out["gain"] = self.gain
        if self.record_striker:
            out["record_striker"] = True
        return out


def check_probe(scene) -> None:
    """Refuse a sensor that records a striker the scene does not have (:class:`SceneError`)."""
    if scene.sensor.record_striker and not scene.impulse.has_striker:
        raise SceneError("sensor.record_striker needs a striker (impulse.striker_mass and impulse.striker_speed)")
