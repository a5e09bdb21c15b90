"""The ``[chain]`` table of a scene: the granular column's grains, contact law, damping, bottom and disorder."""

from __future__ import annotations

from dataclasses import dataclass

from ..base.errors import SceneError
from ..base.validate import number, shown
from .disorder import DISTRIBUTIONS
from .materials import check_material_name

DAMPING_LAWS = ("dashpot", "viscoelastic")   # chain.damping_law


def scene_number(section, key, value, *, minimum=None, strict_min=False, maximum=None, strict_max=False,
            integer=False):
    """A scene field's number, validated (:func:`minefinder.base.validate.number`), named ``section.key``."""
    return number(value, f"{section}.{key}", error=SceneError, minimum=minimum, strict_min=strict_min,
                  maximum=maximum, strict_max=strict_max, integer=integer)


@dataclass(frozen=True)
class Chain:
    """The granular column (program units).

    Attributes
    ----------
    grains : int
        Number of grains N (grain 1 on top).
    diameter : float
        Grain diameter (length); only converts depths to distances, the dynamics depend on overlaps.
    mass : float
        Grain mass.
    contact_coefficient : float
        ``a`` in ``V = a·δ**n``.
    exponent : float
        ``n`` (>= 2); 2.5 is Hertz.
    gravity : float
        Gravitational acceleration (>= 0).
    bottom : str
        ``"wall"`` (rigid wall under grain N, same contact law) or ``"free"``.
    top_load : float
        Extra static force pressing down on grain 1.
    damping : float
        Contact damping coefficient; 0 is conservative and costs nothing. The dashpot's γ is a force per overlap
        rate (mass/time); the viscoelastic η a force per (√overlap · overlap rate) (mass/(time·√length)).
    damping_law : str
        ``"dashpot"`` (force ``γ·dδ/dt``) or ``"viscoelastic"`` (Kuwabara–Kono: ``η·√δ·dδ/dt``, with the
        total contact force clamped at 0: never attractive; :mod:`minefinder.forward._damping`).
    mass_spread, diameter_spread, distribution, seed : float, float, str, int
        Relative spreads (>= 0, < 0.5) of grain masses and diameters, drawn per grain from ``seed``
        ("uniform": ±spread; "normal": σ, truncated at ±2σ); masses follow D³, contact coefficients
        √R_eff (:mod:`minefinder.scene.disorder`).
    material, wall_material : str or None
        Names of the materials the mass and contact coefficients come from. :meth:`Scene.from_dict` (every
        TOML file) resolves them into those values; a :class:`Scene` built from dataclasses refuses a material
        whose values its chain does not carry (``Chain(material="ptfe")`` keeps the default mass 1), naming
        the field. Unknown names are refused here.
    """

    grains: int = 1000
    diameter: float = 100.0
    mass: float = 1.0
    contact_coefficient: float = 5657.0
    exponent: float = 2.5
    gravity: float = 1.0
    bottom: str = "wall"
    top_load: float = 0.0
    damping: float = 0.0
    damping_law: str = "dashpot"
    wall_contact_coefficient: float | None = None
    material: str | None = None
    wall_material: str | None = None
    mass_spread: float = 0.0
    diameter_spread: float = 0.0
    distribution: str = "uniform"
    seed: int = 0

    def __post_init__(self):
        object.__setattr__(self, "grains", scene_number("chain", "grains", self.grains, minimum=1, integer=True))
        for key in ("mass_spread", "diameter_spread"):
            object.__setattr__(self, key, scene_number("chain", key, getattr(self, key), minimum=0, maximum=0.5,
                                                  strict_max=True))
        object.__setattr__(self, "seed", scene_number("chain", "seed", self.seed, minimum=0, integer=True))
        if self.distribution not in DISTRIBUTIONS:
            raise SceneError(f'chain.distribution must be "uniform" or "normal", got {shown(self.distribution)}')
        if self.wall_contact_coefficient is not None:
            object.__setattr__(self, "wall_contact_coefficient",
                               scene_number("chain", "wall_contact_coefficient", self.wall_contact_coefficient,
                                       minimum=0, strict_min=True))
        for key in ("material", "wall_material"):
            check_material_name(getattr(self, key), f"chain.{key}")
        for key in ("diameter", "mass", "contact_coefficient"):
            object.__setattr__(self, key, scene_number("chain", key, getattr(self, key), minimum=0, strict_min=True))
        object.__setattr__(self, "exponent", scene_number("chain", "exponent", self.exponent, minimum=2))
        for key in ("gravity", "top_load", "damping"):
            object.__setattr__(self, key, scene_number("chain", key, getattr(self, key), minimum=0))
        if self.damping_law not in DAMPING_LAWS:
            raise SceneError(f'chain.damping_law must be "dashpot" or "viscoelastic", got {shown(self.damping_law)}')
        if self.bottom not in ("wall", "free"):
            raise SceneError(f'chain.bottom must be "wall" or "free", got {shown(self.bottom)}')
        if self.bottom == "free" and (self.gravity > 0 or self.top_load > 0):
            raise SceneError('chain.bottom = "free" needs gravity = 0 and top_load = 0 (nothing holds the load)')
        if self.bottom == "free" and self.grains < 2:
            raise SceneError('chain.bottom = "free" needs grains >= 2 (one free grain has no contact)')
