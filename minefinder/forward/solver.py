"""Solver resolution: the method, time step and duration a scene's ``"auto"`` settings stand for."""

from __future__ import annotations

import math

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

#: ``duration = "auto"``: linear round-trip time times this factor, plus a tail for the echo, in units of the
#: chain's characteristic time τ = √(L/g) (72.5 τ is 3 time units on the paper's chain).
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
