"""LAMMPS input decks of a scene: the same chain, impulse and record for LAMMPS's GRANULAR package.

:func:`lammps_deck` maps a :class:`~minefinder.scene.Scene` onto one self-contained LAMMPS input script
(``in.chain``: no data file, so ``lmp -in deck/in.chain`` runs from any folder) that builds the chain at its
static equilibrium, kicks grain 1 and prints grain 1's vertical velocity at the scene's sample interval into a
``fix print`` file, which :func:`minefinder.io.read_signal` reads back as a record.

The mapping (every constant follows from the scene; nothing is fitted)
----------------------------------------------------------------------
* **Units.** A scene in program units becomes ``units lj``, one in SI ``units si``: both are consistent
  mechanical systems (force = mass·length/time²), so every number is written as the scene has it.
* **Geometry.** Grain k (1-based, grain 1 on top) is LAMMPS atom k, a sphere of the scene's diameter on the
  vertical axis ``x = y = 0``; the wall is the plane ``z = 0`` (``fix wall/gran``, a sphere on a flat wall:
  ``R_eff = R_N``, ``m_eff = m_N``). Every lateral force is exactly zero, so the column stays one-dimensional.
* **Hertz contacts.** minefinder's force is ``F = n·a·δ^(n-1)`` (potential ``a·δ^n``). LAMMPS's ``pair_style
  granular`` ``hertz`` normal model is ``F = k_n·a_c·δ`` with contact radius ``a_c = √(R_eff·δ)`` and
  ``R_eff = R_i·R_j/(R_i + R_j)``, i.e. ``F = k_n·√R_eff·δ^(3/2)``. The two agree at every overlap exactly when
  ``n - 1 = 3/2`` and ``k_n = n·a/√R_eff = (5/2)·a/√R_eff`` (:func:`hertz_stiffness`); any other exponent has
  no LAMMPS counterpart and is refused. The diameters only set ``R_eff`` and the geometry: the dynamics depend
  on ``k_n·√R_eff = n·a`` alone, as in minefinder.
* **Damping.** LAMMPS's normal damping force is ``-η_n·v_nr`` with ``v_nr = (v_i - v_j)·n̂_ij`` and
  ``n̂_ij = (x_i - x_j)/r``; since ``dδ/dt = -dr/dt = -v_nr`` it is ``η_n·dδ/dt``. minefinder's dashpot
  ``γ·dδ/dt`` (closed contacts only, never clipped) is ``damping velocity`` (``η_n = η_n0``) with
  ``η_n0 = γ``. The viscoelastic (Kuwabara–Kono) law ``η·δ^½·dδ/dt``, total force ≥ 0, is ``damping
  viscoelastic`` (``η_n = η_n0·m_eff·a_c = η_n0·m_eff·√R_eff·δ^½``, ``m_eff = m_i·m_j/(m_i + m_j)``) with
  ``η_n0 = η/(m_eff·√R_eff)`` (:func:`viscoelastic_coefficient`) and ``limit_damping`` (the total never
  pulls). Tangential forces are off (``linear_nohistory 0 0``): nothing moves sideways.
* **Per-contact constants.** Impurities (their mass, diameter and contact coefficients) become atom types;
  ``pair_coeff I J`` carries each contact's ``k_n`` and ``η_n0``. Grains of one mass and diameter share a type
  when every contact between two types has one set of constants, else the type also tells the contacts above
  and below apart, else every grain is its own type (at most :data:`MAX_TYPES`).
* **Static equilibrium.** The grains start at minefinder's static overlaps (gravity ``fix gravity``, a top load
  ``fix addforce`` on grain 1), so no settling run is needed: at rest every net force is zero to round-off.
* **Impulse.** Grain 1 starts at ``vz = -impulse.velocity`` (down). A striker (``impulse.striker_mass``,
  ``striker_speed``) is instead one more atom, number N + 1, touching grain 1 at zero overlap from above and
  moving down at the striker's speed, with ``impulse.striker_contact_coefficient`` (default: the chain's), the
  chain's damping and its own weight (``fix gravity`` acts on every atom); grain 1 then starts at rest.
* **Sensor.** The record is grain 1's velocity itself: a sensor response, delay or gain of the scene is for the
  record to be passed through afterwards, not part of the deck.
* **Step and record.** LAMMPS integrates with velocity Verlet (``fix nve/sphere``); the step is
  :data:`VERLET_FRACTION` of Verlet's stability limit ``2/ω_max`` (the scene's fastest linear frequency under
  the impulse, :meth:`ChainModel.max_frequency`, or a striker's contact under the striker's energy if that is
  faster), shortened to divide the sample interval. The run is as long
  as the scene's record (its duration, ``"auto"`` resolved as :func:`minefinder.forward.solver.resolve_duration`
  does); ``fix print`` writes ``step time vz1 [vzK ...]`` every sample interval, from step 0 on, at full
  precision. ``vz`` is positive upward, minefinder's sign: the record needs no flip.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..base.atomic import atomic_paths, check_output_folder
from ..base.errors import LimitError, OutputError, SceneError
from ..base.limits import size_text
from ..base.validate import number, shown
from ..forward.budget import BYTES_PER_GRAIN, current_limits
from ..forward.model import ChainModel
from ..physics import equilibrium as eq
from ..forward.solver import STABILITY_LIMIT, resolve_duration
from ..scene.schema import Scene

__all__ = ["DECK_NAME", "RECORD_NAME", "LAMMPS_UNITS", "MAX_TYPES", "VERLET_FRACTION", "LammpsDeck",
           "hertz_stiffness", "viscoelastic_coefficient", "lammps_deck", "write_deck"]

#: The input script's file name in the deck folder, and the record's default file name (a LAMMPS variable).
DECK_NAME = "in.chain"
RECORD_NAME = "record.txt"
#: LAMMPS ``units`` of each scene unit system.
LAMMPS_UNITS = {"program": "lj", "si": "si"}
#: Most atom types a deck uses (LAMMPS keeps a contact model per pair of types).
MAX_TYPES = 100
#: The step as a fraction of velocity Verlet's stability limit ``2/ω_max``: the surface record then agrees with
#: minefinder's converged one to well within 1 % of an echo's amplitude (tests/io/test_lammps_crosscheck.py).
VERLET_FRACTION = 0.02
#: Bytes per grain of making a deck: the model's arrays, and the script's line as a string, in the list of lines
#: and in the joined text.
DECK_BYTES_PER_GRAIN = BYTES_PER_GRAIN + 320
#: The exponent of LAMMPS's Hertz normal force (``F ∝ δ^(3/2)``) as minefinder's potential exponent ``n``.
HERTZ_EXPONENT = 2.5
#: The record's title line; :mod:`minefinder.io.lammps_record` recognises it and reads the units from it.
RECORD_TITLE = "# LAMMPS fix print (minefinder deck): {columns}; units {units}"


def hertz_stiffness(contact_coefficient, exponent: float, reff):
    """LAMMPS ``hertz`` constant ``k_n`` of a minefinder contact: ``n·a/√R_eff`` (see the module docstring).

    Parameters
    ----------
    contact_coefficient : float or ndarray
        ``a`` of the contact (force law ``n·a·δ^(n-1)``), scene units.
    exponent : float
        ``n``; only 5/2 has a LAMMPS counterpart.
    reff : float or ndarray
        Effective radius ``R_i·R_j/(R_i + R_j)`` (``R_i`` at the wall), length units.

    Returns
    -------
    float or ndarray
        ``k_n`` (force/length² units), such that ``k_n·√(R_eff·δ)·δ = n·a·δ^(n-1)`` for every ``δ``.

    Raises
    ------
    SceneError
        If ``exponent`` is not 5/2.
    """
    if exponent != HERTZ_EXPONENT:
        raise SceneError(f"chain.exponent = {exponent:g} has no LAMMPS counterpart: LAMMPS's Hertz force grows as "
                         f"δ^(3/2), which is minefinder's law for exponent {HERTZ_EXPONENT:g} only")
    return exponent * np.asarray(contact_coefficient, dtype=float) / np.sqrt(reff)


def viscoelastic_coefficient(eta, meff, reff):
    """LAMMPS ``damping viscoelastic`` constant ``η_n0 = η/(m_eff·√R_eff)`` of minefinder's ``η·δ^½·dδ/dt``.

    Parameters
    ----------
    eta : float
        ``chain.damping`` under ``damping_law = "viscoelastic"`` (force·time/length^(3/2)).
    meff, reff : float or ndarray
        Effective mass and radius of the contact (``m_i``, ``R_i`` at the wall).

    Returns
    -------
    float or ndarray
        ``η_n0`` such that ``η_n0·m_eff·√(R_eff·δ) = η·δ^½``.
    """
    return eta / (np.asarray(meff, dtype=float) * np.sqrt(reff))


@dataclass(frozen=True)
class LammpsDeck:
    """A scene's LAMMPS input script and the constants it was made of.

    Attributes
    ----------
    text : str
        The input script (:data:`DECK_NAME`).
    units : {"lj", "si"}
        LAMMPS units (:data:`LAMMPS_UNITS`); the record's time and velocity are in the scene's units.
    dt : float
        LAMMPS timestep (scene time units).
    steps, sample_every : int
        Run length in steps, and steps between two printed samples (``sample_every·dt`` is the sample interval).
    atoms, types : int
        Number of atoms (grains, plus a striker) and atom types.
    grain_types : ndarray of int, shape (N,)
        The type of each grain (1-based types, grain 1 first).
    pair_constants : tuple of (int, int, float, float)
        ``(I, J, k_n, η_n0)`` of every pair of types that touch, ``I <= J``.
    wall_constants : tuple of (float, float) or None
        ``(k_n, η_n0)`` of the wall contact; None for a free bottom.
    damping_model : {"velocity", "viscoelastic"}
        LAMMPS's damping model (``velocity`` with ``η_n0 = 0`` for an elastic chain).
    columns : tuple of str
        The printed columns: ``step``, ``time``, ``vz1`` and ``vzK`` of every other sensor grain K.
    """

    text: str
    units: str
    dt: float
    steps: int
    sample_every: int
    atoms: int
    types: int
    grain_types: np.ndarray
    pair_constants: tuple
    wall_constants: tuple | None
    damping_model: str
    columns: tuple

    def write(self, folder: str | os.PathLike[str]) -> Path:
        """Write :data:`DECK_NAME` into ``folder`` (made with its parents if missing), atomically.

        Returns
        -------
        pathlib.Path
            The input script written.

        Raises
        ------
        OutputError
            If the folder or the script cannot be written (a file where the folder should be, a link, ...).
        """
        folder = Path(os.fspath(folder))
        check_output_folder(folder, [DECK_NAME], parameter="out")
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with atomic_paths(folder / DECK_NAME) as (tmp,):
                tmp.write_text(self.text, encoding="utf-8")
        except OSError as exc:
            raise OutputError(f"cannot write the LAMMPS deck into {shown(os.fspath(folder))}: "
                              f"{exc.strerror or exc}", parameter="out") from None
        return folder / DECK_NAME


def write_deck(scene: Scene, folder: str | os.PathLike[str], *, dt: float | None = None) -> tuple[LammpsDeck, Path]:
    """:func:`lammps_deck` of ``scene`` written into ``folder``; returns the deck and the script's path."""
    deck = lammps_deck(scene, dt=dt)
    return deck, deck.write(folder)


def lammps_deck(scene: Scene, *, dt: float | None = None) -> LammpsDeck:
    """The LAMMPS input script of ``scene`` (see the module docstring for every mapping).

    Parameters
    ----------
    scene : Scene
    dt : float, optional
        LAMMPS timestep (scene time units); default :data:`VERLET_FRACTION` of Verlet's stability limit. Either
        way it is shortened to divide the sample interval.

    Returns
    -------
    LammpsDeck

    Raises
    ------
    SceneError
        If the scene has no LAMMPS counterpart: an exponent other than 5/2, an unknown damping law, more than
        :data:`MAX_TYPES` distinct grains; or ``dt`` is not a positive number below the stability limit
        (``parameter="dt"``).
    LimitError
        If making the deck would take more memory than the limit in force
        (:func:`minefinder.forward.budget.current_limits`; :data:`DECK_BYTES_PER_GRAIN` per grain).
    """
    if not isinstance(scene, Scene):
        raise SceneError(f"scene must be a Scene, got {type(scene).__name__}", parameter="scene")
    ch = scene.chain
    hertz_stiffness(1.0, ch.exponent, 1.0)            # refuses another exponent before any arithmetic
    need, limit = DECK_BYTES_PER_GRAIN * ch.grains, current_limits()[0]
    if need > limit:
        raise LimitError(f"the deck of {ch.grains} grains needs about {size_text(need)} to write; limit "
                         f"{size_text(limit)}")
    law = getattr(ch, "damping_law", "dashpot")
    if law not in ("dashpot", "viscoelastic"):
        raise SceneError(f'chain.damping_law = {shown(law)} has no LAMMPS counterpart (known: "dashpot", '
                         f'"viscoelastic")')
    striker = _striker(scene)
    model = ChainModel.from_scene(scene)
    step, every, steps = _step(scene, model, dt, striker)

    masses = model.masses
    radii = 0.5 * _diameters(scene)
    coef = model.contact_coefficients
    n = ch.exponent
    gamma = float(ch.damping)
    damping_model = "viscoelastic" if law == "viscoelastic" else "velocity"

    def constants(a, m_i, m_j, r_i, r_j):
        reff = r_i if r_j is None else r_i * r_j / (r_i + r_j)
        meff = m_i if m_j is None else m_i * m_j / (m_i + m_j)
        k = float(hertz_stiffness(a, n, reff))
        if gamma == 0.0:
            return k, 0.0
        return k, float(viscoelastic_coefficient(gamma, meff, reff)) if law == "viscoelastic" else gamma

    contacts = [constants(coef[k], masses[k], masses[k + 1], radii[k], radii[k + 1])
                for k in range(model.grains - 1)]
    types, pairs = _assign_types(masses, radii, contacts)
    wall = None if ch.bottom == "free" else constants(coef[-1], masses[-1], None, radii[-1], None)
    n_types = int(types.max())
    striker_type = None
    if striker is not None:
        striker_type = n_types = n_types + 1
        r_s = 0.5 * ch.diameter
        pairs[(types[0], striker_type)] = constants(striker[2], masses[0], striker[0], radii[0], r_s)

    z = _heights(radii, model.overlaps, ch.bottom)
    sensors = [1] + [g for g in scene.sensor.grains if g != 1]
    columns = ("step", "time", *(f"vz{g}" for g in sensors))
    lines = _script(scene, model, types, z, radii, masses, pairs, wall, damping_model, law, striker, striker_type,
                    step, every, steps, columns)
    return LammpsDeck(text="\n".join(lines) + "\n", units=LAMMPS_UNITS[scene.units], dt=step, steps=steps,
                      sample_every=every, atoms=model.grains + (striker is not None), types=n_types,
                      grain_types=types, pair_constants=tuple((i, j, *pairs[(i, j)]) for i, j in sorted(pairs)),
                      wall_constants=wall, damping_model=damping_model, columns=columns)


def _striker(scene: Scene):
    """``(mass, speed, contact coefficient)`` of the scene's striker, or None (a kick of grain 1)."""
    mass = getattr(scene.impulse, "striker_mass", None)
    speed = getattr(scene.impulse, "striker_speed", None)
    if mass is None and speed is None:
        return None
    if mass is None or speed is None:
        raise SceneError("impulse.striker_mass and impulse.striker_speed go together")
    a = getattr(scene.impulse, "striker_contact_coefficient", None)
    return float(mass), float(speed), float(scene.chain.contact_coefficient if a is None else a)


def _diameters(scene: Scene) -> np.ndarray:
    """Grain diameters, shape (N,): the chain's, an impurity's own where it has one."""
    d = np.full(scene.chain.grains, float(scene.chain.diameter))
    for imp in scene.impurities:
        if imp.diameter is not None:
            d[imp.depth - 1:imp.last] = imp.diameter
    return d


def _step(scene: Scene, model: ChainModel, dt: float | None, striker) -> tuple[float, int, int]:
    """LAMMPS timestep, steps per sample and the run's steps (the scene's record: its samples at step ends).

    A striker's contact joins the fastest frequency: its stiffness under all the striker's kinetic energy."""
    omega = model.max_frequency()
    if striker is not None:
        mass, speed, a = striker
        n = scene.chain.exponent
        force = eq.impulse_force(speed, mass, a, n) + float(model.loads[0])
        k = float(eq.contact_stiffness(np.array([force]), n * a, n - 1.0)[0])
        omega = max(omega, math.sqrt(2.0 * k * (1.0 / mass + 1.0 / float(model.masses[0]))))
    limit = STABILITY_LIMIT["verlet"] / omega
    if dt is None:
        dt = VERLET_FRACTION * limit
    else:
        dt = number(dt, "dt", error=SceneError, minimum=0.0, strict_min=True, parameter="dt")
        if dt >= limit:
            raise SceneError(f"dt = {dt:g} is beyond velocity Verlet's stability limit {limit:.4g} for this scene",
                             parameter="dt")
    ds = scene.sensor.sample_interval
    every = max(1, math.ceil(ds / dt * (1.0 - 1e-12)))
    duration = resolve_duration(scene, model)
    samples = int(math.floor(duration / ds + 1e-9)) + 1
    return ds / every, every, (samples - 1) * every


def _assign_types(masses, radii, contacts):
    """Atom types of the grains, shape (N,), and ``{(I, J): (k_n, η_n0)}`` of the pairs that touch.

    Tries ever finer grain signatures until every pair of types has one set of constants: (mass, radius); with
    the constants of the contacts above and below; the grain itself.
    """
    n = masses.size
    above = [None] + contacts
    below = contacts + [None]
    keys = ([(masses[g], radii[g]) for g in range(n)],
            [(masses[g], radii[g], above[g], below[g]) for g in range(n)],
            list(range(n)))
    for signature in keys:
        index: dict = {}
        types = np.array([index.setdefault(s, len(index) + 1) for s in signature], dtype=np.int64)
        if len(index) > MAX_TYPES:
            continue
        pairs: dict = {}
        consistent = True
        for k, c in enumerate(contacts):
            key = (min(types[k], types[k + 1]), max(types[k], types[k + 1]))
            if pairs.setdefault(key, c) != c:
                consistent = False
                break
        if consistent:
            return types, {(int(i), int(j)): c for (i, j), c in pairs.items()}
    raise SceneError(f"the chain has more distinct grains and contacts than the {MAX_TYPES} LAMMPS atom types a "
                     f"deck uses (a disordered chain gives every grain its own); export an ordered chain, or one of "
                     f"at most {MAX_TYPES} grains")


def _heights(radii, overlaps, bottom: str) -> np.ndarray:
    """Heights of the grain centres above the wall at ``z = 0``, shape (N,), at the static overlaps."""
    z = np.empty(radii.size)
    z[-1] = radii[-1] - (overlaps[-1] if bottom == "wall" else 0.0)
    for k in range(radii.size - 2, -1, -1):
        z[k] = z[k + 1] + radii[k] + radii[k + 1] - overlaps[k]
    return z


def _g(x: float) -> str:
    """A number as LAMMPS reads it back to the last bit."""
    return repr(float(x))


def _coeff(k: float, eta: float, damping_model: str, clipped: bool) -> str:
    limit = " limit_damping" if clipped else ""
    return (f"hertz {_g(k)} {_g(eta)} damping {damping_model} tangential linear_nohistory 0.0 0.0{limit}")


def _script(scene, model, types, z, radii, masses, pairs, wall, damping_model, law, striker, striker_type, dt,
            every, steps, columns) -> list[str]:
    ch = scene.chain
    units = LAMMPS_UNITS[scene.units]
    clipped = law == "viscoelastic" and ch.damping > 0
    n = model.grains
    d_max = 2.0 * float(radii.max())
    top = float(z[0] + radii[0]) + (d_max if striker is not None else 0.0)
    n_types = int(types.max()) + (striker is not None)
    out = [f"# LAMMPS input deck of a minefinder {__version__} scene: {n} grains in a vertical column on "
           f"{'a wall' if ch.bottom == 'wall' else 'a free bottom'}, grain 1 on top.",
           "# Run it as it is: lmp -in in.chain (add -var record PATH to put the record elsewhere than "
           f"./{RECORD_NAME}).",
           f"# units {units}: the scene's {scene.units} units, every number as the scene has it.",
           "# Contacts F = n·a·δ^(n-1), n = 5/2: pair granular hertz k_n = n·a/√R_eff (LAMMPS: k_n·√(R_eff·δ)·δ).",
           f"# Damping: {_damping_note(ch, law)}",
           "# The grains start at minefinder's static overlaps: no settling run.",
           *_sensor_note(scene.sensor),
           f"variable record index {RECORD_NAME}",
           f"units {units}", "dimension 3", "boundary f f fm", "atom_style sphere", "atom_modify map array",
           "comm_modify vel yes", "newton off", "processors 1 1 *",
           f"region column block {_g(-d_max)} {_g(d_max)} {_g(-d_max)} {_g(d_max)} {_g(-d_max)} "
           f"{_g(top + d_max)} units box",
           f"create_box {n_types} column"]
    out += [f"create_atoms {types[g]} single 0.0 0.0 {_g(z[g])} units box" for g in range(n)]
    if striker is not None:
        r_s = 0.5 * ch.diameter
        out.append(f"create_atoms {striker_type} single 0.0 0.0 {_g(z[0] + radii[0] + r_s)} units box"
                   f"  # the striker, atom {n + 1}")
    for t in range(1, int(types.max()) + 1):
        g = int(np.argmax(types == t))
        out += [f"set type {t} diameter {_g(2.0 * radii[g])}", f"set type {t} mass {_g(masses[g])}"]
    if striker is not None:
        out += [f"set type {striker_type} diameter {_g(ch.diameter)}", f"set type {striker_type} mass {_g(striker[0])}"]
    first = next(iter(pairs.values()))
    out += ["pair_style granular", f"pair_coeff * * {_coeff(*first, damping_model, clipped)}"]
    out += [f"pair_coeff {i} {j} {_coeff(*pairs[(i, j)], damping_model, clipped)}" for i, j in sorted(pairs)]
    out += [f"neighbor {_g(0.1 * d_max)} bin", "neigh_modify delay 0 every 1 check yes"]
    if wall is not None:
        out.append(f"fix wall all wall/gran granular {_coeff(*wall, damping_model, clipped)} zplane 0.0 NULL")
    if ch.gravity > 0:
        out.append(f"fix gravity all gravity {_g(ch.gravity)} vector 0 0 -1")
    out.append("group grain1 id 1")
    if ch.top_load > 0:
        out.append(f"fix top_load grain1 addforce 0.0 0.0 {_g(-ch.top_load)}")
    if striker is None:
        out.append(f"velocity grain1 set 0.0 0.0 {_g(-scene.impulse.velocity)} units box")
    else:
        out += [f"group striker id {n + 1}", f"velocity striker set 0.0 0.0 {_g(-striker[1])} units box"]
    sensors = [c[2:] for c in columns[2:]]
    fields = " ".join(["$(step)", "$(time:%.17g)", *(f"$(vz[{g}]:%.17g)" for g in sensors)])
    title = RECORD_TITLE.format(columns=" ".join(columns), units=units)
    out += ["fix integrate all nve/sphere", f"timestep {_g(dt)}",
            f'fix record all print {every} "{fields}" file ${{record}} screen no title "{title}"',
            "thermo_style custom step time ke", f"thermo {max(1, steps // 20)}",
            f"run {steps}"]
    return out


def _sensor_note(sensor) -> list[str]:
    """A comment line when the scene's sensor is more than grain 1's velocity (its response is not in the deck)."""
    plain = (getattr(sensor, "response", None) is None and getattr(sensor, "quantity", "velocity") == "velocity"
             and not getattr(sensor, "delay", 0.0) and getattr(sensor, "gain", 1.0) == 1.0)
    return [] if plain else ["# The scene's sensor response (quantity, response, delay, gain) is not applied here: "
                             "the record is the grains' velocity itself."]


def _damping_note(ch, law: str) -> str:
    if ch.damping == 0:
        return "none (elastic chain)."
    if law == "viscoelastic":
        return ("viscoelastic η·δ^½·dδ/dt, total ≥ 0: damping viscoelastic η_n0 = η/(m_eff·√R_eff) with "
                "limit_damping.")
    return "dashpot γ·dδ/dt on closed contacts: damping velocity η_n0 = γ."
