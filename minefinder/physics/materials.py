"""Elastic materials of grains and walls, and the Hertz contact coefficient between them.

All values are SI: density in kg/m^3, Young's modulus in Pa, Poisson ratio dimensionless.  They are
room-temperature typical handbook values; real beads vary by a few per cent (polymers by more,
and polymers are also rate dependent -- the dynamic modulus under impact can be 2-3x the static
one quoted here).

=================  =======  ========  =======  =====================================================
name               density  E (GPa)   nu       source
=================  =======  ========  =======  =====================================================
steel              7810     200       0.29     AISI 52100 chrome (bearing) steel, MatWeb typical
                                               (7.81 g/cm^3; E 190-210 GPa; nu 0.27-0.30)
glass              2500     72        0.22     soda-lime glass, MatWeb / CRC Handbook typical
                                               (2.44-2.52 g/cm^3; E 70-74 GPa; nu 0.21-0.24)
brass              8530     110       0.375    cartridge brass C26000 (70Cu-30Zn), ASM Handbook
                                               vol. 2 / MatWeb
ptfe               2200     0.5       0.46     PTFE (Teflon), MatWeb typical unfilled
                                               (2.13-2.20 g/cm^3; E 0.40-0.55 GPa; nu 0.46)
nylon              1140     3.0       0.39     nylon 6/6 (PA66) unfilled, dry as moulded,
                                               MatWeb typical / DuPont Zytel 101 data sheet
aluminium          2700     68.9      0.33     aluminium alloy 6061-T6, ASM Handbook vol. 2 / MatWeb
tungsten_carbide   15630    630       0.24     tungsten carbide WC, CRC Handbook (density);
                                               Martienssen & Warlimont, Springer Handbook of
                                               Condensed Matter and Materials Data (E, nu).
                                               Cobalt-bonded (WC-6Co) balls: ~14900 kg/m^3, ~600 GPa
=================  =======  ========  =======  =====================================================

Aliases (case-insensitive; spaces and hyphens count as underscores): ``chrome_steel``,
``steel_52100``, ``52100`` -> steel; ``soda_lime_glass``, ``soda_lime`` -> glass; ``teflon`` ->
ptfe; ``nylon_6/6``, ``nylon_66``, ``nylon66``, ``pa66`` -> nylon; ``aluminum``, ``al``,
``6061``, ``al6061`` -> aluminium; ``wc``, ``carbide`` -> tungsten_carbide.

Hertz contact coefficient
-------------------------
Hong & Kim Eq. (2)-(3) (Landau & Lifshitz, Theory of Elasticity, sec. 9) write the contact energy
of two spheres of radii ``R1``, ``R2`` and overlap ``delta`` as ``V = a delta**(5/2)`` with::

    a = 2 / (5 D) * sqrt(R1 R2 / (R1 + R2)),   D = 3/4 * ((1 - nu1**2)/E1 + (1 - nu2**2)/E2).

The force is ``F = dV/d delta = (5/2) a delta**(3/2) = sqrt(R*) / D * delta**(3/2)``, and since
``1/D = (4/3) E*`` with ``1/E* = (1 - nu1**2)/E1 + (1 - nu2**2)/E2`` this is exactly the textbook
Hertz law ``F = (4/3) E* sqrt(R*) delta**(3/2)``, ``R* = R1 R2 / (R1 + R2)``.  There is no convention
difference: ``(5/2) a = (4/3) E* sqrt(R*)`` holds identically (tested in ``tests/physics/test_units.py``).
For a sphere on a flat wall ``R2 -> infinity`` and ``R* = R1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..base.validate import positive
from ..base.errors import SceneError

__all__ = [
    "Material",
    "MATERIALS",
    "ALIASES",
    "material_names",
    "get_material",
    "sphere_mass",
    "effective_modulus",
    "effective_radius",
    "hertz_coefficient",
    "hertz_coefficient_wall",
    "implied_youngs_modulus",
]


@dataclass(frozen=True)
class Material:
    """An isotropic linear-elastic material.

    Attributes
    ----------
    name : str
        Canonical lower-case name (a key of :data:`MATERIALS`).
    density_kg_m3 : float
        Mass density, kg/m^3.
    youngs_modulus_pa : float
        Young's modulus E, Pa.
    poisson_ratio : float
        Poisson ratio nu (dimensionless, -1 < nu < 1/2).
    source : str
        Where the values come from.
    """

    name: str
    density_kg_m3: float
    youngs_modulus_pa: float
    poisson_ratio: float
    source: str

    def __post_init__(self) -> None:
        for field in ("density_kg_m3", "youngs_modulus_pa"):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise SceneError(f"material {self.name!r}: {field} must be a finite positive number, got {value!r}")
        nu = self.poisson_ratio
        if not (isinstance(nu, (int, float)) and -1.0 < nu < 0.5):
            raise SceneError(f"material {self.name!r}: poisson_ratio must be in (-1, 0.5), got {nu!r}")

    @property
    def compliance_pa_inv(self) -> float:
        """float: The plane-strain compliance ``(1 - nu**2) / E``, 1/Pa."""
        return (1.0 - self.poisson_ratio**2) / self.youngs_modulus_pa


#: The material table, keyed by canonical name.  See the module docstring for the sources.
MATERIALS: dict[str, Material] = {
    m.name: m
    for m in (
        Material(
            "steel", 7810.0, 200e9, 0.29,
            "AISI 52100 chrome steel; MatWeb typical (7.81 g/cm^3, E 190-210 GPa, nu 0.27-0.30)",
        ),
        Material(
            "glass", 2500.0, 72e9, 0.22,
            "soda-lime glass; MatWeb / CRC Handbook typical (2.44-2.52 g/cm^3, E 70-74 GPa, nu 0.21-0.24)",
        ),
        Material(
            "brass", 8530.0, 110e9, 0.375,
            "cartridge brass C26000 (70Cu-30Zn); ASM Handbook vol. 2 / MatWeb",
        ),
        Material(
            "ptfe", 2200.0, 0.5e9, 0.46,
            "PTFE (Teflon), unfilled; MatWeb typical (2.13-2.20 g/cm^3, E 0.40-0.55 GPa, nu 0.46)",
        ),
        Material(
            "nylon", 1140.0, 3.0e9, 0.39,
            "nylon 6/6 (PA66), unfilled, dry as moulded; MatWeb typical / DuPont Zytel 101 data sheet",
        ),
        Material(
            "aluminium", 2700.0, 68.9e9, 0.33,
            "aluminium alloy 6061-T6; ASM Handbook vol. 2 / MatWeb",
        ),
        Material(
            "tungsten_carbide", 15630.0, 630e9, 0.24,
            "tungsten carbide WC; CRC Handbook (density), Springer Handbook of Condensed Matter and "
            "Materials Data (E, nu); WC-6Co balls ~14900 kg/m^3, ~600 GPa",
        ),
    )
}

#: Alternative names (normalised form) -> canonical name.
ALIASES: dict[str, str] = {
    "chrome_steel": "steel",
    "steel_52100": "steel",
    "52100": "steel",
    "soda_lime_glass": "glass",
    "soda_lime": "glass",
    "teflon": "ptfe",
    "nylon_6/6": "nylon",
    "nylon_66": "nylon",
    "nylon66": "nylon",
    "pa66": "nylon",
    "aluminum": "aluminium",
    "al": "aluminium",
    "6061": "aluminium",
    "al6061": "aluminium",
    "wc": "tungsten_carbide",
    "carbide": "tungsten_carbide",
}


def _normalise(name: str) -> str:
    return "_".join(name.strip().lower().replace("-", " ").replace("_", " ").split())


def material_names() -> list[str]:
    """Canonical material names, in table order.

    Returns
    -------
    list of str
    """
    return list(MATERIALS)


def get_material(name: str | Material) -> Material:
    """Look up a material by name (case-insensitive, with aliases).

    Parameters
    ----------
    name : str or Material
        A canonical name (``"steel"``, ``"tungsten carbide"``, ...) or an alias (``"teflon"``,
        ``"aluminum"``, ``"WC"``, ...).  A :class:`Material` is returned unchanged.

    Returns
    -------
    Material

    Raises
    ------
    SceneError
        For an unknown name; the message lists the valid names on one line.
    """
    if isinstance(name, Material):
        return name
    if isinstance(name, str):
        key = _normalise(name)
        key = ALIASES.get(key, key)
        if key in MATERIALS:
            return MATERIALS[key]
    raise SceneError(
        f"unknown material {name!r}; valid names: {', '.join(MATERIALS)} "
        f"(aliases: {', '.join(sorted(ALIASES))})"
    )


def _diameter(value: Any, what: str = "diameter_m") -> float:
    return positive(value, f"{what} (metres)", error=SceneError)


def sphere_mass(material: str | Material, diameter_m: float) -> float:
    """Mass of a solid sphere.

    Parameters
    ----------
    material : str or Material
        The sphere's material.
    diameter_m : float
        Diameter, m.

    Returns
    -------
    float
        ``density * pi d**3 / 6``, kg.
    """
    d = _diameter(diameter_m)
    return get_material(material).density_kg_m3 * math.pi * d**3 / 6.0


def effective_modulus(mat1: str | Material, mat2: str | Material) -> float:
    """Hertz contact modulus ``E*`` of two bodies.

    Parameters
    ----------
    mat1, mat2 : str or Material
        The two materials.

    Returns
    -------
    float
        ``E* = 1 / ((1 - nu1**2)/E1 + (1 - nu2**2)/E2)``, Pa.  Hong & Kim's ``D`` is ``3/(4 E*)``.
    """
    return 1.0 / (get_material(mat1).compliance_pa_inv + get_material(mat2).compliance_pa_inv)


def effective_radius(d1: float, d2: float = math.inf) -> float:
    """Effective radius ``R* = R1 R2 / (R1 + R2)`` of two spheres.

    Parameters
    ----------
    d1 : float
        Diameter of the first sphere, m.
    d2 : float, optional
        Diameter of the second sphere, m; ``math.inf`` (default) for a flat wall, giving ``R* = R1``.

    Returns
    -------
    float
        ``R*``, m.
    """
    r1 = _diameter(d1, "d1") / 2.0
    if d2 == math.inf:
        return r1
    r2 = _diameter(d2, "d2") / 2.0
    return r1 * r2 / (r1 + r2)


def hertz_coefficient(mat1: str | Material, d1: float, mat2: str | Material, d2: float) -> float:
    """Hertz coefficient ``a`` of the contact energy ``V = a delta**(5/2)`` of two spheres.

    Hong & Kim Eq. (2)-(3): ``a = 2/(5 D) * sqrt(R1 R2/(R1 + R2))`` with
    ``D = 3/4 ((1 - nu1**2)/E1 + (1 - nu2**2)/E2)``.  The contact force is
    ``(5/2) a delta**(3/2) = (4/3) E* sqrt(R*) delta**(3/2)``.

    Parameters
    ----------
    mat1 : str or Material
        Material of sphere 1.
    d1 : float
        Diameter of sphere 1, m.
    mat2 : str or Material
        Material of sphere 2.
    d2 : float
        Diameter of sphere 2, m (``math.inf`` for a flat wall; prefer :func:`hertz_coefficient_wall`).

    Returns
    -------
    float
        ``a`` in J/m^(5/2) (= N/m^(3/2)).  Convert to another unit system with
        ``UnitSystem.from_si(a, "contact_coefficient", exponent=2.5)``.
    """
    big_d = 0.75 / effective_modulus(mat1, mat2)
    return 2.0 / (5.0 * big_d) * math.sqrt(effective_radius(d1, d2))


def hertz_coefficient_wall(mat_sphere: str | Material, d: float, mat_wall: str | Material) -> float:
    """Hertz coefficient ``a`` of a sphere pressed against a flat wall (``R2 -> infinity``).

    Parameters
    ----------
    mat_sphere : str or Material
        Material of the sphere.
    d : float
        Diameter of the sphere, m.
    mat_wall : str or Material
        Material of the wall.

    Returns
    -------
    float
        ``a = 2/(5 D) * sqrt(R1)``, J/m^(5/2).
    """
    return hertz_coefficient(mat_sphere, d, mat_wall, math.inf)


def implied_youngs_modulus(
    contact_coefficient: float, diameter_m: float, poisson_ratio: float, *, wall: bool = False
) -> float:
    """Young's modulus of identical spheres that gives a Hertz coefficient ``a`` (inverse problem).

    Parameters
    ----------
    contact_coefficient : float
        ``a`` of ``V = a delta**(5/2)``, J/m^(5/2).
    diameter_m : float
        Sphere diameter, m.
    poisson_ratio : float
        Assumed Poisson ratio of the (single) material.
    wall : bool, optional
        If True the contact is sphere-on-wall of the same material (``R* = R``); otherwise
        sphere-on-sphere of equal diameter (``R* = R/2``).

    Returns
    -------
    float
        ``E = 2 (1 - nu**2) E*`` with ``E* = (15/8) a / sqrt(R*)`` (from ``(5/2) a =
        (4/3) E* sqrt(R*)`` and ``1/E* = 2 (1 - nu**2)/E`` for two equal materials), Pa.
    """
    a = float(contact_coefficient)
    if not math.isfinite(a) or a <= 0.0:
        raise SceneError(f"contact_coefficient must be a finite positive number, got {contact_coefficient!r}")
    if not -1.0 < float(poisson_ratio) < 0.5:
        raise SceneError(f"poisson_ratio must be in (-1, 0.5), got {poisson_ratio!r}")
    r_star = effective_radius(diameter_m, math.inf if wall else diameter_m)
    e_star = 15.0 / 8.0 * a / math.sqrt(r_star)
    return 2.0 * (1.0 - float(poisson_ratio) ** 2) * e_star
