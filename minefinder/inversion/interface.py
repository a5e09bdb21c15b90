"""An interface in the ground, fitted by simulation and chosen against an object by evidence.

An interface at grain ``L`` (the first grain of a layer whose grains are ``mass_ratio`` times the host's and whose
contacts are ``stiffness_ratio`` times as stiff) is the limit of an object that runs to the bottom: its echo has
the object's front reflection but no back one of opposite sign five grains later, and everything that travels
below it takes the layer's time. The record model of an interface is the same simulator
(:class:`~.simmodel.RecordModel`) whose base scene holds a :class:`~minefinder.scene.layers.Layer`.

:func:`try_interface` takes the poorly fitted objects of the sequential detection, shallowest first, fits an
interface to each one's window (a χ² profile over the integer ``L`` around the object's depth, Levenberg–Marquardt
in ``(ln μ, ln κ)`` at each, the simulator in the loop) and compares the two fits' χ²: the interface wins when it is lower by more than the
detection threshold² (the rule that chooses the bottom against an object); a near tie keeps the object with the
warning ``interface_suspected``. When the interface wins, the caller runs the detection again in the layered
medium, so objects below it are found with the layer's travel time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..base.errors import SceneError
from ..base.stats import Z90_4DP as Z90
from ..physics.equilibrium import chain_travel_time
from ..scene.layers import Layer, layered_contacts, layered_masses
from .result import CodedWarning
from .sequential import HOST_Z, WINDOW_AFTER, WINDOW_BEFORE, detect_all, dT_dd, weights
from .simfit import LNM_FLOOR
from .object_shape import table_count
from .simmodel import RecordModel

#: Step of the numerical derivatives in ln μ and ln κ.
H_LN = 0.02
#: Ratios an interface fit may reach; a fit at a bound is no interface (ground of ×0.25 to ×4 the host's mass
#: or stiffness is searched, twice the ranges the inversion is asked to read).
RATIO_BOUNDS = (0.25, 4.0)
#: Levenberg–Marquardt iterations at the best coarse depth, and at each neighbour of the profile.
FIRST_ITER, NEIGHBOUR_ITER = 8, 4
#: Starting (μ, κ) tried at each depth of the coarse search (one simulation each): the best is refined.
STARTS = ((0.7, 0.7), (1.5, 1.5), (0.7, 1.5), (1.5, 0.7), (1.0, 0.6), (1.0, 1.6), (0.8, 1.0), (1.6, 1.0))
#: Time units from the window's start the coarse search fits (the window starts 0.6 before the echo).
COARSE_SPAN = 1.2
#: Levenberg–Marquardt iterations at each depth of the coarse search (early window).
QUICK_ITER = 2
#: Depths of the coarse search (the best by χ²) whose best start is refined.
REFINED = 4
#: Grains above and below the object's depth the coarse search spans: the objects fitted into an interface's
#: echo lie near it, up to a dozen grains above (a heavy, stiff layer at 700 was read as objects at 689 and 696).
SPAN = (4, 12)
#: Smallest half-width of the depth interval (grains): the profile over integers resolves no finer.
DEPTH_HALF_MIN = 1.0
#: Model floor of ln μ and ln κ, added in quadrature to their spread (the objects' ln m floor).
LN_RATIO_FLOOR = LNM_FLOOR
#: Most objects tried as interfaces in one record.
MOST_TRIED = 5
#: Reduced χ² of an object's fit at or below which the interface is not tried: the level at which the object
#: model is said not to explain its echo (``multiecho.GROSS_RCHI2``, ``depth_unexplained``). An interface's
#: one-sided reflection fitted as an object misses by the echo's own size; below that level a record's model
#: error (another integrator's, a noiseless record's) would buy each object an ~11 s interface trial.
SCREEN_RCHI2 = 100.0


@dataclass
class InterfaceFit:
    """An interface's fit to one window of a record.

    Attributes
    ----------
    start : int
        First grain of the layer (best integer of the profile).
    depth : float
        Parabolic vertex of the χ² profile over ``start`` (grains).
    depth_sigma : float
        Its standard error from the profile's curvature (grains).
    log_ratios : ndarray, shape (2,)
        ln μ and ln κ of the layer at ``start``.
    cov : ndarray, shape (2, 2)
        Their covariance (from the Jacobian, scaled by ``max(1, χ²/ν)``).
    chi2 : float
        Weighted squared residual over the window at ``start``.
    n : int
        Samples in the window.
    profile : dict
        ``start`` → χ² of every integer tried.
    """

    start: int
    depth: float
    depth_sigma: float
    log_ratios: np.ndarray
    cov: np.ndarray
    chi2: float
    n: int
    profile: dict

    def host_like(self, z=HOST_Z) -> bool:
        """Both ratios within ``z`` of their spreads (model floor included) of 1: no interface the record
        can tell from the uniform medium."""
        sd = np.hypot(np.sqrt(np.clip(np.diag(self.cov), 0.0, None)), LN_RATIO_FLOOR)
        return bool(np.all(np.abs(self.log_ratios) <= z * sd))

    def at_bound(self) -> bool:
        """A ratio at :data:`RATIO_BOUNDS` (within 2 %): the fit ran out of the layers it may explain."""
        lo, hi = (math.log(b) for b in RATIO_BOUNDS)
        return bool(np.any((self.log_ratios <= lo + 0.02) | (self.log_ratios >= hi - 0.02)))

    def layer(self, base_scene) -> Layer:
        """The fitted layer in ``base_scene``'s units."""
        ch = base_scene.chain
        mu, ka = np.exp(self.log_ratios)
        return Layer(start=int(self.start), mass=float(ch.mass * mu), contact_coefficient=float(ch.contact_coefficient * ka))

    def report(self) -> dict:
        """``{"kind": "interface", depth, depth_interval, mass_ratio, mass_ratio_interval, stiffness_ratio,
        stiffness_ratio_interval}`` (90 % intervals; depth in grains)."""
        half = max(Z90 * self.depth_sigma, DEPTH_HALF_MIN)
        sd = np.hypot(np.sqrt(np.clip(np.diag(self.cov), 0.0, None)), LN_RATIO_FLOOR)
        mu, ka = (float(x) for x in self.log_ratios)
        return dict(kind="interface", depth=float(self.depth),
                    depth_interval=(float(self.depth - half), float(self.depth + half)),
                    mass_ratio=math.exp(mu), mass_ratio_interval=(math.exp(mu - Z90 * sd[0]), math.exp(mu + Z90 * sd[0])),
                    stiffness_ratio=math.exp(ka),
                    stiffness_ratio_interval=(math.exp(ka - Z90 * sd[1]), math.exp(ka + Z90 * sd[1])))


class LayeredRecordModel(RecordModel):
    """A :class:`~.simmodel.RecordModel` whose base scene holds layers; an object's mass ratio is to the grains
    around it (the layer's grain mass below an interface), so that a ratio of 1 is no object in any layer."""

    def _impurity(self, depth, mass):
        return super()._impurity(depth, mass * self.host_mass(depth))

    def host_mass(self, depth):
        """Grain mass of the medium at 1-based grain ``depth`` (the chain's above every layer)."""
        mass = self.base_scene.chain.mass
        for layer in self.base_scene.layers:
            if int(depth) >= layer.start:
                mass = self.base_scene.chain.mass if layer.mass is None else layer.mass
        return mass / self.base_scene.chain.mass


def layered_model(rm: RecordModel, layer: Layer | None) -> RecordModel:
    """``rm`` with ``layer`` in its base scene (same vᵢ, samples, grain count, solver step and cache)."""
    base = replace(rm.base_scene, layers=() if layer is None else (layer,))
    # the objects' own count: a model holding a shaped object counts its longest (for spacing) in ``count``
    return LayeredRecordModel(base, rm.vi, rm.t, count=table_count(rm), dt=rm.dt, contact_ratios=rm.contact_ratios,
                              cache=rm.cache)


def _layer_of(rm, start, q):
    ch = rm.base_scene.chain
    return Layer(start=int(start), mass=float(ch.mass * math.exp(q[0])),
                 contact_coefficient=float(ch.contact_coefficient * math.exp(q[1])))


def _signal(rm, start, q, others, grains, tq, duration):
    m = layered_model(rm, _layer_of(rm, start, q))
    return m.at(m.fine_signal(others, grains, duration), tq)


def _chi2(rm, vv, ww, tq, start, q, others, grains, duration):
    return float(np.sum((vv - _signal(rm, start, q, others, grains, tq, duration)) ** 2 * ww))


def _fit_at(rm, vv, ww, tq, start, q0, others, grains, duration, iterations):
    """Levenberg–Marquardt in (ln μ, ln κ) at the integer ``start``: (q, χ², Fisher matrix)."""
    lo, hi = math.log(RATIO_BOUNDS[0]), math.log(RATIO_BOUNDS[1])
    q = np.array(q0, dtype=float)
    y0 = _signal(rm, start, q, others, grains, tq, duration)
    chi2 = float(np.sum((vv - y0) ** 2 * ww))
    F = np.eye(2)
    lam = 1e-3
    for _ in range(iterations):
        pts = [q + (H_LN, 0.0), q + (0.0, H_LN)]
        layered_model(rm, _layer_of(rm, start, pts[0])).prefetch([(others, grains, duration)])
        J = np.column_stack([(_signal(rm, start, p, others, grains, tq, duration) - y0) / H_LN for p in pts])
        F = J.T @ (J * ww[:, None])
        g = J.T @ ((vv - y0) * ww)
        moved = False
        for _ in range(4):
            try:
                step = np.linalg.solve(F + lam * np.diag(np.diag(F)) + 1e-30 * np.eye(2), g)
            except np.linalg.LinAlgError:
                break
            q_new = np.clip(q + np.clip(step, -0.4, 0.4), lo, hi)
            y_new = _signal(rm, start, q_new, others, grains, tq, duration)
            c_new = float(np.sum((vv - y_new) ** 2 * ww))
            if c_new < chi2:
                moved = np.any(np.abs(q_new - q) >= 1e-3)
                q, y0, chi2, lam = q_new, y_new, c_new, lam / 10
                break
            lam *= 10
        if not moved:
            break
    return q, chi2, F


def fit_interface(rm, v, w, start0, grains, sel, others=()):
    """Fit an interface near grain ``start0`` to the samples ``sel`` (objects ``others`` held in the model).

    Parameters
    ----------
    rm : RecordModel
        The record's model without a layer.
    v, w : ndarray, shape (M,)
        Record and inverse per-sample variance.
    start0 : int
        First guess of the layer's first grain.
    grains : int
        Chain length.
    sel : ndarray of bool, shape (M,)
    others : sequence of (int, float)
        Objects (integer depth, mass ratio) held fixed in the model.

    Returns
    -------
    InterfaceFit or None
        None when no interface can be simulated there.
    """
    tq = rm.t[sel]
    vv, ww = v[sel], w[sel]
    duration = float(tq[-1]) + 4 * rm.fine
    others = [(int(round(d)), m) for d, m in others]
    fits = {}
    try:
        start0 = int(start0)
        # coarse: every starting ratio at every depth of the search span (one simulation each)
        # on the window's first COARSE_SPAN time units only: there the front reflection, which the depth moves
        # and the ratios only scale, dominates; later the layer's travel time, sharp in κ, would hide the depth
        early = tq <= tq[0] + COARSE_SPAN
        coarse = [(_chi2(rm, vv[early], ww[early], tq[early], s, np.log(q0), others, grains, duration), s,
                   np.log(q0))
                  for s in range(max(2, start0 - SPAN[0]), min(grains - 2, start0 + SPAN[1]) + 1) for q0 in STARTS]
        # the landscape is rough (a grain off misaligns the whole echo): the best start of each of the
        # REFINED best depths is refined, not only the overall best
        best_start = {}
        for c, s, q in sorted(coarse, key=lambda x: x[0]):
            best_start.setdefault(s, q)
        # a few Levenberg–Marquardt steps at every depth on the early window, then the best REFINED on it all
        quick = {s: _fit_at(rm, vv[early], ww[early], tq[early], s, q, others, grains, duration, QUICK_ITER)
                 for s, q in best_start.items()}
        depths = {s: quick[s][0] for s in sorted(quick, key=lambda k: quick[k][1])[:REFINED]}
        for s, q in depths.items():
            fits[s] = _fit_at(rm, vv, ww, tq, s, q, others, grains, duration, FIRST_ITER)
        s0 = min(fits, key=lambda k: fits[k][1])
        # then the integer profile, downhill from there, each depth started from the best fit so far
        for direction in (-1, 1):
            s = s0
            while abs(s + direction - s0) <= 6 and 2 <= s + direction < grains - 1:
                s += direction
                if s in fits:
                    continue
                base = min(fits.values(), key=lambda f: f[1])[0]
                fits[s] = _fit_at(rm, vv, ww, tq, s, base, others, grains, duration, NEIGHBOUR_ITER)
                if fits[s][1] > fits[s - direction][1]:
                    break
    except SceneError:
        return None
    best = min(fits, key=lambda k: fits[k][1])
    q, chi2, F = fits[best]
    prof = {k: f[1] for k, f in fits.items()}
    a, c = prof.get(best - 1), prof.get(best + 1)
    if a is not None and c is not None and a - 2 * chi2 + c > 0:
        curv = a - 2 * chi2 + c
        depth = best + float(np.clip(0.5 * (a - c) / curv, -0.5, 0.5))
        sigma = math.sqrt(2.0 / curv)
    else:
        depth, sigma = float(best), 1.0
    n = int(tq.size)
    scale = max(1.0, chi2 / max(n - 3, 1))
    try:
        cov = np.linalg.inv(F) * scale
    except np.linalg.LinAlgError:
        cov = np.full((2, 2), np.inf)
    sigma *= math.sqrt(scale)
    return InterfaceFit(start=best, depth=depth, depth_sigma=sigma, log_ratios=q, cov=cov, chi2=chi2, n=n,
                        profile=prof)


def try_interface(ctx, objects, fits, N, warnings):
    """Whether one of the fitted objects is better explained as an interface.

    The objects whose fit leaves a reduced χ² above :data:`SCREEN_RCHI2` are tried, shallowest first (at most
    :data:`MOST_TRIED`); the first that an interface beats is returned.

    Parameters
    ----------
    ctx : dict
        The inversion's context (:mod:`.multiecho`): ``rm``, ``v``, ``t``, ``z_th`` and the noise and floors of
        the weights are read; ``interface_trial`` is written (the two χ² of the winning trial).
    objects : list of (float, float)
        The detection's objects, shallowest first.
    fits : list of ObjectFit
        Their sequential fits (same order).
    N : int
        Chain length of the model.
    warnings : list
        ``interface_suspected`` is appended on a near tie.

    Returns
    -------
    InterfaceFit or None
        An interface that fits an object's window better than all the objects by more than the detection
        threshold², whose ratios are distinguishable from the host's and inside :data:`RATIO_BOUNDS`.
    """
    rm, v, t = ctx["rm"], ctx["v"], ctx["t"]
    w = weights(ctx, None)
    z2 = ctx["z_th"] ** 2
    cfg = [(int(round(d)), m) for d, m in objects]
    rchi2 = [fr.chi2 / max(fr.n - 2, 1) for fr in fits]
    arrivals = [float(fr.arrivals[fr.free[-1]]) for fr in fits]
    # shallowest first: below an interface every echo is misread (phantoms fitted worse than its own echo)
    order = [i for i in range(len(fits)) if rchi2[i] > SCREEN_RCHI2][:MOST_TRIED]
    for fr in (fits[i] for i in order):
        d_obj = fr.objects[fr.free[-1]][0]
        T = fr.arrivals[fr.free[-1]]
        # the window ends before the next fitted echo (an object below an interface is no part of its echo)
        later = [a - 0.3 for a in arrivals if a > T + 0.5]
        sel = (t >= T - WINDOW_BEFORE) & (t <= min([T + WINDOW_AFTER, t[-1]] + later))
        # the objects' χ² on the same window and weights, every object in the model
        c_obj = float(np.sum((v[sel] - rm.signal(cfg, N, sel)) ** 2 * w[sel]))
        fi = fit_interface(rm, v, w, int(round(d_obj)), N, sel)
        if fi is None or fi.host_like() or fi.at_bound():
            continue
        if fi.chi2 < c_obj - z2:
            ctx["interface_trial"] = dict(object_chi2=c_obj, interface_chi2=fi.chi2, n=fi.n, object_depth=d_obj)
            return fi
        if fi.chi2 < c_obj + z2:
            warnings.append(CodedWarning(f"the echo at t = {T:.3f} was fitted as an object at depth {d_obj:.1f}, "
                                         f"but an interface at grain {fi.depth:.1f} (mass x"
                                         f"{math.exp(fi.log_ratios[0]):.3g}, stiffness x"
                                         f"{math.exp(fi.log_ratios[1]):.3g} below) fits it about as well",
                                         "interface_suspected", depth=d_obj))
    return None


def layered_context(ctx, fi, N_unbounded):
    """The inversion's context with the interface ``fi`` in the medium: its model, pristine record and travel
    times (so the detection run in it finds objects below the interface with the layer's travel time)."""
    rm = layered_model(ctx["rm"], fi.layer(ctx["rm"].base_scene))
    ch = rm.base_scene.chain
    n = 4000
    masses = layered_masses(np.full(n, ch.mass), rm.base_scene.layers, ch.mass)
    a = layered_contacts(np.full(n, ch.contact_coefficient), rm.base_scene.layers, ch.contact_coefficient)
    tt = chain_travel_time(masses, a, ch.exponent, ch.gravity, ch.top_load)
    tt_host = chain_travel_time(np.full(n, ch.mass), ch.contact_coefficient, ch.exponent, ch.gravity, ch.top_load)
    grains = np.arange(1, n + 1, dtype=float)

    def depth_map(d):
        """The layered medium's depth whose linear travel time is the host's at depth ``d``."""
        return float(np.interp(np.interp(d, grains, tt_host), tt, grains))

    wall = ctx["wall"]

    def layered_wall(T):
        """The table's wall lookup (chain length, echo peak) at arrival ``T``, its length the layered one:
        the layers change the bottom echo's arrival; its amplitude (transmitted twice through an interface
        of at most twice the impedance, ≥ 0.89 of it) is left as the host's."""
        nb, peak = wall(T)
        return (None, None) if nb is None else (depth_map(nb), peak)

    out = dict(ctx)
    out.update(rm=rm, pristine=rm.signal([], N_unbounded), dT_dd=dT_dd(tt), depth_map=depth_map, wall=layered_wall)
    return out


def detect_with_interface(ctx, warnings, notes, N_unbounded):
    """:func:`~.sequential.detect_all`, and again in the layered medium when the shallowest object it finds
    is better explained as an interface (:func:`try_interface`); the first reading is then void (its
    warnings and notes are dropped, a note says why).

    Returns
    -------
    ctx : dict
        The context the returned reading was made in (the layered one, if an interface was found).
    interface : InterfaceFit or None
    reading : tuple
        ``(objects, zs, bottom, N)`` as :func:`~.sequential.detect_all` returns them.
    """
    n_warn, n_note = len(warnings), len(notes)
    reading = detect_all(ctx, warnings, notes)
    fi = try_interface(ctx, reading[0], ctx.get("sequential_fits", []), reading[3], warnings)
    if fi is None:
        return ctx, None, reading
    del warnings[n_warn:], notes[n_note:]
    trial = ctx["interface_trial"]
    notes.append(f"the echo first fitted as an object at depth {trial['object_depth']:.1f} is an interface at grain "
                 f"{fi.depth:.1f} (chi2 {trial['interface_chi2']:.4g} against the object's "
                 f"{trial['object_chi2']:.4g}): the record was read again in the layered medium")
    ctx = layered_context(ctx, fi, N_unbounded)
    return ctx, fi, detect_all(ctx, warnings, notes)


def widened_below(echoes, fi):
    """``echoes`` (the inversion's echo dicts) with the depth intervals of those below the interface ``fi``
    widened by the layer's travel-time uncertainty: the grains below it are counted at a speed known to
    ½·(σ ln μ ⊕ σ ln κ) (linear chain: the time per grain goes as √(μ/κ)), so a depth ``d`` is uncertain by
    that fraction of ``d − L`` (its standard error, with the model floors, added in quadrature to the depth's;
    the interval widens by the difference)."""
    if fi is None:
        return echoes
    sd = np.hypot(np.sqrt(np.clip(np.diag(fi.cov), 0.0, None)), LN_RATIO_FLOOR)
    rel = 0.5 * math.hypot(*sd)
    for e in echoes:
        below = e["depth"] - fi.depth
        if below > 0:
            sigma = math.hypot(e["depth_sigma"], rel * below)
            extra = Z90 * (sigma - e["depth_sigma"])
            e["depth_sigma"] = sigma
            e["depth_interval"] = (e["depth_interval"][0] - extra, e["depth_interval"][1] + extra)
    return echoes
