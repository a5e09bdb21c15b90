"""Solver resolution: the method, time step and duration a scene's ``"auto"`` settings stand for."""

from __future__ import annotations

import math

import numpy as np

from .. import equilibrium as eq
from ..errors import SceneError
from ..scene import Scene
from .model import ChainModel

#: Stability limit ``ω_max·dt`` of each integrator on a harmonic oscillator (see
#: tests/test_simulate_numerics.py).
STABILITY_LIMIT = {"verlet": 2.0, "gear3": 1.41, "srkn4": 5.03}
#: ``dt = "auto"`` uses this fraction of the stability limit, chosen from the accuracy-cost frontier
#: (benchmarks/results): srkn4 at 0.3 keeps the echo error below 5e-6·vᵢ while no contact opens; verlet at
#: 0.02 matches the classic dt = 2e-4 of a reference run; gear3 at 0.1 is the paper's dt ~ 1e-3.
AUTO_SAFETY = {"verlet": 0.02, "gear3": 0.1, "srkn4": 0.3}
#: Where the impulse opens contacts at the top (:meth:`ChainModel.contacts_open`), the Hertz force is only
#: C¹ there and srkn4's order drops: use this safety instead.
AUTO_SAFETY_OPENING = {"verlet": 0.02, "gear3": 0.1, "srkn4": 0.15}
#: ``dt = "auto"`` also resolves the impulse's first collision: ω_imp·dt <= this, with ω_imp the frequency
#: of the top contact under its static load plus the impulse's peak force (binds for light top grains).
IMPULSE_RESOLUTION = 0.5
AUTO_METHOD = "srkn4"
#: ``dt = "auto"`` also resolves the contact dashpot: ``λ_d·dt <= this``, with ``λ_d = 4·γ·max(1/m)`` the
#: Gershgorin bound on its fastest relaxation rate. The kernel's dashpot half-steps (implicit midpoint) are
#: stable at any step, but beyond this they stop resolving the relaxation (at ``λ_d·dt/2 > 2`` they flip sign
#: instead of decaying).
DAMPING_RESOLUTION = 1.0

#: ``duration = "auto"``: linear round-trip time times this factor, plus a tail for the echo, in units of the
#: chain's characteristic time τ = √(L/g) (72.5 τ is 3 time units on the paper's chain).
#: The impulse's peak force over the top contact's static load below which a run is refused: the kernel's
#: force change ``F(δ0+e) - F(δ0)`` then keeps fewer than ~4 significant digits (round-off of ``F(δ0)`` is
#: 1e-16 of it); measured on the paper's chain, the echo per unit impulse errs by about 1e-14 / this ratio
#: of its size (2.6e-4 at 5e-11, 3e-3 at 3e-12).
MIN_FORCE_RATIO = 1e-10
#: ``dt = "auto"``'s accuracy (echo error below 5e-6·vᵢ) was validated on chains of the paper's medium up to
#: vᵢ = 1, where the impulse's peak force is 52× the top contact's static load; beyond this ratio a run
#: carries a warning.
VALIDATED_FORCE_RATIO = 60.0
#: Below this exponent the force law is less smooth where contacts open (only C⁰ at n = 2), and the step
#: rule was not validated with contacts opening.
VALIDATED_MIN_EXPONENT = 2.5

AUTO_DURATION_FACTOR = 1.02
AUTO_DURATION_TAIL = 72.5


def resolve_solver(scene: Scene, model: ChainModel | None = None) -> tuple[str, float, float]:
    """Method name, time step and stability-limit step of a scene (``auto`` resolved).

    Parameters
    ----------
    scene : Scene
    model : ChainModel, optional
        ``scene``'s model, if already built.

    Returns
    -------
    method : str
    dt, dt_limit : float
        The step and the method's stability limit for this chain (time units).

    Raises
    ------
    SceneError
        If an explicit ``dt`` exceeds the method's stability limit.
    """
    if model is None:
        model = ChainModel.from_scene(scene)
    method = AUTO_METHOD if scene.solver.method == "auto" else scene.solver.method
    dt_limit = STABILITY_LIMIT[method] / model.max_frequency()
    if scene.solver.dt == "auto":
        dt = (AUTO_SAFETY_OPENING if model.contacts_open() else AUTO_SAFETY)[method] * dt_limit
        if method == "srkn4":
            dt = min(dt, IMPULSE_RESOLUTION / model.impulse_frequency())
        rate = damping_rate(scene, model)
        if rate > 0:
            dt = min(dt, DAMPING_RESOLUTION / rate)
        ds = scene.sensor.sample_interval
        # Below the sample interval, make it commensurate so samples fall on step ends; above it, samples
        # are interpolated (cubic Hermite, 4th order) and rounding the step down would only cost time.
        if dt < ds:
            dt = ds / math.ceil(ds / dt)
    else:
        dt = float(scene.solver.dt)
        if dt > dt_limit:
            raise SceneError(f"solver.dt = {dt:g} exceeds the stability limit {dt_limit:.4g} of method "
                             f"{method} for this scene")
    return method, dt, dt_limit


def resolve_duration(scene: Scene, model: ChainModel | None = None) -> float:
    """The recording duration (time units); ``"auto"``: until the deepest impurity's (or the wall's) echo is in."""
    if scene.sensor.duration != "auto":
        return float(scene.sensor.duration)
    if model is None:
        model = ChainModel.from_scene(scene)
    tt = model.travel_time()
    tail = AUTO_DURATION_TAIL * model.time_scale
    wall = 2.0 * tt[-1] * AUTO_DURATION_FACTOR + tail
    if not scene.impurities:
        return float(wall) if model.bottom == "wall" else float(2.0 * tt[-1] + tail)
    deepest = max(imp.depth for imp in scene.impurities)
    echo = 2.0 * tt[deepest - 1] * AUTO_DURATION_FACTOR + tail
    return float(min(echo, wall))



def damping_rate(scene: Scene, model: ChainModel) -> float:
    """Bound on the contact dashpot's fastest relaxation rate ``4·γ·max(1/m)`` (time⁻¹; 0 without damping)."""
    gamma = float(scene.chain.damping)
    return 4.0 * gamma * float(np.max(1.0 / model.masses)) if gamma > 0 else 0.0



def force_ratio(model: ChainModel) -> float:
    """The impulse's peak force over the static load of the top contact (inf without a static load)."""
    f_imp = eq.impulse_force(model.impulse_velocity, float(model.masses[0]), float(model.contact_coefficients[0]),
                             model.exponent)
    static = float(model.loads[0])
    return f_imp / static if static > 0 else math.inf


def check_resolvable(model: ChainModel) -> None:
    """Refuse an impulse too weak for double precision to resolve its force change (see :data:`MIN_FORCE_RATIO`).

    Raises
    ------
    SceneError
        With the smallest impulse that is resolved; the chain responds linearly at such impulses, so a
        larger one's signal scaled by the ratio of impulses stands in for it.
    """
    r = force_ratio(model)
    if r >= MIN_FORCE_RATIO:
        return
    # f_imp grows as vᵢ**(2p/n) (all the impulse's energy in one contact)
    vi_min = model.impulse_velocity * (MIN_FORCE_RATIO / r) ** (model.exponent / (2.0 * model.p))
    raise SceneError(f"impulse.velocity = {model.impulse_velocity:.3g} is too weak to simulate: its peak force is "
                     f"{r:.2g} of the top contact's static load, and below {MIN_FORCE_RATIO:g} the force change is "
                     f"lost to floating-point round-off; the chain responds linearly there, so simulate "
                     f"impulse.velocity >= {vi_min:.2g} and scale the signal by the ratio of impulses")


def regime_warnings(scene: Scene, model: ChainModel, method: str) -> list[str]:
    """Why ``dt = "auto"``'s accuracy (echo error below 5e-6·vᵢ) is not established for ``scene`` (empty:
    the scene lies in the validated regime, or its step was given explicitly).
    """
    if scene.solver.dt != "auto":
        return []
    out = []
    r = force_ratio(model)
    hint = "; check with a smaller solver.dt"
    if r > VALIDATED_FORCE_RATIO:
        what = "no static load" if math.isinf(r) else f"{r:.3g}× its static load"
        out.append(f"the impulse's peak force on the top contact is {what}: the automatic step was validated "
                   f"up to {VALIDATED_FORCE_RATIO:g}× (contacts open and the integrator's order drops){hint}")
    elif model.exponent < VALIDATED_MIN_EXPONENT and model.contacts_open():
        out.append(f"chain.exponent = {model.exponent:g} with contacts opening: the force law is not smooth "
                   f"enough there for the automatic step's validated accuracy (n >= {VALIDATED_MIN_EXPONENT:g})"
                   f"{hint}")
    if model.grains == 1:
        out.append("a single grain bounces off the wall (its contact opens): the automatic step was validated "
                   f"on chains{hint}")
    if scene.chain.damping > 0:
        out.append("chain.damping: the dashpot is integrated to second order in dt, and the automatic step's "
                   f"error bound (5e-6·vᵢ on the echo) was validated without damping{hint}")
    return out
