"""Scenes: what is simulated (chain, impurities, impulse, sensors, solver), as frozen dataclasses and TOML.

The TOML schema is a public contract::

    [chain]
    grains = 1000                  # N, grain 1 on top, grain N on the bottom wall
    diameter = 100.0
    mass = 1.0
    contact_coefficient = 5657.0   # a in V = a * overlap**exponent
    exponent = 2.5                 # n; 5/2 is Hertz; any n >= 2
    gravity = 1.0                  # 0 allowed (then the chain needs a top load)
    bottom = "wall"                # "wall" (rigid, same contact law) or "free"
    top_load = 0.0                 # optional static force pressing on grain 1
    damping = 0.0                  # optional contact damping coefficient (γ, or η of the viscoelastic law)
    damping_law = "dashpot"        # "dashpot" (γ·dδ/dt) or "viscoelastic" (η·√δ·dδ/dt, total force >= 0)

    [[impurity]]                   # zero or more
    depth = 500                    # 1-based index of the shallowest impurity grain
    count = 5
    mass = 0.5

    [[layer]]                      # zero or more, from the top down (minefinder.scene.layers)
    from = 600                     # 1-based first grain of the layer, down to the next layer or grain N
    mass = 2.0                     # optional: its grain mass (default the chain's)
    contact_coefficient = 4000.0   # optional: a of the contacts below its grains (interface: harmonic mean)
    material = "glass"             # optional, instead of mass and contact_coefficient (chain's diameter)

    [impulse]
    velocity = 0.1                 # grain 1 starts moving down at this speed (the kick), or instead a striker:
    # striker_mass = 2.0           # a body touching grain 1 at t = 0, moving down at striker_speed, with its
    # striker_speed = 0.1          # weight; optional striker_contact_coefficient (default: the chain's)

    [sensor]
    grains = [1]
    sample_interval = 0.002
    duration = 30.0                # or "auto"
    quantity = "velocity"          # optional: or "acceleration", "displacement" (positive upward)
    response = {kind = "butterworth", order = 2, cutoff = 50.0}   # optional low-pass (cutoff: cycles/time)
    delay = 0.0                    # optional instrument delay (time) and gain; record_striker = true also
    gain = 1.0                     # records the striker's velocity (minefinder.scene.probe)

    [solver]
    method = "auto"                # "verlet", "gear3", "srkn4" (Blanes-Moan, 4th-order symplectic)
    dt = "auto"
    echo_tolerance = 1e-4          # optional: the echo error / vᵢ that dt = "auto" may reach

Values are in the paper's program units. Every validation error is a :class:`SceneError` whose message
names the offending field.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .materials import (apply_materials, check_material_name, check_physics, check_resolved_materials,
                        refuse_orphan_materials)
from ..base.toml import dataclass_table, read_toml_file, read_toml_text, toml_tables, toml_value
from .build import build_section
from .chain import Chain, scene_number as _number
from .layers import (as_layers, check_layers, layer_tables, layered_contacts, layered_masses, layers_from_tables,
                     rescaled_layers)
from .disorder import disorder_factors
from .probe import Impulse, Sensor, check_impulse_table, check_probe
from ..base.validate import shown
from ..base.errors import SceneError

#: The integrators the solver has (the one list of their names) and the accepted ``solver.method`` values.
INTEGRATORS = ("verlet", "gear3", "srkn4")
METHODS = ("auto", *INTEGRATORS)
METHOD_ALIASES = {"gear": "gear3", "blanes-moan": "srkn4", "srkn6b": "srkn4", "velocity-verlet": "verlet"}


@dataclass(frozen=True)
class Impurity:
    """A run of ``count`` grains of another mass starting at 1-based grain ``depth``.

    ``material`` follows the rule of :attr:`Chain.material`: resolved by :meth:`Scene.from_dict`, refused by a
    :class:`Scene` whose impurity does not carry the values it gives.
    """

    depth: int = 500
    count: int = 5
    mass: float = 0.5
    contact_coefficient: float | None = None        # a between two impurity grains (default: the chain's)
    host_contact_coefficient: float | None = None   # a between an impurity grain and a chain grain
    material: str | None = None
    diameter: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "depth", _number("impurity", "depth", self.depth, minimum=1, integer=True))
        object.__setattr__(self, "count", _number("impurity", "count", self.count, minimum=1, integer=True))
        object.__setattr__(self, "mass", _number("impurity", "mass", self.mass, minimum=0, strict_min=True))
        check_material_name(self.material, "impurity.material")
        for key in ("contact_coefficient", "host_contact_coefficient", "diameter"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, _number("impurity", key, getattr(self, key), minimum=0,
                                                      strict_min=True))

    @property
    def last(self) -> int:
        """1-based index of the deepest impurity grain."""
        return self.depth + self.count - 1


@dataclass(frozen=True)
class Solver:
    """Integrator (``auto``, ``verlet``, ``gear3``, ``srkn4``), step (a number or ``"auto"``) and the echo error /
    vᵢ (dimensionless) the automatic srkn4 step may reach (None: the default; :mod:`minefinder.forward.solver`)."""

    method: str = "auto"
    dt: float | str = "auto"
    echo_tolerance: float | None = None

    def __post_init__(self):
        method = METHOD_ALIASES.get(self.method, self.method) if isinstance(self.method, str) else self.method
        if method not in METHODS:
            raise SceneError(f"solver.method must be one of {', '.join(METHODS)}, got {shown(self.method)}")
        object.__setattr__(self, "method", method)
        if isinstance(self.dt, str):
            if self.dt != "auto":
                raise SceneError(f'solver.dt must be a positive number or "auto", got {shown(self.dt)}')
        else:
            object.__setattr__(self, "dt", _number("solver", "dt", self.dt, minimum=0, strict_min=True))
        if self.echo_tolerance is None:
            return
        object.__setattr__(self, "echo_tolerance", _number("solver", "echo_tolerance", self.echo_tolerance,
                                                           minimum=0, strict_min=True))
        if self.dt != "auto":
            raise SceneError(f'solver.echo_tolerance steers only dt = "auto": drop it or solver.dt = {self.dt:g}')
        if method not in ("auto", "srkn4"):
            raise SceneError(f'solver.echo_tolerance was validated for srkn4 only, got solver.method = "{method}"')


_SECTIONS = {"chain": Chain, "impulse": Impulse, "sensor": Sensor, "solver": Solver}
UNIT_SYSTEMS = ("program", "si")   # of scenes, records and estimates: the one list of their names


@dataclass(frozen=True)
class Scene:
    """A complete simulation setup; see the module docstring for the TOML schema."""

    chain: Chain = field(default_factory=Chain)
    impurities: tuple = ()
    impulse: Impulse = field(default_factory=Impulse)
    sensor: Sensor = field(default_factory=Sensor)
    solver: Solver = field(default_factory=Solver)
    units: str = "program"
    layers: tuple = ()           # Layer (minefinder.scene.layers), from the top down

    def __post_init__(self):
        if self.units not in UNIT_SYSTEMS:
            raise SceneError(f'units must be "program" or "si", got {shown(self.units)}')
        imps = tuple(self.impurities)
        object.__setattr__(self, "impurities", imps)
        object.__setattr__(self, "layers", as_layers(self.layers))
        n = self.chain.grains
        for i, imp in enumerate(imps):
            if imp.last > n:
                raise SceneError(f"impurity[{i}] (grains {imp.depth}..{imp.last}) lies outside the chain of "
                                 f"{n} grains")
        order = sorted(range(len(imps)), key=lambda k: imps[k].depth)   # O(k log k), never O(N)
        for a, b in zip(order, order[1:]):
            if imps[b].depth <= imps[a].last:
                raise SceneError(f"impurity[{max(a, b)}] overlaps another impurity")
        bad = [g for g in self.sensor.grains if g > n]
        if bad:
            raise SceneError(f"sensor.grains {bad} lie outside the chain of {n} grains")
        if self.sensor.duration == "auto" and self.chain.gravity == 0 and self.chain.top_load == 0:
            raise SceneError('sensor.duration = "auto" needs a precompressed chain (gravity or top_load > 0)')
        check_resolved_materials(self)
        check_layers(self)
        check_physics(self)
        check_probe(self)

    # -- derived arrays --------------------------------------------------------------------------------
    def masses(self) -> np.ndarray:
        """Grain masses, shape (N,), grain 1 first (disorder drawn; impurities keep their own mass)."""
        m = np.full(self.chain.grains, self.chain.mass)
        if self.layers:
            m = layered_masses(m, self.layers, self.chain.mass)
        if self.chain.mass_spread or self.chain.diameter_spread:
            m = m * disorder_factors(self.chain)[0]
        for imp in self.impurities:
            m[imp.depth - 1:imp.last] = imp.mass
        return m

    def contact_coefficients(self) -> np.ndarray:
        """``a`` of every contact, shape (N,): contact k lies below grain k+1 (the last is the wall's)."""
        ch = self.chain
        a = np.full(ch.grains, ch.contact_coefficient)
        if self.layers:
            a = layered_contacts(a, self.layers, ch.contact_coefficient)
        if ch.wall_contact_coefficient is not None:
            a[-1] = ch.wall_contact_coefficient
        if ch.mass_spread or ch.diameter_spread:
            a = a * disorder_factors(ch)[1]
        for imp in self.impurities:
            lo, hi = imp.depth - 1, imp.last - 1          # 0-based grains of the impurity
            if imp.contact_coefficient is not None:
                a[lo:hi] = imp.contact_coefficient       # contacts between impurity grains
            if imp.host_contact_coefficient is not None:
                if lo > 0:
                    a[lo - 1] = imp.host_contact_coefficient
                if hi < ch.grains - 1:
                    a[hi] = imp.host_contact_coefficient
        return a

    def depth_in_metres(self, depth: float) -> float:
        """Centre of grain 1 to the centre of (1-based, fractional) grain ``depth`` at equilibrium (m)."""
        from ..physics import equilibrium as eq

        ch = self.chain
        a = self.contact_coefficients()
        loads = eq.contact_loads(self.masses(), ch.gravity, ch.top_load)
        overlaps = eq.static_overlaps(loads, ch.exponent * a, ch.exponent - 1.0)
        metre = self.unit_system().length_m
        return eq.depth_in_metres(depth, ch.diameter * metre, overlaps * metre)

    def unit_system(self):
        """The :class:`~minefinder.physics.units.UnitSystem` the scene's numbers are in."""
        from ..physics.units import PROGRAM, SI

        return SI if self.units == "si" else PROGRAM

    def scales(self):
        """Characteristic scales (overlap L, time τ, velocity √(gL), force m·g) in the scene's units."""
        from ..physics.scales import characteristic_scales

        ch = self.chain
        if ch.gravity <= 0:
            raise SceneError("characteristic scales need gravity > 0")
        return characteristic_scales(ch.mass, ch.contact_coefficient, ch.exponent, ch.gravity)

    def converted(self, units: str) -> "Scene":
        """The same physical scene with its numbers in ``units`` ("program" or "si")."""
        if units not in UNIT_SYSTEMS:
            raise SceneError(f'units must be "program" or "si", got {shown(units)}')
        if units == self.units:
            return self
        from ..physics.units import PROGRAM, SI

        src, dst = self.unit_system(), (SI if units == "si" else PROGRAM)
        n = self.chain.exponent

        def cv(value, kind):
            if value is None:
                return None
            return float(dst.from_si(src.to_si(value, kind, exponent=n if kind == "contact_coefficient"
                                                else None), kind,
                                     exponent=n if kind == "contact_coefficient" else None))

        ch = self.chain
        chain = replace(ch, diameter=cv(ch.diameter, "length"), mass=cv(ch.mass, "mass"),
                        contact_coefficient=cv(ch.contact_coefficient, "contact_coefficient"),
                        gravity=cv(ch.gravity, "acceleration"), top_load=cv(ch.top_load, "force"),
                        damping=cv(ch.damping, "mass") / cv(1.0, "time")
                        / (cv(1.0, "length") ** 0.5 if ch.damping_law == "viscoelastic" else 1.0),
                        wall_contact_coefficient=cv(ch.wall_contact_coefficient, "contact_coefficient"),
                        material=None, wall_material=None)
        # The materials were resolved in the original units; the converted values stand on their own.
        imps = tuple(replace(i, mass=cv(i.mass, "mass"),
                             contact_coefficient=cv(i.contact_coefficient, "contact_coefficient"),
                             host_contact_coefficient=cv(i.host_contact_coefficient, "contact_coefficient"),
                             diameter=cv(i.diameter, "length"), material=None) for i in self.impurities)
        solver = replace(self.solver, dt=self.solver.dt if self.solver.dt == "auto" else cv(self.solver.dt, "time"))
        layers = rescaled_layers(self.layers, lambda m: cv(m, "mass"), lambda a: cv(a, "contact_coefficient"))
        impulse = self.impulse.scaled(lambda x: cv(x, "mass"), lambda x: cv(x, "velocity"),
                                      lambda x: cv(x, "contact_coefficient"))
        return replace(self, chain=chain, impurities=imps, impulse=impulse,
                       sensor=self.sensor.scaled(lambda x: cv(x, "time")), solver=solver, units=units,
                       layers=layers)

    def similar(self, *, mass: float, contact_coefficient: float, gravity: float, units: str = "program",
                diameter: float | None = None) -> "Scene":
        """The dynamically similar scene of a host with another grain mass, contact coefficient and gravity.

        The chain's dynamics depend only on n, N, mass ratios, ratios of contact coefficients and
        vᵢ/√(g·L) with L = (m·g/(n·a))^(1/(n-1)) (exact scaling; time scales with τ = √(L/g)). Every mass,
        coefficient, force, time and velocity is rescaled accordingly; depths in grains are unchanged.
        """
        ch = self.chain
        src = self.scales()
        from ..physics.scales import characteristic_scales

        dst = characteristic_scales(mass, contact_coefficient, ch.exponent, gravity)
        rm, ra = mass / ch.mass, contact_coefficient / ch.contact_coefficient
        rt, rv, rf = dst.time / src.time, dst.velocity / src.velocity, dst.force / src.force
        rd = 1.0 if diameter is None else diameter / ch.diameter

        def sc(x, r):
            return None if x is None else x * r

        chain = replace(ch, mass=mass, contact_coefficient=contact_coefficient, gravity=gravity,
                        diameter=ch.diameter * rd, top_load=ch.top_load * rf, damping=ch.damping * rm / rt
                        / ((dst.length / src.length) ** 0.5 if ch.damping_law == "viscoelastic" else 1.0),
                        wall_contact_coefficient=sc(ch.wall_contact_coefficient, ra), material=None,
                        wall_material=None)
        imps = tuple(replace(i, mass=i.mass * rm, contact_coefficient=sc(i.contact_coefficient, ra),
                             host_contact_coefficient=sc(i.host_contact_coefficient, ra),
                             diameter=sc(i.diameter, rd), material=None) for i in self.impurities)
        solver = replace(self.solver, dt=self.solver.dt if self.solver.dt == "auto" else self.solver.dt * rt)
        impulse = self.impulse.scaled(lambda x: x * rm, lambda x: x * rv, lambda x: x * ra)
        return replace(self, chain=chain, impurities=imps, impulse=impulse,
                       sensor=self.sensor.scaled(lambda x: x * rt), solver=solver, units=units,
                       layers=rescaled_layers(self.layers, lambda m: m * rm, lambda a: a * ra))

    def pristine(self) -> "Scene":
        """The same scene without impurities."""
        return replace(self, impurities=())

    def with_(self, **sections) -> "Scene":
        """Copy with sections or section fields replaced: ``scene.with_(impulse={"velocity": 0.01})`` (a numeric
        solver ``dt`` given without ``echo_tolerance`` drops the tolerance: it steers only the automatic step)."""
        changes = {}
        for name, value in sections.items():
            if isinstance(value, dict):
                if name == "solver" and value.get("dt", "auto") != "auto" and "echo_tolerance" not in value:
                    value = {**value, "echo_tolerance": None}
                value = replace(getattr(self, name), **value)
            elif name == "impurities":
                value = tuple(value)
            changes[name] = value
        return replace(self, **changes)

    # -- TOML -----------------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict) -> "Scene":
        """Build a scene from the parsed TOML mapping; unknown sections or keys are errors."""
        if not isinstance(data, dict):
            raise SceneError("a scene must be a TOML table")
        known = set(_SECTIONS) | {"impurity", "layer", "units"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise SceneError(f"unknown scene section {shown(unknown[0])} (known: {', '.join(sorted(known))})")
        units = data.get("units", "program")
        if units not in UNIT_SYSTEMS:
            raise SceneError(f'units must be "program" or "si", got {shown(units)}')
        raw_chain = data.get("chain", {})
        raw_imps = data.get("impurity", [])
        if isinstance(raw_imps, dict):
            raw_imps = [raw_imps]
        if not isinstance(raw_imps, list):
            raise SceneError("impurity must be an array of tables ([[impurity]])")
        if "chain" not in data:
            raise SceneError("a scene must have a [chain] section (at least its grains)")
        layers = layers_from_tables(data.get("layer"), raw_chain if isinstance(raw_chain, dict) else {}, units,
                                    Chain.diameter)
        if isinstance(raw_chain, dict) and raw_chain.get("material") is not None:
            raw_chain, raw_imps = apply_materials(raw_chain, raw_imps, units, Chain.diameter)
        else:
            refuse_orphan_materials(raw_chain, raw_imps)
        kwargs = {"units": units, "layers": layers}
        check_impulse_table(data.get("impulse"))
        for name, klass in _SECTIONS.items():
            if name == "chain":
                if "chain" in data:
                    kwargs[name] = build_section(klass, name, raw_chain)
            elif name in data:
                kwargs[name] = build_section(klass, name, data[name])
        kwargs["impurities"] = tuple(build_section(Impurity, f"impurity[{i}]", d) for i, d in enumerate(raw_imps))
        return cls(**kwargs)

    @classmethod
    def from_toml(cls, path) -> "Scene":
        """Read a scene file; a missing or malformed file is a :class:`SceneError`."""
        return cls.from_dict(read_toml_file(path, "scene", SceneError))

    @classmethod
    def from_toml_string(cls, text: str) -> "Scene":
        return cls.from_dict(read_toml_text(text, "scene", SceneError))

    def to_dict(self) -> dict:
        """Mapping of the TOML schema (optional fields that are unset are left out)."""
        out = {"units": self.units}
        out.update({name: dataclass_table(getattr(self, name)) for name in _SECTIONS})
        out.update(impulse=self.impulse.table(), sensor=self.sensor.table())
        if self.impurities:
            out["impurity"] = [dataclass_table(imp) for imp in self.impurities]
        if self.layers:
            out["layer"] = layer_tables(self.layers)
        if self.chain.damping_law == "dashpot":     # the default: a file without the key stays as it was
            out["chain"].pop("damping_law")
        # Materials were resolved into masses and coefficients when the scene was read: write those, so the
        # output reads back to the same scene (a material beside a mass would be a contradiction).
        for section in [out["chain"], *out.get("impurity", [])]:
            section.pop("material", None)
            section.pop("wall_material", None)
        if not (self.chain.mass_spread or self.chain.diameter_spread):   # an ordered chain's file stays as it was
            for key in ("mass_spread", "diameter_spread", "distribution", "seed"):
                out["chain"].pop(key)
        return out

    def to_toml(self) -> str:
        """The scene as TOML text (round-trips through :meth:`from_toml_string`)."""
        d = self.to_dict()
        lines = [f"units = {toml_value(d['units'])}", ""]
        for name in ("chain", "impulse", "sensor", "solver"):
            lines += toml_tables(name, d[name])
        for imp in d.get("impurity", []):
            lines += toml_tables("impurity", imp, array_item=True)
        for layer in d.get("layer", []):
            lines += toml_tables("layer", layer, array_item=True)
        return "\n".join(lines)


def paper_scene(depth: int | None = 500, velocity: float = 0.1, exponent: float = 2.5, **chain) -> Scene:
    """The founding paper's chain (N = 1000, a = 5657, g = 1) with 5 impurity grains of mass 0.5."""
    imps = (Impurity(depth=depth, count=5, mass=0.5),) if depth else ()
    return Scene(chain=Chain(exponent=exponent, **chain), impurities=imps, impulse=Impulse(velocity=velocity),
                 sensor=Sensor(duration="auto"))
