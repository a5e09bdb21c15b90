"""Layered ground: ``[[layer]]`` tables that change the grain mass and contact stiffness below a grain.

A layer covers the 1-based grains ``from`` .. (the next layer's ``from`` - 1, or N). Its grains take the
layer's mass, and every contact below one of its grains takes the layer's contact coefficient (the wall's too,
unless ``chain.wall_contact_coefficient`` is given); impurities inside a layer keep their own values. The
contact *across* the interface, between grain ``from - 1`` and grain ``from``, couples two grains of different
stiffness: it takes the harmonic mean ``2·a_above·a_below / (a_above + a_below)`` of the two sides'
coefficients — the two half-grains' compliances in series, which for Hertz spheres of one diameter is exactly
the mixed-material coefficient (``1/E* = (1-ν₁²)/E₁ + (1-ν₂²)/E₂``). A layer's ``material`` gives its mass
and coefficient at the chain's diameter (Hertz exponent 2.5), like ``chain.material``; unset values are the
chain's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..base.errors import SceneError
from ..physics import materials as mat
from ..physics.units import PROGRAM, SI
from .chain import scene_number
from .materials import check_material_name

#: TOML keys of a ``[[layer]]`` table (``from`` is a Python keyword: the attribute is :attr:`Layer.start`).
LAYER_KEYS = ("from", "mass", "contact_coefficient", "material")


@dataclass(frozen=True)
class Layer:
    """Grains from 1-based ``start`` (TOML ``from``) down to the next layer or the bottom (program or SI units).

    Attributes
    ----------
    start : int
        First grain of the layer (>= 2: grain 1 belongs to the chain).
    mass : float or None
        Grain mass of the layer (None: the chain's).
    contact_coefficient : float or None
        ``a`` of the contacts below the layer's grains (None: the chain's).
    material : str or None
        The material the two values come from (resolved by :meth:`~minefinder.scene.Scene.from_dict`, kept as a
        record; a scene whose layer does not carry the material's values is refused).
    """

    start: int = 2
    mass: float | None = None
    contact_coefficient: float | None = None
    material: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "start", scene_number("layer", "from", self.start, minimum=2, integer=True))
        for key in ("mass", "contact_coefficient"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, scene_number("layer", key, getattr(self, key), minimum=0,
                                                           strict_min=True))
        check_material_name(self.material, "layer.material")


def _material_values(material: str, diameter: float, units: str) -> tuple[float, float]:
    """Grain mass and sphere-sphere ``a`` of ``material`` at ``diameter`` (scene units)."""
    system = SI if units == "si" else PROGRAM
    d_m = system.to_si(diameter, "length")
    kind = mat.get_material(material)
    mass = float(system.from_si(mat.sphere_mass(kind, d_m), "mass"))
    a = float(system.from_si(mat.hertz_coefficient(kind, d_m, kind, d_m), "contact_coefficient", exponent=2.5))
    return mass, a


def layers_from_tables(raw, chain: dict, units: str, default_diameter: float) -> tuple:
    """The :class:`Layer` tuple of the raw ``[[layer]]`` tables, materials resolved at the chain's diameter.

    Parameters
    ----------
    raw : list of dict, dict or None
        The parsed ``layer`` entry of a scene file.
    chain : dict
        The raw ``[chain]`` table (its ``diameter`` and ``exponent`` serve a layer's material).
    units : {"program", "si"}
    default_diameter : float
        Grain diameter when ``chain`` gives none (scene length units).
    """
    if raw is None:
        return ()
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list):
        raise SceneError("layer must be an array of tables ([[layer]])")
    out = []
    for i, table in enumerate(raw):
        where = f"layer[{i}]"
        if not isinstance(table, dict):
            raise SceneError(f"[{where}] must be a table")
        unknown = sorted(set(table) - set(LAYER_KEYS))
        if unknown:
            raise SceneError(f"unknown key {where}.{unknown[0]} (known: {', '.join(LAYER_KEYS)})")
        if "from" not in table:
            raise SceneError(f"{where}.from is required: the first (1-based) grain of the layer")
        values = {"start": table["from"], "mass": table.get("mass"),
                  "contact_coefficient": table.get("contact_coefficient"), "material": table.get("material")}
        if values["material"] is not None:
            for key in ("mass", "contact_coefficient"):
                if values[key] is not None:
                    raise SceneError(f"{where}.{key} and {where}.material are exclusive (the material gives it)")
            check_material_name(values["material"], f"{where}.material")
            if chain.get("exponent", 2.5) != 2.5:
                raise SceneError(f"{where}.material needs the Hertz exponent 2.5, got chain.exponent = "
                                 f"{chain.get('exponent')!r}")
            diameter = scene_number("chain", "diameter", chain.get("diameter", default_diameter), minimum=0,
                                    strict_min=True)
            values["mass"], values["contact_coefficient"] = _material_values(values["material"], diameter, units)
        try:
            out.append(Layer(**values))
        except SceneError as exc:
            msg = str(exc)
            raise SceneError(where + msg[len("layer"):] if msg.startswith("layer.") else msg) from None
    return tuple(out)


def as_layers(value) -> tuple:
    """``value`` (a list or tuple of :class:`Layer`) as a tuple; anything else is a :class:`SceneError`."""
    if not isinstance(value, (list, tuple)):
        raise SceneError(f"layers must be a list of Layer, got {type(value).__name__}")
    return tuple(value)


def check_layers(scene) -> None:
    """Refuse layers outside the chain, out of order, or whose ``material`` does not give their values.

    Layers must be listed from the top down with strictly increasing ``from`` (each ends where the next
    begins); ratios to the chain's values must lie in the scene's supported range (``WINDOWS["ratio"]``).
    """
    from .materials import WINDOWS

    ch = scene.chain
    lo, hi = WINDOWS["ratio"]
    previous = 1
    for i, layer in enumerate(scene.layers):
        if not isinstance(layer, Layer):
            raise SceneError(f"layer[{i}] must be a Layer, got {type(layer).__name__}")
        if layer.start > ch.grains:
            raise SceneError(f"layer[{i}].from = {layer.start} lies outside the chain of {ch.grains} grains")
        if layer.start <= previous:
            raise SceneError(f"layer[{i}].from = {layer.start} must exceed the previous layer's ({previous}): "
                             "list layers from the top down")
        previous = layer.start
        for key, ref in (("mass", ch.mass), ("contact_coefficient", ch.contact_coefficient)):
            value = getattr(layer, key)
            if value is not None and not (lo <= value / ref <= hi):
                raise SceneError(f"layer[{i}].{key} / chain.{key} = {value / ref:.3g}, outside the supported "
                                 f"range [{lo:g}, {hi:g}]")
        if layer.material is not None:
            want = _material_values(layer.material, ch.diameter, scene.units)
            for key, value in zip(("mass", "contact_coefficient"), want):
                got = getattr(layer, key)
                if got is None or not math.isclose(got, value, rel_tol=1e-9):
                    raise SceneError(f"layer[{i}].{key} = {got}, but layer[{i}].material = {layer.material!r} "
                                     f"gives {value:.6g} ({scene.units} units); build the scene with "
                                     "Scene.from_dict or Scene.from_toml, which resolve materials")


def layered_masses(masses: np.ndarray, layers: tuple, chain_mass: float) -> np.ndarray:
    """``masses`` (shape (N,)) with each layer's grains at the layer's mass (``chain_mass`` where it gives
    none); in place, returned."""
    for i, layer in enumerate(layers):
        end = layers[i + 1].start - 1 if i + 1 < len(layers) else masses.size
        masses[layer.start - 1:end] = chain_mass if layer.mass is None else layer.mass
    return masses


def layered_contacts(a: np.ndarray, layers: tuple, chain_coefficient: float) -> np.ndarray:
    """Contact coefficients ``a`` (shape (N,), contact k below 0-based grain k) with the layers' (in place).

    The contacts below a layer's grains take its coefficient (``chain_coefficient`` where it gives none); the
    contact across its top interface the harmonic mean of the two sides' (see the module docstring).
    """
    n = a.size
    for i, layer in enumerate(layers):
        end = layers[i + 1].start - 1 if i + 1 < len(layers) else n
        above = float(a[layer.start - 2])
        below = chain_coefficient if layer.contact_coefficient is None else float(layer.contact_coefficient)
        a[layer.start - 1:end] = below
        a[layer.start - 2] = above if above == below else 2.0 * above * below / (above + below)
    return a


def layer_tables(layers: tuple) -> list[dict]:
    """The ``[[layer]]`` tables of ``layers`` (resolved values written, the material name left out, so the
    output reads back to the same scene)."""
    out = []
    for layer in layers:
        table = {"from": layer.start}
        for key in ("mass", "contact_coefficient"):
            if getattr(layer, key) is not None:
                table[key] = getattr(layer, key)
        out.append(table)
    return out


def rescaled_layers(layers: tuple, mass, contact_coefficient) -> tuple:
    """``layers`` with their values mapped by ``mass(value)`` and ``contact_coefficient(value)`` (None stays
    None), the material dropped: a unit conversion or a similarity map of the scene's values."""
    return tuple(replace(layer, mass=None if layer.mass is None else mass(layer.mass),
                         contact_coefficient=None if layer.contact_coefficient is None
                         else contact_coefficient(layer.contact_coefficient), material=None) for layer in layers)
