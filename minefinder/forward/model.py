"""The chain of a scene in the kernel's layout: every per-grain array and the frequencies derived from them.

:class:`ChainModel` is built once per scene (:meth:`ChainModel.from_scene`) and owns everything the solver,
the simulation and the energy need, so none of them goes back to the scene to recompute an array.
Grains are 0-based here (grain 0 on top); contact ``k`` lies below grain ``k``. Program units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics import equilibrium as eq
from ..scene.schema import Scene
from ..physics.scales import characteristic_scales
from ._codes import EXPONENT_MODES, MODE_GENERAL
from .striker import StrikerModel

#: Where the impulse's peak force over the static load on the top contact exceeds this ratio, the impulse
#: opens contacts at the top. The measured threshold lies between 12.3 (no contact opened) and 22.8 (the
#: top contact opened).
OPENING_FORCE_RATIO = 15.0


def static_forces(d0: np.ndarray, c: np.ndarray, mode: int, p: float) -> np.ndarray:
    """Contact forces ``c·d0**p`` at the static overlaps, by the kernel's own floating-point operations.

    Parameters
    ----------
    d0, c : ndarray, shape (N,)
        Static overlaps and force coefficients.
    mode, p : int, float
        The kernel's exponent mode (:data:`~minefinder.forward._codes.EXPONENT_MODES`) and exponent.

    Returns
    -------
    ndarray, shape (N,)
        Bit for bit what :mod:`~minefinder.forward._kernels` computes at zero displacement (every operation
        is a correctly rounded IEEE one, in the kernel's order; the general power goes through the C
        library's ``pow`` like the kernel's), so a grain at rest feels exactly zero force. NumPy, not numba:
        building a model loads no kernel.
    """
    d = np.maximum(np.asarray(d0, dtype=float) + 0.0, 0.0)
    if mode == 0:
        x = d * np.sqrt(d)
    elif mode == 1:
        x = d * d
    elif mode == 2:
        x = d * d * np.sqrt(d)
    elif mode == 3:
        x = d * d * d
    elif mode == 4:
        x = d
    else:
        x = np.array([math.pow(e, p) for e in d.tolist()])
    return np.asarray(c, dtype=float) * x - 0.0


@dataclass(frozen=True, eq=False)
class ChainModel:
    """A scene's chain as plain arrays (0-based grains, program units).

    Attributes
    ----------
    masses : ndarray, shape (N,)
        Grain masses.
    contact_coefficients : ndarray, shape (N,)
        ``a`` of each contact (``V = a·δ**n``); the last is the wall's.
    force_coefficient : ndarray, shape (N,)
        ``c = n·a`` of the force law ``F = c·δ**p``; 0 for a free bottom's last contact.
    loads : ndarray, shape (N,)
        Static force carried by each contact.
    overlaps : ndarray, shape (N,)
        Static overlaps ``δ0`` (0 for a free bottom's last contact).
    static_force : ndarray, shape (N,)
        ``F(δ0)`` by the kernel's own expression, so a grain at rest feels exactly zero force.
    stiffness : ndarray, shape (N,)
        Linear contact stiffness at the static load.
    exponent, p : float
        ``n`` of the potential and ``p = n - 1`` of the force.
    mode : int
        The kernel's exponent mode (:data:`~minefinder.forward._codes.EXPONENT_MODES`).
    bottom : {"wall", "free"}
        What lies under the last grain.
    impulse_velocity : float
        Initial downward speed of grain 0 (the kick's; 0 with a striker).
    grain_mass : float
        The chain's reference grain mass (impurities aside); bounds the impulse's dynamic force.
    time_scale : float
        Characteristic time ``τ = √(L/g)`` of the chain (:func:`minefinder.physics.units.characteristic_scales`;
        without gravity, ``g`` is the top load per grain mass).
    striker : StrikerModel or None
        The striker above grain 0 (None: the source is the kick). The arrays above are the chain's alone; the
        kernel's column with the striker is :func:`minefinder.forward.striker.kernel_arrays`.
    """

    masses: np.ndarray
    contact_coefficients: np.ndarray
    force_coefficient: np.ndarray
    loads: np.ndarray
    overlaps: np.ndarray
    static_force: np.ndarray
    stiffness: np.ndarray
    exponent: float
    p: float
    mode: int
    bottom: str
    impulse_velocity: float
    grain_mass: float
    time_scale: float
    striker: StrikerModel | None = None

    @classmethod
    def from_scene(cls, scene: Scene) -> "ChainModel":
        """The model of ``scene``'s chain, impurities and impulse (NumPy only: loads no kernel)."""
        ch = scene.chain
        n = ch.exponent
        p = n - 1.0
        masses = scene.masses()
        a = scene.contact_coefficients()
        coef = n * a
        loads = eq.contact_loads(masses, ch.gravity, ch.top_load)
        overlaps = eq.static_overlaps(loads, coef, p)
        stiffness = eq.contact_stiffness(loads, coef, p)
        if ch.bottom == "free":
            coef[-1] = 0.0
            overlaps[-1] = 0.0
        mode = EXPONENT_MODES.get(p, MODE_GENERAL)
        static_force = static_forces(overlaps, coef, mode, p)
        # The load one grain's weight (or, without gravity, the top load) puts on a contact sets the scales.
        g = ch.gravity if ch.gravity > 0 else ch.top_load / ch.mass
        tau = characteristic_scales(ch.mass, ch.contact_coefficient, n, g).time if g > 0 else math.nan
        striker = StrikerModel.from_scene(scene)
        return cls(masses=masses, contact_coefficients=a, force_coefficient=coef, loads=loads, overlaps=overlaps,
                   static_force=static_force, stiffness=stiffness, exponent=n, p=p, mode=mode, bottom=ch.bottom,
                   impulse_velocity=0.0 if striker else scene.impulse.velocity, grain_mass=ch.mass, time_scale=tau,
                   striker=striker)

    @property
    def grains(self) -> int:
        """Number of grains N."""
        return int(self.masses.size)

    def dynamic_stiffness(self) -> np.ndarray:
        """Contact stiffness with the impulse's peak force added to every static load, shape (N,), read-only.

        An upper bound on the stiffness any contact reaches while the pulse passes (the force bound takes
        the stiffest contact and the reference grain mass; a striker's, :meth:`StrikerModel.peak_force` on the
        stiffest contact). Computed once per model: the step rule, the run's budget and the light cone all ask
        for it.
        """
        cached = self.__dict__.get("_dynamic_stiffness")
        if cached is None:
            a = self.contact_coefficients
            if self.striker is None:
                f_imp = eq.impulse_force(self.impulse_velocity, self.grain_mass, float(a.max()), self.exponent)
            else:
                f_imp = self.striker.peak_force(self.exponent, max(float(a.max()), self.striker.contact_coefficient))
            cached = eq.contact_stiffness(self.loads + f_imp, self.exponent * a, self.p)
            cached.setflags(write=False)
            self.__dict__["_dynamic_stiffness"] = cached     # the dataclass is frozen: no __setattr__
        return cached

    def dynamic_overlap(self) -> float:
        """The largest overlap any closed contact reaches under its static load plus the impulse's peak force
        (length): an upper bound, as for :meth:`dynamic_stiffness`."""
        a = self.contact_coefficients
        f_imp = eq.impulse_force(self.impulse_velocity, self.grain_mass, float(a.max()), self.exponent)
        closed = self.force_coefficient > 0
        return float(eq.static_overlaps(self.loads[closed] + f_imp, self.force_coefficient[closed], self.p).max())

    def max_frequency(self) -> float:
        """Bound on the highest angular frequency, at the :meth:`dynamic_stiffness` (time⁻¹); with a striker, of
        the striker's contact too."""
        cached = self.__dict__.get("_max_frequency")
        if cached is None:
            cached = eq.max_frequency(self.dynamic_stiffness(), self.masses, bottom_wall=self.bottom == "wall")
            if self.striker is not None:
                cached = max(cached, self.striker.max_frequency(self.exponent, float(self.masses[0]),
                                                                float(self.dynamic_stiffness()[0])))
            self.__dict__["_max_frequency"] = cached
        return cached

    def source_force(self) -> float:
        """Peak dynamic force of the source on the top contact: the kick's energy in that contact, or
        :meth:`StrikerModel.peak_force` (force units)."""
        if self.striker is not None:
            return self.striker.peak_force(self.exponent)
        return eq.impulse_force(self.impulse_velocity, float(self.masses[0]), float(self.contact_coefficients[0]),
                                self.exponent)

    def contacts_open(self) -> bool:
        """Whether the impulse opens the top contacts (its peak force over the top static load above
        :data:`OPENING_FORCE_RATIO`, or no static load at all); always with a striker, whose contact starts at
        zero overlap, where the force law is least smooth."""
        static = float(self.loads[0])
        return self.striker is not None or static <= 0 or self.source_force() / static > OPENING_FORCE_RATIO

    def impulse_frequency(self) -> float:
        """Angular frequency of the top contact under its static load plus the impulse's peak force (time⁻¹); with a
        striker, the largest of that (at the striker's peak force) and the striker's collision frequency."""
        if self.striker is not None:
            a0 = float(self.contact_coefficients[0])
            f = float(self.loads[0]) + self.source_force()
            k = float(eq.contact_stiffness(np.array([f]), self.exponent * a0, self.p)[0])
            inv_m = 1.0 / self.masses[0] + (1.0 / self.masses[1] if self.grains > 1 else 0.0)
            return max(math.sqrt(k * inv_m), self.striker.collision_frequency(self.exponent, float(self.masses[0])))
        a0 = float(self.contact_coefficients[0])
        f = float(self.loads[0]) + eq.impulse_force(self.impulse_velocity, float(self.masses[0]), a0, self.exponent)
        k = float(eq.contact_stiffness(np.array([f]), self.exponent * a0, self.p)[0])
        inv_m = 1.0 / self.masses[0] + (1.0 / self.masses[1] if self.grains > 1 else 0.0)
        return math.sqrt(k * inv_m)

    def travel_time(self) -> np.ndarray:
        """Linear time of flight from grain 0 to each grain at the static load, shape (N,)."""
        return eq.travel_time(self.stiffness, self.masses)

    def round_trip_time(self) -> float:
        """Linear time of flight from grain 0 to the last grain and back."""
        return 2.0 * float(self.travel_time()[-1])

    def energy(self, u: np.ndarray, v: np.ndarray) -> float:
        """Kinetic + contact + gravitational (+ top-load) energy relative to the static state.

        Parameters
        ----------
        u, v : ndarray, shape (N,) or longer
            Displacements from equilibrium and velocities of the grains (extra entries, e.g. the wall's, are
            ignored).

        Notes
        -----
        The potential terms are summed per contact as ``V(δ0+e) - V(δ0) - F0·e`` (the linear terms are the
        work of gravity and top load, by the static balance), evaluated with a series for small strains so
        the energy of a 1e-8 impulse is not lost to cancellation.
        """
        n = self.exponent
        a = self.contact_coefficients
        u = np.asarray(u, dtype=float)[: self.grains]
        below = np.concatenate((u[1:], [0.0]))
        e = below - u                       # overlap change of each contact
        d0 = self.overlaps
        active = self.force_coefficient > 0
        pot = np.zeros_like(e)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(d0 > 0, e / np.where(d0 > 0, d0, 1.0), 0.0)
        small = (np.abs(x) < 1e-2) & (d0 > 0) & active
        # Σ_{m>=2} C(n, m) x^m, C(n, m) = n (n-1) ... (n-m+1) / m!
        coef = n * (n - 1.0) / 2.0
        series = np.zeros_like(x)
        xm = x * x
        for m in range(2, 10):
            series += coef * xm
            coef *= (n - m) / (m + 1.0)
            xm = xm * x
        pot[small] = a[small] * d0[small] ** n * series[small]
        big = ~small & active
        d = np.maximum(d0[big] + e[big], 0.0)
        pot[big] = a[big] * (d**n - d0[big] ** n) - self.static_force[big] * e[big]
        kin = 0.5 * self.masses * np.asarray(v, dtype=float)[: self.grains] ** 2
        return float(kin.sum() + pot.sum())
