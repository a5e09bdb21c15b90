"""Static equilibrium, stiffness, sound speed and time of flight of a compacted chain.

All quantities in program units. Grains are 0-based here (grain 0 on top); contact ``k`` lies below grain
``k``. The force law is ``F(δ) = c·δ**p`` with ``c = n·a`` and ``p = n - 1``.
"""

from __future__ import annotations

import numpy as np


def contact_loads(masses, gravity, top_load=0.0):
    """Static force carried by each contact.

    The contact below grain k carries the weight of grains 0..k plus the top load (discrete balance).

    Parameters
    ----------
    masses : ndarray, shape (N,)
    gravity, top_load : float

    Returns
    -------
    ndarray, shape (N,)
        Load on contact k (force units).
    """
    return top_load + gravity * np.cumsum(np.asarray(masses, dtype=float))


def static_overlaps(loads, force_coefficient, p):
    """Overlaps ``δ0 = (F/c)**(1/p)`` that carry ``loads`` (shape (N,)); zero load gives zero overlap."""
    loads = np.asarray(loads, dtype=float)
    return (np.maximum(loads, 0.0) / force_coefficient) ** (1.0 / p)


def contact_stiffness(loads, force_coefficient, p):
    """Linearised stiffness ``dF/dδ = p·c**(1/p)·F**((p-1)/p)`` of contacts under ``loads`` (shape (N,))."""
    loads = np.maximum(np.asarray(loads, dtype=float), 0.0)
    return p * force_coefficient ** (1.0 / p) * loads ** ((p - 1.0) / p)


def impulse_force(velocity, mass, contact_coefficient, exponent):
    """Peak dynamic force of an impulse: all its kinetic energy stored in one contact, ``a·δ**n = m·v²/2``.

    An upper bound used for step-size and causality estimates (force units).
    """
    n = exponent
    delta = (0.5 * mass * velocity**2 / contact_coefficient) ** (1.0 / n)
    return n * contact_coefficient * delta ** (n - 1.0)


def max_frequency(stiffness, masses, bottom_wall=True):
    """Gershgorin bound on the highest angular frequency of the linearised chain.

    Parameters
    ----------
    stiffness : ndarray, shape (N,)
        Stiffness of the contact below each grain (the last one is the wall's, ignored if not ``bottom_wall``).
    masses : ndarray, shape (N,)

    Returns
    -------
    float
        ``max_k sqrt(2·(k_{k-1} + k_k)/m_k)`` (time⁻¹); every eigenfrequency is at most this.
    """
    k = np.asarray(stiffness, dtype=float).copy()
    if not bottom_wall:
        k[-1] = 0.0
    above = np.concatenate(([0.0], k[:-1]))
    return float(np.sqrt(np.max(2.0 * (above + k) / np.asarray(masses, dtype=float))))


def travel_time(stiffness, masses, speed_factor=1.0, *, pair_mass="lighter"):
    """Cumulative time for a linear signal to travel from grain 0 to each grain.

    Parameters
    ----------
    stiffness : ndarray, shape (N,)
        Contact stiffness (contact k links grain k and k+1).
    masses : ndarray, shape (N,)
    speed_factor : float
        Multiplies every local speed; values > 1 give lower bounds on the travel time.
    pair_mass : {"lighter", "mean"}
        The mass ``m`` of the local speed across a contact: the lighter of its two grains (the faster, so the
        time stays a lower bound with impurities) or their mean (the wave's own speed, an estimate).

    Returns
    -------
    ndarray, shape (N,)
        ``t[k]``: time from grain 0 to grain k (``t[0] = 0``); ``inf`` beyond a contact with zero stiffness.
        The local speed across contact k is ``sqrt(k_k/m)`` grains per time unit.
    """
    k = np.asarray(stiffness, dtype=float)[:-1]
    m = np.asarray(masses, dtype=float)
    with np.errstate(divide="ignore"):
        if pair_mass == "lighter":
            dt = 1.0 / (speed_factor * np.sqrt(k / np.minimum(m[:-1], m[1:])))
        elif pair_mass == "mean":
            # sqrt(m/k) rather than 1/sqrt(k/m): the form the medium estimate's numbers were made with.
            dt = np.sqrt(0.5 * (m[:-1] + m[1:]) / k) / speed_factor
        else:
            raise ValueError(f"pair_mass must be 'lighter' or 'mean', not {pair_mass!r}")
    return np.concatenate(([0.0], np.cumsum(dt)))


def chain_travel_time(masses, contact_coefficients, exponent, gravity, top_load=0.0, *, pair_mass="lighter"):
    """:func:`travel_time` of a chain at its static load, from its grains and contact law.

    Parameters
    ----------
    masses : ndarray, shape (N,)
    contact_coefficients : float or ndarray, shape (N,)
        ``a`` of each contact (force law ``F = n·a·δ**(n-1)``).
    exponent : float
        The contact exponent ``n``.
    gravity, top_load : float
    pair_mass : {"lighter", "mean"}
        As for :func:`travel_time`.

    Returns
    -------
    ndarray, shape (N,)
        Time from grain 0 to each grain (time units).
    """
    m = np.asarray(masses, dtype=float)
    k = contact_stiffness(contact_loads(m, gravity, top_load), exponent * contact_coefficients, exponent - 1.0)
    return travel_time(k, m, pair_mass=pair_mass)


def depth_in_metres(depth, diameter_m, overlaps_m):
    """Distance (m) from the centre of grain 1 to the centre of 1-based grain ``depth`` at equilibrium.

    Parameters
    ----------
    depth : float
        1-based grain index; fractional values interpolate linearly.
    diameter_m : float
        Grain diameter (m).
    overlaps_m : ndarray, shape (N,)
        Static overlaps (m) of the contacts below each grain.
    """
    centres = np.concatenate(([0.0], np.cumsum(diameter_m - np.asarray(overlaps_m)[:-1])))
    return float(np.interp(depth - 1.0, np.arange(centres.size), centres))
