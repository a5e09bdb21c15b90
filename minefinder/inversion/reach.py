"""Every depth a record can show: echo arrivals, amplitudes and scan templates from the first calibrated depth
down to the deepest grain whose echo arrives within the record, below the calibration table's depths too.

A table is calibrated on one chain (the shipped ones: 1000 grains, depths 20–950); a record's chain may be of
any length (tens of thousands of grains), and the search must reach the bottom the record implies, not the
table's last depth. :class:`DepthReach` is the table where it is calibrated and, below its deepest depth
``d_c``, extends it by the chain's physics:

* **arrival** ``T(d) = τ(d) + δ(d)``: ``τ`` is the linear two-way time of flight of the chain's own static
  equilibrium (:func:`~minefinder.physics.equilibrium.chain_travel_time`, exact at every depth: the load on a
  contact depends only on the grains above it), ``δ`` the small nonlinear lead of the echo's leading peak over
  it (0.04–0.07 time units on the shipped tables, changing by less than 0.002 per e-fold of depth at their
  deepest depths), continued linearly in ``ln d`` from the table's last two depths;
* **amplitude** ``A(d) = A(d_c)·(d/d_c)^γ``: the amplitude law, with ``γ`` the log-log slope over the table's
  last two depths;
* **template**: the waveform of the deepest calibrated depth (its width changes little with depth: the
  full width at half maximum of simulated echoes is 0.09–0.14 time units from 950 to 3000 grains, and their
  correlation with the 950-grain template 0.6–0.9).

Why the physics and not the simulator: these only steer the search (the matched filter, its trials and the
first guess of a fit); every depth and mass reported, with its interval, comes from the simulator-in-the-loop
fit (:mod:`.simfit`), whose model is exact at any depth, so nothing extrapolated enters an estimate. Simulated
templates would cost one whole-record run per mass (about 2 s at N = 5000); the deepest calibrated template
costs nothing and loses at most ~40 % of an echo's matched-filter statistic below the table, which only raises
the detection floor there: the false-alarm rate is set by the scan's trials, counted over the whole record
(:meth:`~.detection.TemplateBank.trials`), whatever the templates.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..physics.equilibrium import chain_travel_time
from .detection import TemplateBank, bank_entry

#: Grains of the longest chain whose travel time is tabulated at first (more are added while a record needs them).
FIRST_GRAINS = 4000
#: Time (time units) beyond a record's end that the tabulated round trip must reach.
REACH_MARGIN = 2.0
#: Half-width (grains) of the depths a first guess below the table is sought in around its arrival's depth.
GUESS_SPAN = 60.0
#: Depths and mass ratios of a first guess's grid.
GUESS_DEPTHS, GUESS_MASSES = 1200, 41
#: Chain lengths never go beyond this (a record that long is refused elsewhere by its memory budget).
MAX_GRAINS = 2_000_000


def round_trip_table(chain, t_end: float) -> np.ndarray:
    """Linear two-way time of flight from grain 1 to each grain of a uniform chain of ``chain``'s grains, long
    enough that the last grain's exceeds ``t_end`` + :data:`REACH_MARGIN` (shape (G,), grain 1 first)."""
    grains = FIRST_GRAINS
    while True:
        tt = 2.0 * chain_travel_time(np.full(grains, chain.mass), chain.contact_coefficient, chain.exponent,
                                     chain.gravity, chain.top_load)
        if tt[-1] > t_end + REACH_MARGIN or grains >= MAX_GRAINS:
            return tt
        grains = min(2 * grains, MAX_GRAINS)


class DepthReach:
    """The table's echo model extended below its deepest depth (see the module docstring).

    Parameters
    ----------
    model : minefinder.tables.model.TableModel
        The calibration table's interpolants (its base scene's chain gives the travel time).
    t_end : float
        The record's last sample time (time units): the reach covers every depth whose echo arrives by then.
    """

    def __init__(self, model, t_end: float):
        self.model = model
        self.t_end = float(t_end)
        self._tt = round_trip_table(model.table.base_scene.chain, self.t_end)
        self._grid = np.arange(1, self._tt.size + 1, dtype=float)
        self.calibrated = float(model.depth[-1])
        self._prev = float(model.depth[-2]) if model.depth.size > 1 else self.calibrated

    @property
    def grains(self) -> int:
        """Grains of the tabulated chain: its wall's echo arrives after the record ends."""
        return int(self._tt.size)

    def round_trip(self, depth):
        """Linear round trip (time units) to 1-based ``depth`` (any shape, fractional allowed)."""
        return np.interp(depth, self._grid, self._tt)

    def round_trip_per_grain(self, depth) -> float:
        """Slope of :meth:`round_trip` at ``depth`` (time units per grain)."""
        return float(np.interp(depth, self._grid[1:], np.diff(self._tt)))

    def features(self, vi, depth, mass):
        """Leading-peak time and signed velocity of an object's echo at any depth (broadcast shapes, like
        :meth:`~minefinder.tables.model.TableModel.features`; the table's own inside its depths)."""
        depth, mass = np.broadcast_arrays(np.asarray(depth, dtype=float), np.asarray(mass, dtype=float))
        m = self.model
        inside = np.clip(depth, m.depth[0], self.calibrated)
        T, A = m.features(vi, inside, mass)
        below = depth > self.calibrated
        if not np.any(below) or self._prev >= self.calibrated:
            return T, A
        Tc, Ac = m.features(vi, np.full(depth.shape, self.calibrated), mass)
        Tp, Ap = m.features(vi, np.full(depth.shape, self._prev), mass)
        step = math.log(self.calibrated / self._prev)
        lead_c = Tc - m.round_trip(self.calibrated)
        lead_slope = (lead_c - (Tp - m.round_trip(self._prev))) / step
        with np.errstate(divide="ignore", invalid="ignore"):
            gamma = np.where(Ac * Ap > 0, np.log(np.abs(Ac / np.where(Ap == 0, 1.0, Ap))) / step, 0.0)
        x = np.log(np.maximum(depth, self.calibrated) / self.calibrated)
        T_deep = self.round_trip(depth) + lead_c + lead_slope * x
        A_deep = Ac * np.exp(gamma * x)
        return np.where(below, T_deep, T), np.where(below, A_deep, A)

    def depth_at(self, vi, T, mass=1.0) -> float:
        """The depth whose echo (mass ratio ``mass``) peaks at ``T`` (grains; clipped to the reach)."""
        d = self.depths(vi)
        Td, _ = self.features(vi, d, np.full_like(d, mass))
        return float(np.interp(T, Td, d))

    def depths(self, vi, points: int = 2000) -> np.ndarray:
        """A grid from the table's first depth to the deepest grain whose echo can arrive within the record."""
        return np.linspace(self.model.depth[0], self.deepest(vi), points)

    def deepest(self, vi) -> float:
        """The deepest grain (float) whose echo's leading peak arrives by the record's end (at least the table's
        deepest depth)."""
        lead = float(np.max(self.features(vi, self.calibrated, np.array([0.5, 2.0]))[0])) - float(
            self.round_trip(self.calibrated))
        return max(self.calibrated, float(np.interp(self.t_end - lead, self._tt, self._grid)))

    def guess(self, vi, T, A):
        """(depth, mass ratio) whose single-object features best match arrival ``T`` and peak ``A`` over the
        whole reach (the table's inside it)."""
        m = self.model
        d0 = self.depth_at(vi, T)
        if d0 <= self.calibrated:       # the table's own grid over its depths: the same for every echo
            d, masses, Tm, Am = table_guess_grid(m, float(vi))
        else:                           # the arrival's neighbourhood below them (the arrival pins the depth)
            lo, hi = max(m.depth[0], d0 - GUESS_SPAN), min(self.deepest(vi), d0 + GUESS_SPAN)
            d = np.linspace(min(lo, hi), hi, GUESS_DEPTHS)
            masses = np.exp(np.linspace(m.log_m[0], m.log_m[-1], GUESS_MASSES))
            Tm, Am = self.features(vi, d[:, None], masses[None, :])
        cost = ((T - Tm) / 0.01) ** 2 + ((A - Am) / (0.1 * abs(A) + 1e-30)) ** 2
        i, j = np.unravel_index(np.argmin(cost), cost.shape)
        return float(d[i]), float(masses[j])

    def object_bank(self, vi, dt, t_hi, masses=(0.5, 2.0)) -> TemplateBank:
        """The table's light and heavy templates (:meth:`~.detection.TemplateBank.objects`) and, for arrivals
        beyond the table's deepest depth up to ``t_hi``, that depth's template of each mass."""
        bank = TemplateBank.objects(self.model, vi, dt, masses)
        m = self.model
        iv = int(np.argmin(np.abs(m.log_vi - math.log(vi))))
        length = m.template.shape[-1] * m.template_dt
        jd = m.depth.size - 1
        deep = []
        for mass in masses:
            jm = int(np.argmin(np.abs(m.log_m - math.log(mass))))
            T = m.peak_time[iv, :, jm]
            lo = T[jd] + 0.5 * (T[jd] - T[jd - 1]) if jd > 0 else T[jd]
            if t_hi <= lo:
                continue
            k0 = int(math.floor((m.onset_time[iv, jd, jm] - m.template_pre - T[jd]) / dt))
            tk = (k0 + np.arange(int(length / dt) + 2)) * dt
            s = m.template_at(iv, jd, jm, tk + T[jd])
            deep.append(bank_entry(k0, s, lo, t_hi, dt, ("object", jd, jm)))
        return TemplateBank(dt, bank.entries + deep)


@functools.lru_cache(maxsize=4)
def table_guess_grid(model, vi):
    """Depths (:data:`GUESS_DEPTHS`), mass ratios (:data:`GUESS_MASSES`) and the table's features on their
    grid over its depths, shape (depths, masses), for impulse ``vi``: computed once per (table model, vᵢ), which
    every first guess of a record's echoes shares (read-only arrays)."""
    d = np.linspace(model.depth[0], model.depth[-1], GUESS_DEPTHS)
    m = np.exp(np.linspace(model.log_m[0], model.log_m[-1], GUESS_MASSES))
    Tm, Am = model.features(vi, d[:, None], m[None, :])
    for a in (d, m, Tm, Am):
        a.setflags(write=False)
    return d, m, Tm, Am
