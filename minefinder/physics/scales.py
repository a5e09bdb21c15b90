"""The characteristic scales of a gravitationally loaded power-law chain, and dimensionless quantities.

:func:`characteristic_scales` gives the natural scales of a uniform chain of grains of mass ``m`` under
gravity ``g`` whose neighbours interact through the potential ``V(delta) = a delta**n``, i.e. the repulsive
force ``F(delta) = n a delta**(n-1)`` for an overlap ``delta > 0`` (Hertz: ``n = 5/2``).  The public
import path :mod:`minefinder.physics.units` re-exports every name defined here.

Scaling of the chain dynamics
-----------------------------
With the overlap scale ``L``, time scale ``tau``, velocity scale ``V`` and force scale ``F``::

    L   = (m g / (n a)) ** (1 / (n - 1))     # overlap at which one contact carries one grain weight
    tau = sqrt(L / g)
    V   = sqrt(g L)      (= L / tau)
    F   = m g

the equation of motion of grain ``i`` (mass ``m_i``, displacement ``z_i``)::

    m_i z_i'' = n a [delta_{i-1,i}**(n-1) - delta_{i,i+1}**(n-1)] - m_i g

becomes, with ``z = L zeta``, ``t = tau s``, ``mu_i = m_i / m``::

    mu_i zeta_i'' = [d_{i-1,i}**(n-1) - d_{i,i+1}**(n-1)] - mu_i,     d = delta / L,

*exactly* (no approximation), because ``n a L**(n-1) = m g`` and ``L / tau**2 = g``.  The static
overlaps follow from ``d0_{i,i+1}**(n-1) = sum_{j<=i} mu_j``.  Hence the dimensionless dynamics of
a chain depend only on

* the exponent ``n``,
* the mass ratios ``mu_i = m_i / m``,
* the number of grains ``N`` (and which contacts exist: free top, wall at the bottom),
* the dimensionless initial impulse ``v_i / V``.

The grain diameter does not appear: only *overlaps* (relative displacements of neighbouring
centres) enter the forces, and the diameter drops out of the dynamics once ``a`` is given (it does
enter ``a`` itself, through the effective radius, see :mod:`minefinder.physics.materials`).  The diameter is
needed only to turn a position in the chain (grain index, or a time of flight) into a depth in
metres: the centre of grain ``k`` (0 = top) sits at depth ``k d - sum(overlaps above it)``, i.e.
``k d`` to within a relative ``delta/d`` that is ~1e-5 or smaller for realistic loads.

Examples
--------
>>> from minefinder.physics.scales import characteristic_scales
>>> sc = characteristic_scales(mass=1.0, contact_coefficient=5657.0, exponent=2.5, gravity=1.0)
>>> round(sc.to_dimensionless(0.1, "velocity"), 3)        # the paper's impulse v_i = 0.1
2.418
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..base.validate import positive
from ..base.errors import SceneError

__all__ = ["DIMENSIONLESS_KINDS", "Scales", "characteristic_scales", "from_dimensionless", "to_dimensionless"]


def float_or_array(value: Any) -> float | np.ndarray:
    """``value`` as a float when it is a scalar (0-d), else as a float ndarray."""
    arr = np.asarray(value, dtype=float)
    return float(arr) if arr.ndim == 0 else arr


def check_exponent(exponent: Any, where: str) -> float:
    """``exponent`` as a float after checking that it is a finite number > 1 (a contact exponent).

    Raises
    ------
    SceneError
        Naming ``where`` when it is not.
    """
    try:
        n = float(exponent)
    except (TypeError, ValueError):
        raise SceneError(f"{where}: exponent must be a number > 1, got {exponent!r}") from None
    if not math.isfinite(n) or n <= 1.0:
        raise SceneError(f"{where}: exponent must be a finite number > 1, got {exponent!r}")
    return n


#: Quantity kinds accepted by :func:`to_dimensionless` / :func:`from_dimensionless`.
DIMENSIONLESS_KINDS: tuple[str, ...] = (
    "length",
    "time",
    "velocity",
    "acceleration",
    "force",
    "energy",
    "mass",
)


@dataclass(frozen=True)
class Scales:
    """Characteristic scales of a uniform power-law chain under gravity.

    All values are in the (consistent) unit system of the inputs of :func:`characteristic_scales`.

    Attributes
    ----------
    exponent : float
        Exponent ``n`` of the potential ``a delta**n`` (force ``n a delta**(n-1)``).
    mass : float
        Reference grain mass ``m`` [mass].
    contact_coefficient : float
        Contact coefficient ``a`` [energy / length**n].
    gravity : float
        Gravitational acceleration ``g`` [length / time**2].
    length : float
        Overlap scale ``L = (m g / (n a))**(1/(n-1))`` [length]: the overlap at which one contact
        carries the weight of one grain.
    time : float
        Time scale ``tau = sqrt(L / g)`` [time].
    velocity : float
        Velocity scale ``V = sqrt(g L)`` [length / time].
    force : float
        Force scale ``F = m g`` [force].
    energy : float
        Energy scale ``m g L`` [energy].
    """

    exponent: float
    mass: float
    contact_coefficient: float
    gravity: float
    length: float
    time: float
    velocity: float
    force: float
    energy: float

    def scale(self, kind: str) -> float:
        """The scale of quantity ``kind`` (one of :data:`DIMENSIONLESS_KINDS`), in input units.

        ``"acceleration"`` scales with ``g`` and ``"mass"`` with ``m``.

        Raises
        ------
        SceneError
            For an unknown kind.
        """
        table = {
            "length": self.length,
            "time": self.time,
            "velocity": self.velocity,
            "acceleration": self.gravity,
            "force": self.force,
            "energy": self.energy,
            "mass": self.mass,
        }
        try:
            return table[kind]
        except (KeyError, TypeError):
            raise SceneError(
                f"unknown dimensionless kind {kind!r}; valid kinds: {', '.join(DIMENSIONLESS_KINDS)}"
            ) from None

    def to_dimensionless(self, value: Any, kind: str) -> float | np.ndarray:
        """Divide ``value`` (in input units) by the scale of ``kind``; see :func:`to_dimensionless`."""
        return float_or_array(np.asarray(value, dtype=float) / self.scale(kind))

    def from_dimensionless(self, value: Any, kind: str) -> float | np.ndarray:
        """Multiply dimensionless ``value`` by the scale of ``kind``; see :func:`from_dimensionless`."""
        return float_or_array(np.asarray(value, dtype=float) * self.scale(kind))


def _positive(value: Any, name: str) -> float:
    return positive(value, name, error=SceneError)


def characteristic_scales(
    mass: float, contact_coefficient: float, exponent: float, gravity: float
) -> Scales:
    """Characteristic scales of a chain with force law ``F = n a delta**(n-1)`` under gravity.

    Inputs may be in any consistent unit system (SI, :data:`PROGRAM`, ...); the scales come out in
    the same system.

    Parameters
    ----------
    mass : float
        Reference grain mass ``m`` (> 0) [mass].  Other grains enter the dimensionless dynamics only
        through their mass ratio to it.
    contact_coefficient : float
        Contact coefficient ``a`` (> 0) of the potential ``V = a delta**n`` [energy / length**n,
        e.g. J/m^(5/2) for Hertz in SI].
    exponent : float
        The exponent ``n`` (> 1) of the potential; 5/2 for Hertz.
    gravity : float
        Gravitational acceleration ``g`` (> 0) [length / time**2].  It is not assumed to be 1.

    Returns
    -------
    Scales
        ``L = (m g / (n a))**(1/(n-1))``, ``tau = sqrt(L/g)``, ``V = sqrt(g L)``, ``F = m g`` and
        the energy ``m g L``.

    Raises
    ------
    SceneError
        If an input is not finite and positive or ``n <= 1``.

    Notes
    -----
    In these scales the equation of motion is exactly
    ``mu_i zeta_i'' = d_{i-1,i}**(n-1) - d_{i,i+1}**(n-1) - mu_i`` (see the module docstring), so
    chains with equal ``n``, mass ratios, ``N`` and ``v_i / V`` have identical dimensionless
    trajectories whatever ``m``, ``a``, ``g`` and the grain diameter are.

    Examples
    --------
    >>> sc = characteristic_scales(1.0, 5657.0, 2.5, 1.0)   # the paper, in program units
    >>> round(sc.length, 6), round(sc.time, 5), round(sc.velocity, 5)
    (0.00171, 0.04135, 0.04135)
    """
    m = _positive(mass, "mass")
    a = _positive(contact_coefficient, "contact_coefficient")
    g = _positive(gravity, "gravity")
    n = check_exponent(exponent, "characteristic_scales")
    length = (m * g / (n * a)) ** (1.0 / (n - 1.0))
    return Scales(
        exponent=n,
        mass=m,
        contact_coefficient=a,
        gravity=g,
        length=length,
        time=math.sqrt(length / g),
        velocity=math.sqrt(g * length),
        force=m * g,
        energy=m * g * length,
    )


def to_dimensionless(value: Any, kind: str, scales: Scales) -> float | np.ndarray:
    """Express ``value`` in units of the characteristic scales.

    Parameters
    ----------
    value : float or array_like
        Value(s) in the unit system ``scales`` was computed in.
    kind : str
        One of :data:`DIMENSIONLESS_KINDS`: ``"length"`` (overlaps and displacements, / L),
        ``"time"`` (/ tau), ``"velocity"`` (/ V), ``"acceleration"`` (/ g), ``"force"`` (/ m g),
        ``"energy"`` (/ m g L) or ``"mass"`` (/ m).
    scales : Scales
        From :func:`characteristic_scales`.

    Returns
    -------
    float or numpy.ndarray
        The dimensionless value(s).

    Notes
    -----
    A *depth* is not a dynamical length: it is counted in grains and needs the grain diameter to
    become metres (``depth_m ~ grain_index * diameter_m``); do not scale it by ``L``.
    """
    return scales.to_dimensionless(value, kind)


def from_dimensionless(value: Any, kind: str, scales: Scales) -> float | np.ndarray:
    """Inverse of :func:`to_dimensionless`: multiply by the scale of ``kind``.

    Parameters
    ----------
    value : float or array_like
        Dimensionless value(s).
    kind : str
        One of :data:`DIMENSIONLESS_KINDS`.
    scales : Scales
        From :func:`characteristic_scales`.

    Returns
    -------
    float or numpy.ndarray
        The value(s) in the unit system ``scales`` was computed in.
    """
    return scales.from_dimensionless(value, kind)
