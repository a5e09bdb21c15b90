"""Grain masses and Hertz coefficients of a scene from its ``material`` entries (before validation)."""

from __future__ import annotations

from . import materials as mat
from ._validate import positive
from .errors import SceneError
from .units import PROGRAM, SI


def apply_materials(chain: dict, impurities: list, units: str, default_diameter: float) -> tuple[dict, list]:
    """Derive masses and Hertz coefficients (paper's Eq. 2-3) from ``material`` and ``diameter`` entries.

    The chain's ``material`` with its ``diameter`` gives the grain mass, the sphere-sphere ``a`` and the
    sphere-wall ``a`` (wall of ``wall_material``, default the chain's material); an impurity with a
    ``material`` gets its mass and the sphere-sphere coefficients with its own kind and with the host.

    Parameters
    ----------
    chain : dict
        The raw ``[chain]`` table (scene units), with a ``material``.
    impurities : list of dict
        The raw ``[[impurity]]`` tables.
    units : {"program", "si"}
        The scene's unit system.
    default_diameter : float
        Grain diameter when ``chain`` gives none (scene length units).

    Returns
    -------
    chain, impurities : dict, list of dict
        Copies with ``mass`` and the contact coefficients filled in.
    """
    system = SI if units == "si" else PROGRAM
    for key in ("mass", "contact_coefficient"):
        if key in chain:
            raise SceneError(f"chain.{key} and chain.material are exclusive (the material gives it)")
    exponent = chain.get("exponent", 2.5)
    if exponent != 2.5:
        raise SceneError(f"chain.material needs the Hertz exponent 2.5, got chain.exponent = {exponent!r}")
    diameter = positive(chain.get("diameter", default_diameter), "chain.diameter", error=SceneError)
    d_m = system.to_si(diameter, "length")
    host = mat.get_material(chain["material"])
    wall = mat.get_material(chain.get("wall_material") or chain["material"])

    def a_units(a_si):
        return float(system.from_si(a_si, "contact_coefficient", exponent=2.5))

    chain = dict(chain)
    chain["mass"] = float(system.from_si(mat.sphere_mass(host, d_m), "mass"))
    chain["contact_coefficient"] = a_units(mat.hertz_coefficient(host, d_m, host, d_m))
    chain.setdefault("wall_contact_coefficient", a_units(mat.hertz_coefficient_wall(host, d_m, wall)))
    out = []
    for i, raw in enumerate(impurities):
        if isinstance(raw, dict) and raw.get("material") is not None:
            if "mass" in raw:
                raise SceneError(f"impurity[{i}].mass and impurity[{i}].material are exclusive")
            imp_d = positive(raw.get("diameter", diameter), f"impurity[{i}].diameter", error=SceneError)
            imp_m = system.to_si(imp_d, "length")
            kind = mat.get_material(raw["material"])
            raw = dict(raw)
            raw["mass"] = float(system.from_si(mat.sphere_mass(kind, imp_m), "mass"))
            raw.setdefault("contact_coefficient", a_units(mat.hertz_coefficient(kind, imp_m, kind, imp_m)))
            raw.setdefault("host_contact_coefficient", a_units(mat.hertz_coefficient(kind, imp_m, host, d_m)))
        out.append(raw)
    return chain, out
