"""A striker on top of the chain, in the kernel's own terms: two extra bodies above grain 1.

The kernel (:mod:`minefinder.forward._kernels`) integrates a column of bodies joined by contacts of one law.
A striker scene runs it unchanged on a column of ``N + 2`` bodies (0-based kernel indices):

* **0, the anchor** — a body of infinite mass (inverse mass 0, so it never moves) joined to the striker by a
  contact of zero force coefficient and static force ``-m_s·g``. The kernel's force change on that contact is
  then exactly ``+m_s·g`` at every position, so the anchor pushes the striker down with its weight and
  nothing else. This is how the striker's weight is applied: the kernel carries gravity only in the chain's
  static forces, and a striker that touches grain 1 with zero overlap carries no static load. Giving every
  chain contact's static force the weight instead would leave a round-off residue on grains at rest (and undo
  the exact active window); leaving the weight out would be wrong on the scale of the chain's own
  precompression: over a contact time T the weight's impulse ``m_s·g·T`` is of the order of the striker's
  momentum ``m_s·v`` whenever ``g·T ~ v``, as on the paper's chain.
* **1, the striker** — mass ``m_s``, starting at the equilibrium position of grain 1's top (zero overlap)
  with velocity ``-striker_speed``; its contact with grain 1 has the chain's exponent and the chain's contact
  coefficient (or ``striker_contact_coefficient``), zero static overlap and zero static force, and the
  chain's dashpot when the chain has one.
* **2 .. N+1, the chain** — grain ``g`` (1-based) is kernel body ``g + 1``; the chain starts at rest in its
  static equilibrium, which the striker does not load (it arrives at t = 0).

Program units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics import equilibrium as eq

#: Kernel bodies above grain 1 in a striker scene (the anchor and the striker): grain ``g`` is body ``g - 1 + 2``.
STRIKER_BODIES = 2


@dataclass(frozen=True)
class StrikerModel:
    """A striker's numbers (program units).

    Attributes
    ----------
    mass, speed : float
        Its mass and initial downward speed.
    contact_coefficient : float
        ``a`` of its contact with grain 1 (``V = a·δ**n``, the chain's ``n``).
    weight : float
        ``mass·gravity`` (force), applied through the anchor.
    """

    mass: float
    speed: float
    contact_coefficient: float
    weight: float

    @classmethod
    def from_scene(cls, scene) -> "StrikerModel | None":
        """The striker of ``scene``, or None when its source is the kick."""
        imp = scene.impulse
        if not imp.has_striker:
            return None
        a = imp.striker_contact_coefficient
        return cls(mass=float(imp.striker_mass), speed=float(imp.striker_speed),
                   contact_coefficient=float(scene.chain.contact_coefficient if a is None else a),
                   weight=float(imp.striker_mass) * float(scene.chain.gravity))

    def peak_force(self, exponent: float, contact_coefficient: float | None = None) -> float:
        """Bound on the force the striker puts on a contact: its kinetic energy stored in one contact (of
        ``contact_coefficient``, default its own) plus twice its weight (a suddenly applied load's overshoot)."""
        a = self.contact_coefficient if contact_coefficient is None else contact_coefficient
        return eq.impulse_force(self.speed, self.mass, a, exponent) + 2.0 * self.weight

    def top_stiffness(self, exponent: float) -> float:
        """Stiffness of the striker's contact at :meth:`peak_force`."""
        c = exponent * self.contact_coefficient
        return float(eq.contact_stiffness(np.array([self.peak_force(exponent)]), c, exponent - 1.0)[0])

    def max_frequency(self, exponent: float, grain_mass: float, top_contact_stiffness: float) -> float:
        """Gershgorin bound on the frequencies the striker's contact adds: its own row and grain 1's (time⁻¹)."""
        k = self.top_stiffness(exponent)
        return float(np.sqrt(max(2.0 * k / self.mass, 2.0 * (k + top_contact_stiffness) / grain_mass)))

    def collision_frequency(self, exponent: float, grain_mass: float) -> float:
        """Angular frequency of the striker against grain 1 at :meth:`peak_force` (time⁻¹)."""
        return float(np.sqrt(self.top_stiffness(exponent) * (1.0 / self.mass + 1.0 / grain_mass)))

    def energy(self, u: float, v: float, u_grain1: float, exponent: float) -> float:
        """Kinetic, contact and gravitational energy of the striker (zero at rest at its start).

        ``u`` and ``v`` are the striker's displacement (positive upward) and velocity, ``u_grain1`` grain 1's
        displacement from equilibrium; the contact's overlap is ``u_grain1 - u``.
        """
        overlap = max(u_grain1 - u, 0.0)
        return 0.5 * self.mass * v * v + self.contact_coefficient * overlap**exponent + self.weight * u


def kernel_arrays(model) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Inverse masses, static overlaps, force coefficients and static forces of the kernel's column,
    shape (N + 2,) each (see the module docstring): the anchor and the striker, then ``model``'s chain."""
    s = model.striker
    invm = np.concatenate(([0.0, 1.0 / s.mass], 1.0 / model.masses))
    d0 = np.concatenate(([0.0, 0.0], model.overlaps))
    c = np.concatenate(([0.0, model.exponent * s.contact_coefficient], model.force_coefficient))
    f0 = np.concatenate(([-s.weight, 0.0], model.static_force))
    return invm, d0, c, f0
