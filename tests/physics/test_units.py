"""Tests of minefinder.physics.units and minefinder.physics.materials.

The central test, :func:`test_dimensionless_traces_agree_across_unit_systems`, proves the exact
scaling of the gravitationally loaded power-law chain: a small chain integrated in physical units in
three different (m, a, g) systems with equal n, mass ratios, N and v_i / V gives the same
dimensionless top-grain velocity trace to ~1e-10.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from minefinder.base.errors import MinefinderError, SceneError
from minefinder.physics.materials import (ALIASES, MATERIALS, Material, effective_modulus, effective_radius,
                                          get_material, hertz_coefficient, hertz_coefficient_wall,
                                          implied_youngs_modulus, material_names, sphere_mass)
from minefinder.physics.units import (KINDS, PROGRAM, SI, Scales, UnitSystem, characteristic_scales, convert,
                                      from_dimensionless, to_dimensionless)

HERTZ = 2.5
PAPER_A = 5657.0  # program units, Hong & Kim
PAPER_DIAMETER = 100.0  # program units (1 mm)
PAPER_MASS = 1.0  # program units (2.36e-5 kg)

# ---------------------------------------------------------------------------------------------
# A tiny, self-contained velocity-Verlet chain (deliberately independent of minefinder's solver)
# ---------------------------------------------------------------------------------------------


def _static_overlaps(masses: np.ndarray, a: float, n: float, g: float) -> np.ndarray:
    """Overlaps of the N contacts (N-1 grain-grain, then the wall) at rest: F(d0_i) = g sum_{j<=i} m_j."""
    return (g * np.cumsum(masses) / (n * a)) ** (1.0 / (n - 1.0))


def _accelerations(u: np.ndarray, masses, delta0, a, n, g) -> np.ndarray:
    """Downward accelerations for downward displacements ``u`` from the static state."""
    delta = delta0.copy()
    delta[:-1] += u[:-1] - u[1:]  # contact below grain i, with grain i+1
    delta[-1] += u[-1]  # the wall under the last grain, same law
    f = n * a * np.maximum(delta, 0.0) ** (n - 1.0)  # repulsive contact forces
    force = masses * g - f  # gravity down, contact below pushes up
    force[1:] += f[:-1]  # contact above pushes down
    return force / masses


def _top_velocity_trace(masses, a, n, g, v_top, dt, n_steps) -> np.ndarray:
    """Integrate the chain from rest in static equilibrium with the top grain kicked down at ``v_top``.

    Returns the top grain's velocity at steps 0..n_steps (downward positive).
    """
    masses = np.asarray(masses, dtype=float)
    delta0 = _static_overlaps(masses, a, n, g)
    u = np.zeros_like(masses)
    v = np.zeros_like(masses)
    v[0] = v_top
    acc = _accelerations(u, masses, delta0, a, n, g)
    # the static state really is static
    assert np.max(np.abs(acc)) < 1e-12 * g
    trace = np.empty(n_steps + 1)
    trace[0] = v[0]
    for k in range(1, n_steps + 1):
        v += 0.5 * dt * acc
        u += dt * v
        acc = _accelerations(u, masses, delta0, a, n, g)
        v += 0.5 * dt * acc
        trace[k] = v[0]
    return trace


N_GRAINS = 20
MASS_RATIOS = np.ones(N_GRAINS)
MASS_RATIOS[10:13] = 0.5  # a light "buried object": mass ratios must be preserved, not just m
STEP = 0.005  # dimensionless time step, h = dt / tau
N_STEPS = 12_000  # 60 tau: the pulse reaches the wall and comes back to the top


def _dimensionless_trace(m, a, n, g, v_over_V):
    sc = characteristic_scales(mass=m, contact_coefficient=a, exponent=n, gravity=g)
    trace = _top_velocity_trace(
        MASS_RATIOS * m, a, n, g, v_top=v_over_V * sc.velocity, dt=STEP * sc.time, n_steps=N_STEPS
    )
    return to_dimensionless(trace, "velocity", sc), sc


def _systems():
    """Three physically different (m, a, g) chains, all Hertzian, in three unit conventions."""
    # (1) the paper's chain in program units, g = 1 as the paper rounds it
    paper = (PAPER_MASS, PAPER_A, HERTZ, 1.0)
    # (2) the same numbers expressed in SI through PROGRAM (g = 1 program unit = 9.799 m/s^2)
    paper_si = (
        PROGRAM.to_si(PAPER_MASS, "mass"),
        PROGRAM.to_si(PAPER_A, "contact_coefficient", exponent=HERTZ),
        HERTZ,
        PROGRAM.to_si(1.0, "acceleration"),
    )
    # (3) a different physical chain: 3 mm steel beads on a steel wall, SI, g = 9.81 m/s^2
    d = 3e-3
    steel = (sphere_mass("steel", d), hertz_coefficient("steel", d, "steel", d), HERTZ, 9.81)
    return {"paper/program": paper, "paper/SI": paper_si, "steel-3mm/SI": steel}


def test_dimensionless_traces_agree_across_unit_systems():
    sc_paper = characteristic_scales(PAPER_MASS, PAPER_A, HERTZ, 1.0)
    v_over_V = 0.1 / sc_paper.velocity  # the paper's impulse v_i = 0.1 program units
    traces = {}
    for name, (m, a, n, g) in _systems().items():
        traces[name], sc = _dimensionless_trace(m, a, n, g, v_over_V)
        print(
            f"\n[scaling] {name:14s} m={m:.4g} a={a:.4g} g={g:.4g}: "
            f"L={sc.length:.4g} tau={sc.time:.4g} V={sc.velocity:.4g}"
        )
    ref = traces["paper/program"]
    # the pulse did something non-trivial: the top grain stopped/reversed after the kick
    assert ref[0] == pytest.approx(v_over_V)
    assert ref.min() < 0.0
    for name, tr in traces.items():
        diff = float(np.max(np.abs(tr - ref)))
        print(f"[scaling] max |v/V - v/V(paper)| for {name}: {diff:.2e}")
        assert diff < 1e-10, name

    # control: the agreement is not vacuous -- a 10 % different v_i/V changes the trace visibly
    other, _ = _dimensionless_trace(PAPER_MASS, PAPER_A, HERTZ, 1.0, 1.1 * v_over_V)
    assert np.max(np.abs(other / 1.1 - ref)) > 1e-3


def test_scaling_breaks_if_exponent_differs():
    """The dimensionless dynamics depend on n: equal v_i/V with n = 2 and n = 5/2 must differ."""
    a, _ = _dimensionless_trace(1.0, 5657.0, 2.5, 1.0, 1.0)
    b, _ = _dimensionless_trace(1.0, 5657.0, 2.0, 1.0, 1.0)
    assert np.max(np.abs(a - b)) > 1e-2


# ---------------------------------------------------------------------------------------------
# UnitSystem
# ---------------------------------------------------------------------------------------------


def test_program_units_derived_values():
    assert PROGRAM.length_m == 1e-5 and PROGRAM.mass_kg == 2.36e-5 and PROGRAM.time_s == 1.0102e-3
    assert PROGRAM.velocity_m_s == pytest.approx(1e-5 / 1.0102e-3, rel=1e-15)
    assert PROGRAM.acceleration_m_s2 == pytest.approx(1e-5 / 1.0102e-3**2, rel=1e-15)
    assert PROGRAM.force_N == pytest.approx(2.36e-5 * 1e-5 / 1.0102e-3**2, rel=1e-15)
    assert PROGRAM.energy_J == pytest.approx(2.36e-5 * 1e-10 / 1.0102e-3**2, rel=1e-15)
    # g = 9.81 m/s^2 is ~1.001 program units: close to, but not forced to, 1
    g = PROGRAM.from_si(9.81, "acceleration")
    assert g == pytest.approx(1.00111, abs=1e-5)
    assert PROGRAM.standard_gravity == pytest.approx(9.80665 * 1.0102e-3**2 / 1e-5, rel=1e-14)
    assert SI.to_si(3.5, "force") == 3.5 and SI.from_si(2.0, "contact_coefficient:2.5") == 2.0


@pytest.mark.parametrize("kind", ["length", "mass", "time", "velocity", "acceleration", "force",
                                  "energy", "density", "pressure"])
def test_round_trip_and_dimensions(kind):
    x = np.array([0.0, 1.0, 3.25, 1e6])
    assert np.allclose(PROGRAM.from_si(PROGRAM.to_si(x, kind), kind), x, rtol=1e-15, atol=0)
    assert isinstance(PROGRAM.to_si(2.0, kind), float)
    assert isinstance(PROGRAM.to_si([1.0, 2.0], kind), np.ndarray)


def test_derived_kinds_are_consistent():
    u = UnitSystem(0.3, 7.0, 0.02)
    L, M, T = u.length_m, u.mass_kg, u.time_s
    assert u.factor("velocity") == pytest.approx(L / T)
    assert u.factor("acceleration") == pytest.approx(L / T**2)
    assert u.factor("force") == pytest.approx(M * L / T**2)
    assert u.factor("energy") == pytest.approx(u.factor("force") * L)
    assert u.factor("density") == pytest.approx(M / L**3)
    assert u.factor("pressure") == pytest.approx(u.factor("force") / L**2)


@pytest.mark.parametrize("n", [2.0, 2.5, 3.0, 4.0 / 3.0])
def test_contact_coefficient_conversion_preserves_the_force_law(n):
    """F = n a delta**(n-1) evaluated in program units and then converted equals the SI evaluation."""
    a_prog, delta_prog = 5657.0, 0.37
    a_si = PROGRAM.to_si(a_prog, "contact_coefficient", exponent=n)
    assert a_si == PROGRAM.to_si(a_prog, f"contact_coefficient:{n!r}")
    assert PROGRAM.factor("contact_coefficient", exponent=n) == pytest.approx(
        PROGRAM.energy_J / PROGRAM.length_m**n, rel=1e-14
    )
    f_prog = n * a_prog * delta_prog ** (n - 1)
    f_si = n * a_si * PROGRAM.to_si(delta_prog, "length") ** (n - 1)
    assert PROGRAM.to_si(f_prog, "force") == pytest.approx(f_si, rel=1e-13)
    # and the energy a delta**n
    e_si = a_si * PROGRAM.to_si(delta_prog, "length") ** n
    assert PROGRAM.to_si(a_prog * delta_prog**n, "energy") == pytest.approx(e_si, rel=1e-13)
    assert PROGRAM.from_si(a_si, "contact_coefficient", exponent=n) == pytest.approx(a_prog, rel=1e-14)


def test_convert_between_systems():
    cgs = UnitSystem(1e-2, 1e-3, 1.0)
    assert convert(1.0, "force", SI, cgs) == pytest.approx(1e5)  # 1 N = 1e5 dyn
    assert convert(1.0, "energy", SI, cgs) == pytest.approx(1e7)  # 1 J = 1e7 erg
    a = convert(5657.0, "contact_coefficient", PROGRAM, SI, exponent=2.5)
    assert a == pytest.approx(PROGRAM.to_si(5657.0, "contact_coefficient:2.5"))


@pytest.mark.parametrize(
    "kind, kwargs",
    [
        ("furlong", {}),
        ("contact_coefficient", {}),
        ("contact_coefficient:1", {}),
        ("contact_coefficient:x", {}),
        ("contact_coefficient:2.5", {"exponent": 2.0}),
        ("length", {"exponent": 2.5}),
        ("length:2", {}),
        (3, {}),
    ],
)
def test_bad_kinds_raise_scene_error(kind, kwargs):
    with pytest.raises(SceneError):
        PROGRAM.to_si(1.0, kind, **kwargs)


def test_kinds_listed_in_error_message():
    with pytest.raises(SceneError) as err:
        SI.from_si(1.0, "speed")
    for kind in KINDS:
        assert kind in str(err.value)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan, "x", None])
def test_unit_system_rejects_bad_units(bad):
    with pytest.raises(SceneError):
        UnitSystem(bad, 1.0, 1.0)
    with pytest.raises(MinefinderError):
        UnitSystem(1.0, 1.0, bad)


def test_unit_system_is_frozen():
    with pytest.raises(AttributeError):
        PROGRAM.length_m = 1.0  # type: ignore[misc]


# ---------------------------------------------------------------------------------------------
# Characteristic scales
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1.5, 2.0, 2.5, 3.0])
def test_characteristic_scale_definitions(n):
    m, a, g = 0.7, 1234.0, 3.3
    sc = characteristic_scales(m, a, n, g)
    assert isinstance(sc, Scales)
    assert n * a * sc.length ** (n - 1) == pytest.approx(m * g, rel=1e-13)  # F(L) = m g
    assert sc.time == pytest.approx(math.sqrt(sc.length / g), rel=1e-15)
    assert sc.velocity == pytest.approx(math.sqrt(g * sc.length), rel=1e-15)
    assert sc.velocity == pytest.approx(sc.length / sc.time, rel=1e-14)
    assert sc.force == pytest.approx(m * g) and sc.energy == pytest.approx(m * g * sc.length)
    assert sc.length / sc.time**2 == pytest.approx(g, rel=1e-14)


def test_scales_are_unit_covariant():
    """Scales computed in program units and converted equal the scales computed in SI."""
    sc_p = characteristic_scales(PAPER_MASS, PAPER_A, HERTZ, 1.0)
    sc_si = characteristic_scales(
        PROGRAM.to_si(PAPER_MASS, "mass"),
        PROGRAM.to_si(PAPER_A, "contact_coefficient", exponent=HERTZ),
        HERTZ,
        PROGRAM.to_si(1.0, "acceleration"),
    )
    for kind in ("length", "time", "velocity", "force", "energy"):
        assert PROGRAM.to_si(sc_p.scale(kind), kind) == pytest.approx(sc_si.scale(kind), rel=1e-13)
    # the paper's numbers: L ~ 1.7e-3 program units = 17 nm, V ~ 0.041 program units = 0.41 mm/s
    assert sc_p.length == pytest.approx(1.710e-3, rel=1e-3)
    assert sc_p.velocity == pytest.approx(0.04135, rel=1e-3)


def test_to_from_dimensionless_round_trip():
    sc = characteristic_scales(2.0, 50.0, 2.5, 9.81)
    x = np.linspace(0.0, 5.0, 7)
    for kind in ("length", "time", "velocity", "acceleration", "force", "energy", "mass"):
        y = to_dimensionless(x, kind, sc)
        assert np.allclose(from_dimensionless(y, kind, sc), x, rtol=1e-15, atol=0)
        assert to_dimensionless(sc.scale(kind), kind, sc) == pytest.approx(1.0)
    assert to_dimensionless(9.81, "acceleration", sc) == pytest.approx(1.0)
    with pytest.raises(SceneError):
        to_dimensionless(1.0, "depth", sc)


@pytest.mark.parametrize(
    "args",
    [(0.0, 1.0, 2.5, 1.0), (1.0, -1.0, 2.5, 1.0), (1.0, 1.0, 1.0, 1.0), (1.0, 1.0, 0.5, 1.0),
     (1.0, 1.0, 2.5, 0.0), (1.0, 1.0, 2.5, math.nan), (1.0, 1.0, "n", 1.0)],
)
def test_characteristic_scales_reject_bad_input(args):
    with pytest.raises(SceneError):
        characteristic_scales(*args)


# ---------------------------------------------------------------------------------------------
# Materials
# ---------------------------------------------------------------------------------------------


def test_material_table_complete_and_sourced():
    assert set(material_names()) == {
        "steel", "glass", "brass", "ptfe", "nylon", "aluminium", "tungsten_carbide",
    }
    for name, mat in MATERIALS.items():
        assert mat.name == name
        assert mat.source.strip()
        assert 500 < mat.density_kg_m3 < 20_000
        assert 1e8 < mat.youngs_modulus_pa < 1e12
        assert 0.0 < mat.poisson_ratio < 0.5
    assert get_material("steel").density_kg_m3 == pytest.approx(7810, rel=0.01)


@pytest.mark.parametrize(
    "alias, canonical",
    [("STEEL", "steel"), ("Chrome Steel", "steel"), ("teflon", "ptfe"), ("PTFE", "ptfe"),
     ("aluminum", "aluminium"), ("Aluminium", "aluminium"), ("wc", "tungsten_carbide"),
     ("Tungsten Carbide", "tungsten_carbide"), ("tungsten-carbide", "tungsten_carbide"),
     ("Nylon 6/6", "nylon"), ("soda-lime glass", "glass"), (" Brass ", "brass")],
)
def test_get_material_aliases(alias, canonical):
    assert get_material(alias) is MATERIALS[canonical]


def test_every_alias_resolves():
    for alias, canonical in ALIASES.items():
        assert get_material(alias) is MATERIALS[canonical]


def test_unknown_material_lists_names_on_one_line():
    with pytest.raises(SceneError) as err:
        get_material("unobtainium")
    msg = str(err.value)
    assert "\n" not in msg and "unobtainium" in msg
    for name in MATERIALS:
        assert name in msg
    with pytest.raises(SceneError):
        get_material(42)  # type: ignore[arg-type]


def test_material_passthrough_and_validation():
    custom = Material("custom", 1000.0, 1e9, 0.3, "test")
    assert get_material(custom) is custom
    with pytest.raises(SceneError):
        Material("bad", -1.0, 1e9, 0.3, "test")
    with pytest.raises(SceneError):
        Material("bad", 1000.0, 1e9, 0.5, "test")


def test_sphere_mass():
    assert sphere_mass("steel", 1e-3) == pytest.approx(7810 * math.pi / 6 * 1e-9, rel=1e-14)
    assert sphere_mass("glass", 2e-3) == pytest.approx(8 * sphere_mass("glass", 1e-3), rel=1e-14)
    for bad in (0.0, -1e-3, math.inf, "x"):
        with pytest.raises(SceneError):
            sphere_mass("steel", bad)


PAIRS = [("steel", 1e-3, "steel", 1e-3), ("steel", 2e-3, "ptfe", 5e-3), ("glass", 1e-3, "brass", 3e-3),
         ("nylon", 4e-3, "wc", 1e-3), ("aluminium", 6e-3, "aluminium", 6e-3)]


@pytest.mark.parametrize("m1, d1, m2, d2", PAIRS)
def test_hertz_coefficient_matches_textbook_hertz(m1, d1, m2, d2):
    """(5/2) a from Eq. (2)-(3) equals (4/3) E* sqrt(R*) of F = (4/3) E* sqrt(R*) delta^(3/2)."""
    a = hertz_coefficient(m1, d1, m2, d2)
    p, q = get_material(m1), get_material(m2)
    e_star = 1.0 / ((1 - p.poisson_ratio**2) / p.youngs_modulus_pa + (1 - q.poisson_ratio**2) / q.youngs_modulus_pa)
    r1, r2 = d1 / 2, d2 / 2
    r_star = r1 * r2 / (r1 + r2)
    assert 2.5 * a == pytest.approx(4.0 / 3.0 * e_star * math.sqrt(r_star), rel=1e-13)
    # the literal Eq. (2)-(3)
    big_d = 0.75 * (1 / e_star)
    assert a == pytest.approx(2 / (5 * big_d) * math.sqrt(r1 * r2 / (r1 + r2)), rel=1e-13)
    assert effective_modulus(m1, m2) == pytest.approx(e_star, rel=1e-14)
    assert effective_radius(d1, d2) == pytest.approx(r_star, rel=1e-14)
    # symmetric, and the force derivative of the energy is the Hertz force
    assert hertz_coefficient(m2, d2, m1, d1) == pytest.approx(a, rel=1e-14)
    delta, h = 1e-7, 1e-12
    force_numeric = (a * (delta + h) ** 2.5 - a * (delta - h) ** 2.5) / (2 * h)
    assert force_numeric == pytest.approx(4 / 3 * e_star * math.sqrt(r_star) * delta**1.5, rel=1e-6)


def test_hertz_coefficient_wall_is_infinite_radius_limit():
    a_wall = hertz_coefficient_wall("glass", 2e-3, "steel")
    e_star = effective_modulus("glass", "steel")
    assert 2.5 * a_wall == pytest.approx(4 / 3 * e_star * math.sqrt(1e-3), rel=1e-13)
    assert hertz_coefficient("glass", 2e-3, "steel", 1e6) == pytest.approx(a_wall, rel=1e-8)
    assert hertz_coefficient("glass", 2e-3, "steel", math.inf) == a_wall
    # a flat wall is stiffer than an equal sphere: R* = R vs R/2
    assert a_wall / hertz_coefficient("glass", 2e-3, "steel", 2e-3) == pytest.approx(math.sqrt(2))


def test_paper_coefficient_implied_material():
    """What material is the paper's a = 5657 (d = 100, m = 1, program units)?  Report, no verdict."""
    d_m = PROGRAM.to_si(PAPER_DIAMETER, "length")
    m_kg = PROGRAM.to_si(PAPER_MASS, "mass")
    a_si = PROGRAM.to_si(PAPER_A, "contact_coefficient", exponent=HERTZ)
    assert d_m == pytest.approx(1e-3) and m_kg == pytest.approx(2.36e-5)
    rho = m_kg / (math.pi / 6 * d_m**3)
    nu = 0.3
    e_sphere = implied_youngs_modulus(a_si, d_m, nu)
    e_star = 15 / 8 * a_si / math.sqrt(d_m / 4)
    # round trip: a material with that modulus reproduces a = 5657 program units
    mat = Material("implied", rho, e_sphere, nu, "implied by Hong & Kim's a = 5657")
    a_back = PROGRAM.from_si(hertz_coefficient(mat, d_m, mat, d_m), "contact_coefficient", exponent=HERTZ)
    assert a_back == pytest.approx(PAPER_A, rel=1e-12)
    assert e_sphere == pytest.approx(2 * (1 - nu**2) * e_star, rel=1e-14)
    # if "diameter 100" were really the *radius* (d = 2 mm)
    e_if_radius = implied_youngs_modulus(a_si, 2 * d_m, nu)
    rho_if_radius = m_kg / (math.pi / 6 * (2 * d_m) ** 3)
    # and what steel 1 mm beads would give in program units
    a_steel = PROGRAM.from_si(hertz_coefficient("steel", d_m, "steel", d_m), "contact_coefficient", exponent=HERTZ)
    m_steel = PROGRAM.from_si(sphere_mass("steel", d_m), "mass")
    print(
        f"\n[paper a] a = {PAPER_A:g} program units = {a_si:.5g} J/m^2.5; d = 1 mm, m = 2.36e-5 kg"
        f"\n[paper a] implied E* = {e_star:.4g} Pa; E = {e_sphere:.4g} Pa for nu = {nu};"
        f" density = {rho:.5g} kg/m^3"
        f"\n[paper a] (if d = 2 mm: E = {e_if_radius:.4g} Pa, density = {rho_if_radius:.5g} kg/m^3)"
        f"\n[paper a] steel 1 mm beads would be a = {a_steel:.5g}, m = {m_steel:.4g} program units"
    )
