"""Unit systems: program units, SI and the conversion of mechanical quantities between them.

:class:`UnitSystem` is a consistent mechanical unit system given by its units of length, mass and time
(in metres, kilograms and seconds), with conversions of derived quantities to and from SI.
:data:`PROGRAM` is the "program units" system of Hong & Kim (after Sen et al.): distance 1e-5 m, mass
2.36e-5 kg, time 1.0102e-3 s.  In it standard gravity is ``9.81 m/s^2 * (1.0102e-3 s)^2 / 1e-5 m = 1.0011``
(``PROGRAM.standard_gravity`` gives the exact value for g0 = 9.80665 m/s^2, 1.0008).  The paper rounds this
to g = 1; minefinder keeps g as an explicit scene parameter in whatever unit system the scene uses and
never forces it.

The characteristic scales of a loaded chain (:func:`characteristic_scales`, :class:`Scales`,
:func:`to_dimensionless`, :func:`from_dimensionless`) are defined in :mod:`minefinder.physics.scales` and
re-exported here.

Examples
--------
>>> from minefinder.physics.units import PROGRAM, SI, characteristic_scales
>>> round(PROGRAM.to_si(1.0, "acceleration"), 4)        # one program unit of acceleration, m/s^2
9.7991
>>> sc = characteristic_scales(mass=1.0, contact_coefficient=5657.0, exponent=2.5, gravity=1.0)
>>> round(sc.to_dimensionless(0.1, "velocity"), 3)        # the paper's impulse v_i = 0.1
2.418
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..base.errors import SceneError
from .scales import (DIMENSIONLESS_KINDS, Scales, characteristic_scales, check_exponent, float_or_array,
                     from_dimensionless, to_dimensionless)

__all__ = [
    "UnitSystem",
    "PROGRAM",
    "SI",
    "STANDARD_GRAVITY_M_S2",
    "KINDS",
    "convert",
    "Scales",
    "characteristic_scales",
    "to_dimensionless",
    "from_dimensionless",
    "DIMENSIONLESS_KINDS",
]

#: Standard gravity g0 in m/s^2 (CGPM 1901, exact by definition).
STANDARD_GRAVITY_M_S2 = 9.80665

# Dimension of each quantity kind as exponents of (mass, length, time).
_DIMENSIONS: dict[str, tuple[float, float, float]] = {
    "length": (0.0, 1.0, 0.0),
    "mass": (1.0, 0.0, 0.0),
    "time": (0.0, 0.0, 1.0),
    "velocity": (0.0, 1.0, -1.0),
    "acceleration": (0.0, 1.0, -2.0),
    "force": (1.0, 1.0, -2.0),
    "energy": (1.0, 2.0, -2.0),
    "density": (1.0, -3.0, 0.0),
    "pressure": (1.0, -1.0, -2.0),
}

_CONTACT = "contact_coefficient"

#: Quantity kinds accepted by :meth:`UnitSystem.to_si` / :meth:`UnitSystem.from_si`.  The contact
#: coefficient is written ``"contact_coefficient:n"`` (e.g. ``"contact_coefficient:2.5"``) or
#: ``"contact_coefficient"`` together with the keyword ``exponent=n``.
KINDS: tuple[str, ...] = tuple(_DIMENSIONS) + (_CONTACT + ":n",)


def _dimension(kind: str, exponent: float | None) -> tuple[float, float, float]:
    """Return the (mass, length, time) exponents of ``kind``; see :data:`KINDS`."""
    if not isinstance(kind, str):
        raise SceneError(f"unit kind must be a string, got {kind!r}")
    name, sep, tail = kind.partition(":")
    if name == _CONTACT:
        if sep:
            n = check_exponent(tail, f"unit kind {kind!r}")
            if exponent is not None and float(exponent) != n:
                raise SceneError(
                    f"unit kind {kind!r} contradicts exponent={exponent!r}; give the exponent once"
                )
        elif exponent is None:
            raise SceneError(
                "unit kind 'contact_coefficient' needs its force-law exponent: "
                "pass exponent=n or write 'contact_coefficient:n'"
            )
        else:
            n = check_exponent(exponent, "contact_coefficient")
        # a has the dimension of energy / length**n = mass length**(2-n) time**-2
        return (1.0, 2.0 - n, -2.0)
    if sep or name not in _DIMENSIONS:
        raise SceneError(f"unknown unit kind {kind!r}; valid kinds: {', '.join(KINDS)}")
    if exponent is not None:
        raise SceneError(f"exponent= only applies to 'contact_coefficient', not to {kind!r}")
    return _DIMENSIONS[name]


@dataclass(frozen=True)
class UnitSystem:
    """A consistent mechanical unit system defined by its base units.

    Parameters
    ----------
    length_m : float
        The unit of length, in metres (> 0).
    mass_kg : float
        The unit of mass, in kilograms (> 0).
    time_s : float
        The unit of time, in seconds (> 0).

    Raises
    ------
    SceneError
        If a base unit is not a finite positive number.

    Notes
    -----
    A value ``x`` expressed in this system is ``x * unit`` in SI, where ``unit`` is
    ``mass_kg**p * length_m**q * time_s**r`` for a quantity of dimension M^p L^q T^r; see
    :meth:`factor`.
    """

    length_m: float
    mass_kg: float
    time_s: float

    def __post_init__(self) -> None:
        for field in ("length_m", "mass_kg", "time_s"):
            value = getattr(self, field)
            try:
                ok = math.isfinite(float(value)) and float(value) > 0.0
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise SceneError(f"UnitSystem.{field} must be a finite positive number, got {value!r}")
            object.__setattr__(self, field, float(value))

    # -- derived units ------------------------------------------------------------------------
    @property
    def velocity_m_s(self) -> float:
        """float: The unit of velocity, in m/s."""
        return self.length_m / self.time_s

    @property
    def acceleration_m_s2(self) -> float:
        """float: The unit of acceleration, in m/s^2."""
        return self.length_m / self.time_s**2

    @property
    def force_N(self) -> float:  # noqa: N802 - the unit symbol is N
        """float: The unit of force, in newtons."""
        return self.mass_kg * self.length_m / self.time_s**2

    @property
    def energy_J(self) -> float:  # noqa: N802 - the unit symbol is J
        """float: The unit of energy, in joules."""
        return self.mass_kg * self.length_m**2 / self.time_s**2

    @property
    def standard_gravity(self) -> float:
        """float: Standard gravity g0 = 9.80665 m/s^2 expressed in this system.

        A convenience for building scenes; minefinder never substitutes it for the scene's own ``g``.
        """
        return STANDARD_GRAVITY_M_S2 / self.acceleration_m_s2

    # -- conversions --------------------------------------------------------------------------
    def factor(self, kind: str, *, exponent: float | None = None) -> float:
        """SI value of one unit of ``kind`` in this system.

        Parameters
        ----------
        kind : str
            One of :data:`KINDS`: ``"length"``, ``"mass"``, ``"time"``, ``"velocity"``,
            ``"acceleration"``, ``"force"``, ``"energy"``, ``"density"``, ``"pressure"`` or the
            contact coefficient ``"contact_coefficient:n"`` / ``"contact_coefficient"`` with
            ``exponent=n``.
        exponent : float, optional
            The exponent ``n`` of the potential ``a delta**n``; only for the contact coefficient,
            whose SI unit is J/m**n = N/m**(n-1) (J/m^(5/2) for Hertz).

        Returns
        -------
        float
            The SI value of one unit (m, kg, s, m/s, m/s^2, N, J, kg/m^3, Pa or J/m**n).

        Raises
        ------
        SceneError
            For an unknown kind, a missing or contradictory exponent, or an exponent <= 1.
        """
        p, q, r = _dimension(kind, exponent)
        return self.mass_kg**p * self.length_m**q * self.time_s**r

    def to_si(self, value: Any, kind: str, *, exponent: float | None = None) -> float | np.ndarray:
        """Convert ``value`` from this system to SI.

        Parameters
        ----------
        value : float or array_like
            Value(s) in units of this system.
        kind : str
            Quantity kind, see :meth:`factor`.
        exponent : float, optional
            Force-law exponent ``n``, only with ``kind="contact_coefficient"``.

        Returns
        -------
        float or numpy.ndarray
            The value in SI units (a float for scalar input).
        """
        return float_or_array(np.asarray(value, dtype=float) * self.factor(kind, exponent=exponent))

    def from_si(self, value: Any, kind: str, *, exponent: float | None = None) -> float | np.ndarray:
        """Convert ``value`` from SI to this system.

        Parameters
        ----------
        value : float or array_like
            Value(s) in SI units (m, kg, s, m/s, m/s^2, N, J, kg/m^3, Pa or J/m**n).
        kind : str
            Quantity kind, see :meth:`factor`.
        exponent : float, optional
            Force-law exponent ``n``, only with ``kind="contact_coefficient"``.

        Returns
        -------
        float or numpy.ndarray
            The value in units of this system (a float for scalar input).
        """
        return float_or_array(np.asarray(value, dtype=float) / self.factor(kind, exponent=exponent))


#: The "program units" of Hong & Kim and Sen et al.: 1e-5 m, 2.36e-5 kg, 1.0102e-3 s.
PROGRAM = UnitSystem(length_m=1e-5, mass_kg=2.36e-5, time_s=1.0102e-3)

#: SI itself (m, kg, s).
SI = UnitSystem(length_m=1.0, mass_kg=1.0, time_s=1.0)


def convert(
    value: Any, kind: str, source: UnitSystem, target: UnitSystem, *, exponent: float | None = None
) -> float | np.ndarray:
    """Convert ``value`` of quantity ``kind`` from unit system ``source`` to ``target``.

    Parameters
    ----------
    value : float or array_like
        Value(s) in units of ``source``.
    kind : str
        Quantity kind, see :meth:`UnitSystem.factor`.
    source, target : UnitSystem
        The unit systems to convert from and to.
    exponent : float, optional
        Force-law exponent ``n``, only with ``kind="contact_coefficient"``.

    Returns
    -------
    float or numpy.ndarray
        The value in units of ``target``.
    """
    ratio = source.factor(kind, exponent=exponent) / target.factor(kind, exponent=exponent)
    return float_or_array(np.asarray(value, dtype=float) * ratio)
