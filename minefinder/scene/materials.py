"""Grain masses and Hertz coefficients of a scene from its ``material`` entries (before validation), and the
supported ranges of a scene's dimensionless numbers (checked after validation)."""

from __future__ import annotations

import math

from ..physics import materials as mat
from ..base.validate import positive
from ..base.errors import SceneError
from ..physics.units import PROGRAM, SI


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
    check_material_name(chain["material"], "chain.material")
    check_material_name(chain.get("wall_material"), "chain.wall_material")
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
            check_material_name(raw["material"], f"impurity[{i}].material")
            kind = mat.get_material(raw["material"])
            raw = dict(raw)
            raw["mass"] = float(system.from_si(mat.sphere_mass(kind, imp_m), "mass"))
            raw.setdefault("contact_coefficient", a_units(mat.hertz_coefficient(kind, imp_m, kind, imp_m)))
            raw.setdefault("host_contact_coefficient", a_units(mat.hertz_coefficient(kind, imp_m, host, d_m)))
        elif isinstance(raw, dict) and raw.get("diameter") is not None:
            raise SceneError(f"impurity[{i}].diameter needs impurity[{i}].material (it sets the mass through "
                             "the material's density)")
        out.append(raw)
    return chain, out


def refuse_orphan_materials(chain, impurities) -> None:
    """Refuse material entries that only take effect with a chain material (they would be silently ignored)."""
    if isinstance(chain, dict) and chain.get("wall_material") is not None:
        raise SceneError("chain.wall_material needs chain.material (the wall's law is derived from the grains' "
                         "material); give chain.wall_contact_coefficient instead")
    for i, raw in enumerate(impurities if isinstance(impurities, list) else []):
        if isinstance(raw, dict):
            for key in ("material", "diameter"):
                if raw.get(key) is not None:
                    raise SceneError(f"impurity[{i}].{key} needs chain.material (the host's), or give "
                                     f"impurity[{i}].mass and contact coefficients")


def check_material_name(value, where: str) -> None:
    """Refuse a ``material`` entry that is not a known material's name (``where`` names the field)."""
    if value is None:
        return
    if not isinstance(value, str):
        raise SceneError(f"{where} must be a material name, got {value!r}"[:300])
    try:
        mat.get_material(value)
    except SceneError as exc:
        raise SceneError(f"{where}: {exc}") from None


def check_resolved_materials(scene) -> None:
    """Refuse a scene whose ``material`` entries do not carry the values those materials give.

    :meth:`~minefinder.scene.Scene.from_dict` (and so every TOML file) resolves a chain's and an impurity's
    ``material`` into masses and contact coefficients when it reads them, and keeps the names as a record.
    A scene built from the dataclasses directly (``Chain(material="ptfe")``) has not been resolved: its
    masses are the defaults, which the material would silently contradict, so it is refused, naming the
    field and the values the material gives.
    """
    ch = scene.chain
    imps = [imp for imp in scene.impurities if imp.material is not None]
    if ch.material is None:
        refuse_orphan_materials({"wall_material": ch.wall_material},
                                [{"material": imp.material} for imp in scene.impurities])
        return
    raw = {"material": ch.material, "wall_material": ch.wall_material, "diameter": ch.diameter,
           "exponent": ch.exponent}
    raw_imps = [{"material": imp.material, **({"diameter": imp.diameter} if imp.diameter is not None else {})}
                for imp in imps]
    chain, resolved = apply_materials(raw, raw_imps, scene.units, ch.diameter)
    how = "build the scene with Scene.from_dict or Scene.from_toml, which resolve materials"
    for key in ("mass", "contact_coefficient"):
        if not math.isclose(getattr(ch, key), chain[key], rel_tol=1e-9):
            raise SceneError(f"chain.{key} = {getattr(ch, key):.6g}, but chain.material = {ch.material!r} with "
                             f"chain.diameter = {ch.diameter:g} gives {chain[key]:.6g} ({scene.units} units); {how}")
    if ch.wall_contact_coefficient is None:
        raise SceneError(f"chain.wall_contact_coefficient is unset, but chain.material = {ch.material!r} gives "
                         f"{chain['wall_contact_coefficient']:.6g}; {how}")
    for imp, want in zip(imps, resolved):
        i = scene.impurities.index(imp)
        if not math.isclose(imp.mass, want["mass"], rel_tol=1e-9):
            raise SceneError(f"impurity[{i}].mass = {imp.mass:.6g}, but impurity[{i}].material = {imp.material!r} "
                             f"gives {want['mass']:.6g} ({scene.units} units); {how}")
        for key in ("contact_coefficient", "host_contact_coefficient"):
            if getattr(imp, key) is None:
                raise SceneError(f"impurity[{i}].{key} is unset, but impurity[{i}].material = {imp.material!r} "
                                 f"gives {want[key]:.6g}; {how}")


#: Supported ranges of a scene's dimensionless numbers. Outside them the automatic step, the duration or the
#: force arithmetic degenerate (overflow, underflow, all digits lost) long before any physics does.
WINDOWS = {
    "exponent": (2.0, 10.0),        # n
    "velocity": (1e-10, 1e4),       # vᵢ / (L/τ)
    "ratio": (1e-6, 1e6),           # impurity masses and contact coefficients over the chain's
    "magnitude": (1e-100, 1e100),   # any dimensional input or scale (m, a, g, F, L, τ, D) in its own units
    "sample": (1e-7, 1e6),          # sample interval / τ
    "dt": (1e-9, 1e3),              # solver.dt / τ
    "damping": (0.0, 1e4),          # γ·τ / m (viscoelastic: η·√L·τ / m)
    "duration": (0.0, 1e12),        # duration / τ
}


def _window(kind: str, value: float, what: str) -> None:
    lo, hi = WINDOWS[kind]
    if not (math.isfinite(value) and lo <= value <= hi):
        raise SceneError(f"{what} = {value:.3g}, outside the supported range [{lo:g}, {hi:g}]")


def _safe(f):
    try:
        return float(f())
    except (OverflowError, ZeroDivisionError, ValueError):
        return math.inf


def check_physics(scene) -> None:
    """Refuse a scene whose dimensionless numbers leave :data:`WINDOWS`, naming the fields involved.

    Dimensional inputs and scales must lie within ``WINDOWS["magnitude"]`` in their own units; the rest are
    ratios, so program and SI scenes get the same limits. The scales: force F = m·g + top_load, static
    overlap L = (F/(n·a))^(1/(n-1)), time τ = √(m·L/F); unloaded, L = (m·vᵢ²/a)^(1/(n+1)) and τ = L/vᵢ.
    """
    ch, vi = scene.chain, scene.impulse.speed
    n, m, a = ch.exponent, ch.mass, ch.contact_coefficient
    _window("exponent", n, "chain.exponent")
    force = _safe(lambda: m * ch.gravity + ch.top_load)
    if force > 0:
        L = _safe(lambda: (force / (n * a)) ** (1.0 / (n - 1.0)))
        tau = _safe(lambda: math.sqrt(m * L / force))
    else:
        L = _safe(lambda: (m * vi * vi / a) ** (1.0 / (n + 1.0)))
        tau = _safe(lambda: L / vi)
    for key in ("mass", "contact_coefficient", "diameter", "gravity", "top_load"):
        if getattr(ch, key) > 0:
            _window("magnitude", getattr(ch, key), f"chain.{key}")
    fields = "chain.mass, chain.gravity, chain.top_load and chain.contact_coefficient"
    if force > 0:
        _window("magnitude", force, "the static force per grain, chain.mass·chain.gravity + chain.top_load,")
    _window("magnitude", L, f"the static overlap scale L (from {fields})")
    _window("magnitude", tau, f"the time scale τ (from {fields})")
    speed = "impulse.striker_speed" if scene.impulse.has_striker else "impulse.velocity"
    _window("velocity", _safe(lambda: vi * tau / L), f"{speed} over the chain's sound velocity scale L/τ")
    if scene.impulse.has_striker:
        _window("ratio", scene.impulse.striker_mass / m, "impulse.striker_mass / chain.mass")
        if scene.impulse.striker_contact_coefficient is not None:
            _window("ratio", scene.impulse.striker_contact_coefficient / a,
                    "impulse.striker_contact_coefficient / chain.contact_coefficient")
    if ch.damping_law == "viscoelastic":     # η·√δ is the dashpot's γ at overlap δ: take δ = L
        _window("damping", _safe(lambda: ch.damping * math.sqrt(L) * tau / m), "chain.damping·√L·τ/chain.mass")
    else:
        _window("damping", _safe(lambda: ch.damping * tau / m), "chain.damping·τ/chain.mass")
    if ch.wall_contact_coefficient is not None:
        _window("ratio", ch.wall_contact_coefficient / a, "chain.wall_contact_coefficient / chain.contact_coefficient")
    for i, imp in enumerate(scene.impurities):
        _window("ratio", imp.mass / m, f"impurity[{i}].mass / chain.mass")
        for key in ("contact_coefficient", "host_contact_coefficient"):
            if getattr(imp, key) is not None:
                _window("ratio", getattr(imp, key) / a, f"impurity[{i}].{key} / chain.contact_coefficient")
    _window("sample", _safe(lambda: scene.sensor.sample_interval / tau), "sensor.sample_interval / τ")
    if scene.sensor.duration != "auto":
        _window("duration", _safe(lambda: scene.sensor.duration / tau), "sensor.duration / τ")
    if scene.solver.dt != "auto":
        _window("dt", _safe(lambda: scene.solver.dt / tau), "solver.dt / τ")
