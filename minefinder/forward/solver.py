"""Solver resolution: the method, time step and duration a scene's ``"auto"`` settings stand for."""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import SceneError
from ..scene.schema import Scene
from .model import ChainModel

#: Stability limit ``ω_max·dt`` of each integrator on a harmonic oscillator (see
#: tests/forward/test_simulate_numerics.py).
STABILITY_LIMIT = {"verlet": 2.0, "gear3": 1.41, "srkn4": 5.03}
#: ``dt = "auto"`` uses this fraction of the stability limit, chosen from the accuracy-cost frontier
#: (benchmarks/results): srkn4 at 0.3 keeps the echo error below 5e-6·vᵢ while no contact opens; verlet at
#: 0.02 matches the classic dt = 2e-4 of a reference run; gear3 at 0.1 is the paper's dt ~ 1e-3.
AUTO_SAFETY = {"verlet": 0.02, "gear3": 0.1, "srkn4": 0.3}
#: Where the impulse opens contacts at the top (:meth:`ChainModel.contacts_open`), the Hertz force is only
#: C¹ there and srkn4's order drops: use this safety instead.
AUTO_SAFETY_OPENING = {"verlet": 0.02, "gear3": 0.1, "srkn4": 0.15}
#: With a striker, whose contact starts at zero overlap (srkn4's order drops to about 2.5 there): the largest
#: error of grain 1's record / striker speed against srkn4 at 1/8 of the automatic step, over strikers of mass
#: 0.25, 1 and 8 at 0.03, 0.1 and 0.5 on a 150-grain chain of the paper's medium, was 4.3e-3 at 0.3 of the
#: stability limit, 1.4e-3 at 0.15, 3.6e-4 at 0.1 and 9.0e-6 at 0.05 (the kick's opening regime: 8.1e-6 at 0.15).
AUTO_SAFETY_STRIKER = {"verlet": 0.02, "gear3": 0.1, "srkn4": 0.05}
#: The validated accuracy of srkn4's automatic step, which ``[solver] echo_tolerance`` chooses from: per regime
#: ("normal"; "opening" where :meth:`ChainModel.contacts_open`), pairs (fraction of the stability limit, the
#: largest echo error / vᵢ measured at that fraction or any smaller one, rounded up to 2 digits). Measured by
#: :func:`minefinder.bench.run_envelope` (the accuracy-cost study's candidates, "full" profile: the paper's
#: N = 1000 chain with 5 grains of mass 0.5 at depth 200, 500 and 900; vᵢ 0.01, 0.05, 0.1, 0.3 with the
#: contacts closed, 0.5, 0.7, 1 with them opening; each against srkn4 at dt = 1.25e-4; 49 s on 2 cores).
#: Closed, every case's error grows monotonically with the fraction, at about 4th order all the way to 0.9;
#: opening, it is erratic in dt (it depends on where in a step a contact re-closes), hence the running maximum.
#: The default fractions above sit on these curves (0.3: 4.4e-6; 0.15 opening: 8.1e-6).
AUTO_ENVELOPE = {
    "normal": ((0.1, 5.5e-08), (0.125, 1.4e-07), (0.15, 2.7e-07), (0.2, 8.3e-07), (0.25, 2.1e-06),
               (0.3, 4.4e-06), (0.4, 1.4e-05), (0.5, 3.5e-05), (0.6, 7.4e-05), (0.7, 1.4e-04), (0.8, 2.4e-04),
               (0.9, 3.6e-04)),
    "opening": ((0.1, 6.0e-06), (0.125, 6.0e-06), (0.15, 8.1e-06), (0.2, 2.7e-05), (0.25, 3.2e-05),
                (0.3, 6.5e-05), (0.4, 8.5e-05), (0.5, 4.2e-04), (0.6, 4.2e-04), (0.7, 9.4e-04), (0.8, 9.4e-04),
                (0.9, 9.4e-04)),
}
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

    Notes
    -----
    ``dt = "auto"`` is :data:`AUTO_SAFETY` × the limit (:data:`AUTO_SAFETY_OPENING` where the impulse opens
    contacts, :data:`AUTO_SAFETY_STRIKER` with a striker); with ``solver.echo_tolerance`` it is instead the largest fraction of :data:`AUTO_ENVELOPE` (in the
    scene's regime) whose measured echo error is within the tolerance (:func:`tolerance_fraction`), and the
    impulse-resolution bound scales with it, so it sits where it does at the default fraction (on the validation
    chains it never binds). Then, either way, the dashpot bound and the sample-interval rounding.

    Raises
    ------
    SceneError
        If an explicit ``dt`` exceeds the method's stability limit, or ``echo_tolerance`` is below the
        smallest validated echo error of the scene's regime or given for a striker scene.
    """
    if model is None:
        model = ChainModel.from_scene(scene)
    method = AUTO_METHOD if scene.solver.method == "auto" else scene.solver.method
    dt_limit = STABILITY_LIMIT[method] / model.max_frequency()
    if scene.solver.dt == "auto":
        opening = model.contacts_open()
        safety = (AUTO_SAFETY_STRIKER if model.striker else AUTO_SAFETY_OPENING if opening else AUTO_SAFETY)[method]
        tol = scene.solver.echo_tolerance
        if tol is not None and model.striker is not None:
            raise SceneError("solver.echo_tolerance was validated for the kick only: a striker scene takes the "
                             "automatic step's own fraction (AUTO_SAFETY_STRIKER) or an explicit solver.dt")
        # Without a tolerance, fraction / safety is exactly 1: the default step is unchanged to the bit.
        fraction = safety if tol is None else tolerance_fraction(tol, "opening" if opening else "normal")
        dt = fraction * dt_limit
        if method == "srkn4":
            dt = min(dt, IMPULSE_RESOLUTION * (fraction / safety) / model.impulse_frequency())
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


def tolerance_fraction(tolerance: float, regime: str = "normal") -> float:
    """The largest fraction of the stability limit whose validated echo error is within ``tolerance``.

    Parameters
    ----------
    tolerance : float
        Echo error relative to vᵢ (dimensionless), ``solver.echo_tolerance``.
    regime : {"normal", "opening"}
        Whether the impulse opens contacts (:meth:`ChainModel.contacts_open`).

    Returns
    -------
    float
        A fraction of :data:`AUTO_ENVELOPE`; above the largest validated error, the largest fraction (the
        tolerance is then met with room).

    Raises
    ------
    SceneError
        If ``tolerance`` is below the smallest validated error.
    """
    envelope = AUTO_ENVELOPE[regime]
    ok = [f for f, err in envelope if err <= tolerance]   # a prefix: the envelope grows with the fraction
    if not ok:
        f0, e0 = envelope[0]
        where = " where the impulse opens contacts" if regime == "opening" else ""
        raise SceneError(f"solver.echo_tolerance = {tolerance:g} is below the smallest echo error validated for "
                         f"the automatic step{where} ({e0:g}·vᵢ, at {f0:g} × the stability limit): ask for at "
                         f"least {e0:g}, or give an explicit solver.dt")
    return ok[-1]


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
    """Bound on the contact damping's fastest relaxation rate ``4·γ·max(1/m)`` (time⁻¹; 0 without damping).

    For the viscoelastic law ``γ = η·√δ_max``, with ``δ_max`` the largest overlap under the static load plus the
    impulse's peak force (:meth:`ChainModel.dynamic_overlap`).
    """
    gamma = float(scene.chain.damping)
    if gamma <= 0:
        return 0.0
    if scene.chain.damping_law == "viscoelastic":
        gamma *= math.sqrt(model.dynamic_overlap())
    inv_m = float(np.max(1.0 / model.masses))
    return 4.0 * gamma * (inv_m if model.striker is None else max(inv_m, 1.0 / model.striker.mass))



def force_ratio(model: ChainModel) -> float:
    """The source's peak force (:meth:`ChainModel.source_force`) over the static load of the top contact (inf
    without a static load)."""
    f_imp = model.source_force()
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
    key, vi = ("striker_speed", model.striker.speed) if model.striker else ("velocity", model.impulse_velocity)
    vi_min = vi * (MIN_FORCE_RATIO / r) ** (model.exponent / (2.0 * model.p))
    raise SceneError(f"impulse.{key} = {vi:.3g} is too weak to simulate: its peak force is "
                     f"{r:.2g} of the top contact's static load, and below {MIN_FORCE_RATIO:g} the force change is "
                     f"lost to floating-point round-off; the chain responds linearly there, so simulate "
                     f"impulse.{key} >= {vi_min:.2g} and scale the signal by the ratio of impulses")


def regime_warnings(scene: Scene, model: ChainModel, method: str) -> list[str]:
    """Why ``dt = "auto"``'s accuracy (:data:`AUTO_ENVELOPE`: by default an echo error below 5e-6·vᵢ) is not
    established for ``scene`` (empty: the scene lies in the validated regime, or its step was given explicitly).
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
    if scene.chain.damping > 0 and scene.chain.damping_law == "viscoelastic":
        out.append("chain.damping_law = \"viscoelastic\": the damping is integrated to second order in dt (first "
                   "order where the no-attraction clamp acts), and the automatic step's echo-error bound was "
                   f"validated without damping{hint}")
    elif scene.chain.damping > 0:
        out.append("chain.damping: the dashpot is integrated to second order in dt, and the automatic step's "
                   f"echo-error bound was validated without damping{hint}")
    return out
