"""Each object's length in grains and contact stiffness, fitted with the simulator in the loop.

The record model holds every object as the table's: ``count`` grains whose contacts are the table's
(:class:`~.simmodel.RecordModel`). A plastic case (light and soft) or a metal one (heavy and stiff) differs in
its contacts too, and its length need not be the table's. Its stiffness ratio ``κ`` scales the contacts
between its grains (``κ·a``) and, by the rule of layers (two elastic bodies in series, same diameter), the
two contacts with the host (the harmonic mean, ``2κ/(1 + κ)·a``).

:func:`refine_shape` is run by the sequential detection on each object it accepts whose fit leaves a residual
beyond :func:`screen_rchi2` over its window (the level below which no refinement could win by the evidence
rule, and above the table model's own mismatch level): at the object's integer depth, Levenberg–Marquardt in
``(ln m, ln κ)`` for every length of :data:`LENGTHS` from the best of :data:`KAPPA_STARTS`; the best length
refined and profiled over integer depths around it; its fractional depth and mass fitted last
(:func:`~.simfit.fit_objects` with the shaped model). The shaped fit replaces the table's only when it lowers
χ² over the window by more than the detection threshold² (the rule that chooses the bottom, an interface or
another grain count); the record's model then holds the object so (:class:`ShapedModel`), so its echo leaves
no residual for phantoms. Otherwise the object stays the table's and its stiffness is reported unresolved.

:func:`shape_fields` reports, for every object, ``stiffness_ratio``, ``length_grains`` and their 90 %
intervals: a shaped object's from its fit (the ratio's from the Jacobian scaled by ``max(1, χ²/ν)``, the
length's from the χ² profile over lengths), a table-shaped one's from the Jacobian of the record in
``(ln m, ln κ, length)`` at its fit. Notes of codes ``stiffness_unresolved`` and ``length_unresolved`` say
when the record cannot tell them apart.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from ..base.errors import SceneError
from ..base.stats import Z90_4DP as Z90
from .codes import CodedWarning
from .runcache import map_pairwise
from .scan import weights
from .simfit import LNM_FLOOR, MASS_BOUNDS, fit_objects

#: Lengths (grains) an object may have.
LENGTHS = tuple(range(1, 11))
#: Stiffness ratios a fit may reach: twice beyond the ×0.02–×5 the inversion is asked to read.
STIFFNESS_BOUNDS = (0.01, 10.0)
#: Starting stiffness ratios and masses (with the table-shaped fit's) tried at each length, one simulation
#: each: the best start of each of the REFINED_LENGTHS best lengths is refined.
KAPPA_STARTS, GRID_MASSES, REFINED_LENGTHS = (0.03, 0.1, 0.3, 1.0, 3.0), (0.1, 0.3, 1.0, 3.0, 10.0), 4
#: Levenberg–Marquardt iterations at each length, at the best length and at each depth of its profile; the grains
#: either side of the best coarse depth that profile may walk.
QUICK_ITER, FIRST_ITER, NEIGHBOUR_ITER, DEPTH_SPAN = 3, 8, 4, 2
#: Grains either side of the table-shaped fit's depth the coarse search places the front reflection at, on the
#: window's first EARLY_SPAN time units (it starts 0.6 before the echo), with the table's length and the masses
#: (the fit's, the host's) and stiffness ratios SCAN_KAPPAS; the SCAN_DEPTHS best depths are searched in length.
DEPTH_SCAN, EARLY_SPAN, SCAN_KAPPAS, SCAN_DEPTHS = 10, 1.2, (0.1, 0.5, 2.0), 2
#: Step of the numerical derivatives in ln m and ln κ.
H_LN = 0.02
#: Model floor of ln κ, added in quadrature to its spread (the objects' ln m floor).
LNK_FLOOR = LNM_FLOOR
#: The table model's own mismatch level (``multiecho.MISFIT_RCHI2``): a window fitted better is explained
#: by it up to the model's error (another integrator's step), which a shape would only absorb.
MISMATCH_RCHI2 = 3.0
#: Width (hi / lo) of a stiffness interval beyond which the record is said not to resolve the stiffness.
STIFFNESS_SPAN = 4.0
#: Most objects of one record refined in shape (each costs some 300 simulations of its window).
MOST_SHAPED = 3
#: Grains within which an object of a model is the one a shape was fitted to (objects never lie closer).
ANCHOR_TOL = 2


def boundary_ratio(kappa: float) -> float:
    """Contact ratio between a grain of stiffness ratio ``kappa`` and a host grain: ``2κ / (1 + κ)``."""
    return 2.0 * kappa / (1.0 + kappa)


class ShapedModel:
    """Mixed into a :class:`~.simmodel.RecordModel` (or a subclass): ``shapes``, a tuple of ``(anchor depth,
    length, κ)``, gives an object within :data:`ANCHOR_TOL` of an anchor that length and stiffness ratio; every
    other object is the model's. The shapes are part of the cache key of every run with objects."""

    shapes: tuple = ()

    def _impurity(self, depth, mass):
        imp = super()._impurity(depth, mass)
        shape = self.shape_at(depth)
        if shape is None:
            return replace(imp, count=table_count(self))
        count, kappa = shape
        a = self.base_scene.chain.contact_coefficient
        return replace(imp, count=int(count), contact_coefficient=kappa * a,
                       host_contact_coefficient=boundary_ratio(kappa) * a)

    def shape_at(self, depth):
        """``(length, κ)`` of the shape anchored within :data:`ANCHOR_TOL` of ``depth``, or None."""
        near = [(abs(a - depth), c, k) for a, c, k in self.shapes if abs(a - depth) <= ANCHOR_TOL]
        return min(near)[1:] if near else None

    def with_count(self, count):
        return shaped(super().with_count(count), self.shapes)


@functools.lru_cache(maxsize=None)
def _shaped_class(base):
    """The class of ``base``'s models holding shapes (one per base class, so pickling and ``type(self)`` hold)."""
    return type("Shaped" + base.__name__, (ShapedModel, base), {})


def shaped(rm, shapes):
    """``rm`` (same medium, vᵢ, samples, solver step, bottom and cache) holding ``shapes`` (see
    :class:`ShapedModel`; an empty tuple is ``rm``'s own objects)."""
    base = type(rm)
    while issubclass(base, ShapedModel):
        base = next(b for b in base.__mro__[1:] if not issubclass(b, ShapedModel))
    shapes = tuple(sorted((int(a), int(c), float(k)) for a, c, k in shapes))
    # ``count`` is the longest object's, so that every spacing the inversion keeps (objects apart, above the
    # wall) holds for each; the model's own objects keep theirs (``object_count``)
    own = table_count(rm)
    out = _shaped_class(base)(rm.base_scene, rm.vi, rm.t, count=max([own] + [c for _, c, _ in shapes]), dt=rm.dt,
                         contact_ratios=rm.contact_ratios, cache=rm.cache)
    out.object_count, out.shapes = own, shapes
    out._object_key = (own, out.contact_ratios, out.shapes)
    out.wall_shift = rm.wall_shift
    return out


def table_count(rm) -> int:
    """Grains of the objects ``rm`` holds in its own shape (``rm.count`` unless ``rm`` is shaped)."""
    return int(getattr(rm, "object_count", rm.count))


def with_shape(rm, anchor, count, kappa):
    """``rm`` with the object at ``anchor`` of ``count`` grains and stiffness ratio ``kappa`` (other shapes kept)."""
    old = tuple(s for s in getattr(rm, "shapes", ()) if abs(s[0] - anchor) > ANCHOR_TOL)
    return shaped(rm, old + ((anchor, count, kappa),))


def own_shape(rm, depth):
    """``(length, κ)`` the model gives the object at ``depth``: its shape, or the table's count and ratio."""
    shape = rm.shape_at(depth) if isinstance(rm, ShapedModel) else None
    if shape is not None:
        return shape
    own = rm.contact_ratios[0]
    return table_count(rm), 1.0 if own is None else float(own)


def screen_rchi2(n, z_th, z_one):
    """Reduced χ² over a window of ``n`` samples above which an object's shape is refined.

    Where the noise model (the weights) explains a window, its χ² lies below ``ν + z_one·√(2ν)`` (the
    single-trial level); a shape is kept only if it removes the detection threshold² ``z_th²`` more. A window
    below that sum cannot call for a shape; nor one the table's model fits within its own mismatch level
    (:data:`MISMATCH_RCHI2`)."""
    nu = max(int(n) - 2, 1)
    return max(MISMATCH_RCHI2, 1.0 + (z_one * math.sqrt(2.0 * nu) + z_th ** 2) / nu)


@dataclass
class ShapeFit:
    """An object's shape fitted to its window.

    Attributes
    ----------
    depth : int
        Integer depth (grains) of the best fit.
    length : int
        Its length (grains).
    log_ratios : ndarray, shape (2,)
        ln m and ln κ.
    cov : ndarray, shape (2, 2)
        Their covariance (Jacobian, scaled by ``max(1, χ²/ν)``).
    chi2 : float
        Over the window's ``n`` samples.
    n : int
    profile : dict
        Length → least χ² found at that length.
    """

    depth: int
    length: int
    log_ratios: np.ndarray
    cov: np.ndarray
    chi2: float
    n: int
    profile: dict

    def scale(self) -> float:
        return max(1.0, self.chi2 / max(self.n - 3, 1))

    def stiffness_interval(self):
        sd = math.hypot(math.sqrt(max(float(self.cov[1, 1]), 0.0)), LNK_FLOOR)
        lk = float(self.log_ratios[1])
        return (math.exp(lk - Z90 * sd), math.exp(lk + Z90 * sd))

    def length_interval(self, z_th):
        """(lo, hi) lengths whose χ² lies within the 90 % profile level (``Z90²·scale``) of the best, and
        whether another length lies within the detection threshold² of it (the record cannot choose)."""
        best = min(self.profile.values())
        inside = [L for L, c in self.profile.items() if c <= best + Z90 ** 2 * self.scale()]
        tie = [L for L, c in self.profile.items() if c <= best + z_th ** 2]
        inside = inside + tie if len(tie) > 1 else inside   # every length the evidence cannot exclude
        return (min(inside), max(inside)), len(tie) > 1


def _lm(fun, q0, vv, ww, bounds, iterations):
    """Levenberg–Marquardt of ``fun(q) → model samples`` in ``q = (ln m, ln κ)``: (q, χ², Fisher matrix);
    χ² is infinite where the object cannot be simulated (it would overlap a neighbour or the wall)."""
    try:
        return _lm_steps(fun, q0, vv, ww, bounds, iterations)
    except SceneError:
        return np.array(q0, dtype=float), math.inf, np.eye(2) * 1e-30


def _lm_steps(fun, q0, vv, ww, bounds, iterations):
    q = np.clip(np.array(q0, dtype=float), bounds[:, 0], bounds[:, 1])
    y0 = fun(q)
    chi2 = float(np.sum((vv - y0) ** 2 * ww))
    F = np.eye(2) * 1e-30
    lam = 1e-3
    for _ in range(iterations):
        pts = [q + (H_LN, 0.0), q + (0.0, H_LN)]
        J = np.column_stack([(y - y0) / H_LN for y in map_pairwise(fun, pts)])
        F = J.T @ (J * ww[:, None])
        g = J.T @ ((vv - y0) * ww)
        moved = False
        for _ in range(4):
            try:
                step = np.linalg.solve(F + lam * np.diag(np.diag(F)) + 1e-30 * np.eye(2), g)
            except np.linalg.LinAlgError:
                break
            q_new = np.clip(q + np.clip(step, -0.7, 0.7), bounds[:, 0], bounds[:, 1])
            y_new = fun(q_new)
            c_new = float(np.sum((vv - y_new) ** 2 * ww))
            if c_new < chi2:
                moved = bool(np.any(np.abs(q_new - q) >= 1e-3))
                q, y0, chi2, lam = q_new, y_new, c_new, lam / 10
                break
            lam *= 10
        if not moved:
            break
    return q, chi2, F


def fit_shape(rm, v, w, objects, j, grains, sel):
    """Fit length, ln m and ln κ of object ``j`` of ``objects`` (the others held) to the samples ``sel``.

    Parameters
    ----------
    rm : RecordModel
    v, w : ndarray, shape (M,)
        Record and inverse per-sample variance.
    objects : list of (float, float)
        (depth, mass ratio) of every object.
    j : int
    grains : int
        Chain length.
    sel : ndarray of bool, shape (M,)

    Returns
    -------
    ShapeFit or None
        None when no shape can be simulated there.
    """
    tq = rm.t[sel]
    vv, ww = v[sel], w[sel]
    duration = float(tq[-1]) + 4 * rm.fine
    others = [(int(round(d)), m) for i, (d, m) in enumerate(objects) if i != j]
    d0, m0 = int(round(objects[j][0])), float(objects[j][1])
    bounds = np.log([MASS_BOUNDS, STIFFNESS_BOUNDS])

    def model(d, L):
        def fun(q):
            sm = with_shape(rm, d, L, math.exp(q[1]))
            return sm.at(sm.fine_signal(others + [(d, math.exp(q[0]))], grains, duration), tq)
        return fun

    def chi2_of(item, part=slice(None)):
        d, L, q = item
        try:
            return float(np.sum((vv[part] - model(d, L)(q)[part]) ** 2 * ww[part]))
        except SceneError:
            return math.inf

    early = tq <= tq[0] + EARLY_SPAN
    try:
        # the front reflection (the window's early part) places the object whatever its length: a table-shaped
        # fit of a soft object may sit grains off it, held there by the later lobes
        own = table_count(rm)
        scan = [(d, own, np.log((m, k))) for d in range(max(1, d0 - DEPTH_SCAN), d0 + DEPTH_SCAN + 1)
                if d + own < grains for m in (m0, 1.0) for k in SCAN_KAPPAS]
        scores = map_pairwise(lambda item: chi2_of(item, early), scan)
        depths = list(dict.fromkeys(d for _, (d, _, _) in sorted(zip(scores, scan), key=lambda x: x[0])))
        lengths = [L for L in LENGTHS if d0 + DEPTH_SCAN + L <= grains - 1]
        grid = [(m, k) for m in (m0,) + GRID_MASSES for k in KAPPA_STARTS]
        starts = [(d, L, np.log(q)) for d in depths[:SCAN_DEPTHS] for L in lengths for q in grid]
        coarse = map_pairwise(chi2_of, starts)
        best_start = {}
        for c, (d, L, q) in sorted(zip(coarse, starts), key=lambda x: x[0]):
            if math.isfinite(c):
                best_start.setdefault(L, (c, d, q))
        if not best_start:
            return None
        # the lengths whose best start is among the REFINED_LENGTHS best are refined; the others keep their
        # coarse χ² in the length profile (an upper bound of their least χ²)
        ranked = sorted(best_start, key=lambda L: best_start[L][0])
        quick = {L: (best_start[L][2], best_start[L][0], None) for L in ranked[REFINED_LENGTHS:]}
        quick.update({L: _lm(model(best_start[L][1], L), best_start[L][2], vv, ww, bounds, QUICK_ITER)
                      for L in ranked[:REFINED_LENGTHS]})
        best_start = {L: b[1:] for L, b in best_start.items()}
        refined = set(ranked[:REFINED_LENGTHS])
        while True:                # lengths trade against stiffness: the best one's neighbours are refined too
            L_best = min(refined, key=lambda L: quick[L][1])
            todo = [L for L in (L_best - 1, L_best + 1, L_best - 2, L_best + 2) if L in quick and L not in refined]
            if not todo:
                break
            for L in todo:
                start = quick[L_best][0] if quick[L][1] > quick[L_best][1] else quick[L][0]
                quick[L] = _lm(model(best_start[L_best][0], L), start, vv, ww, bounds, QUICK_ITER)
                refined.add(L)
        d0 = best_start[L_best][0]
        fits = {d0: _lm(model(d0, L_best), quick[L_best][0], vv, ww, bounds, FIRST_ITER)}
        for direction in (-1, 1):             # the integer depth profile, downhill from the object's depth
            d = d0
            while abs(d + direction - d0) <= DEPTH_SPAN and 1 <= d + direction and d + direction + L_best < grains:
                d += direction
                start = min(fits.values(), key=lambda f: f[1])[0]
                fits[d] = _lm(model(d, L_best), start, vv, ww, bounds, NEIGHBOUR_ITER)
                if fits[d][1] > fits[d - direction][1]:
                    break
    except SceneError:
        return None
    d_best = min(fits, key=lambda d: fits[d][1])
    q, chi2, F = fits[d_best]
    if not math.isfinite(chi2):
        return None
    profile = {L: f[1] for L, f in quick.items()}
    profile[L_best] = min(profile[L_best], chi2)
    n = int(tq.size)
    scale = max(1.0, chi2 / max(n - 3, 1))
    try:
        cov = np.linalg.inv(F) * scale
    except np.linalg.LinAlgError:
        cov = np.full((2, 2), np.inf)
    return ShapeFit(depth=int(d_best), length=int(L_best), log_ratios=q, cov=cov, chi2=chi2, n=n, profile=profile)


def refine_shape(ctx, objects, fr, N, sel):
    """The fit ``fr`` of a newly accepted object (its last free one), refined in shape when its window calls
    for it (see the module docstring).

    Parameters
    ----------
    ctx : dict
        The inversion's context: ``rm``, ``v``, ``w``, ``z_th`` and ``z_one`` are read; when the shaped fit
        wins, ``rm`` becomes the model holding the object's shape; ``object_shapes`` (anchor depth →
        ``(ShapeFit or None, kept)``) records every refinement.
    objects : list of (float, float)
        The objects already accepted (not the new one).
    fr : ObjectFit
    N : int
        Chain length.
    sel : ndarray of bool
        The object's window.

    Returns
    -------
    ObjectFit
        ``fr`` itself, or the shaped model's fit (fractional depth and mass) when it wins.
    """
    j = fr.free[-1]
    shapes = ctx.setdefault("object_shapes", {})
    if fr.chi2 / max(fr.n - 2, 1) <= screen_rchi2(fr.n, ctx["z_th"], ctx["z_one"]) or len(shapes) >= MOST_SHAPED:
        return fr
    rm, v, w = ctx["rm"], ctx["v"], ctx["w"]
    sf = fit_shape(rm, v, w, list(fr.objects), j, N, sel)
    shapes[int(round(fr.objects[j][0]))] = (sf, False)      # until it wins, the object stays the table's
    if sf is None or sf.chi2 >= fr.chi2 - ctx["z_th"] ** 2:
        return fr
    sm = with_shape(rm, sf.depth, sf.length, math.exp(sf.log_ratios[1]))
    start = list(fr.objects)
    start[j] = (float(sf.depth), math.exp(sf.log_ratios[0]))
    try:
        fr_s = fit_objects(sm, v, w, start, [j], N, sel)
    except SceneError:
        return fr
    if fr_s.chi2 >= fr.chi2 - ctx["z_th"] ** 2 or _host_shaped(sf) or _crowds(sm, fr_s, j, sf.length):
        return fr
    del shapes[int(round(fr.objects[j][0]))]
    shapes[int(sf.depth)] = (sf, True)
    ctx["rm"] = sm
    return fr_s


def _host_shaped(sf):
    """Whether a shaped fit is the host: mass and stiffness ratios within the 90 % z of their spreads of 1."""
    sd = np.sqrt(np.maximum(np.diag(sf.cov), 0.0))
    return bool(abs(sf.log_ratios[0]) <= Z90 * math.hypot(sd[0], LNM_FLOOR)
                and abs(sf.log_ratios[1]) <= Z90 * math.hypot(sd[1], LNK_FLOOR))


def _crowds(rm, fr, j, length):
    """Whether object ``j`` of ``fr`` (``length`` grains) comes within a grain of another (the detection's gap)."""
    d = fr.objects[j][0]
    return any(abs(round(d) - round(d_i)) < (length if d <= d_i else own_shape(rm, d_i)[0]) + 1
               for i, (d_i, _) in enumerate(fr.objects) if i != j)


def _default_jacobian(ctx, fr, j, N):
    """Covariance of (ln m, ln κ, length) of a table-shaped object from the record's Jacobian over its window
    (forward steps in ln m and ln κ, a central one-grain step in length), scaled by ``max(1, χ²/ν)``."""
    rm, v, t = ctx["rm"], ctx["v"], ctx["t"]
    T = float(fr.arrivals[j])
    sel = (t >= T - 0.6) & (t <= min(T + 2.5, t[-1]))
    objs = [(int(round(d)), m) for d, m in fr.objects]
    d, m = objs[j]
    L, kappa = own_shape(rm, d)
    tq = t[sel]
    duration = float(tq[-1]) + 4 * rm.fine
    w = ctx.get("w")
    if w is None:
        w = weights(ctx, None)
    ww, vv = w[sel], v[sel]
    heavier = list(objs)
    heavier[j] = (d, m * math.exp(H_LN))
    runs = [(rm, objs), (rm, heavier), (with_shape(rm, d, L, kappa * math.exp(H_LN)), objs)]
    lengths = [x for x in (L - 1, L + 1) if x in LENGTHS and d + x < N]
    runs += [(with_shape(rm, d, x, kappa), objs) for x in lengths]

    def sig(item):
        model, o = item
        try:
            return model.at(model.fine_signal(o, N, duration), tq)
        except SceneError:
            return None

    ys = map_pairwise(sig, runs)
    if any(y is None for y in ys[:3]):
        return None
    cols = [(ys[1] - ys[0]) / H_LN, (ys[2] - ys[0]) / H_LN]
    good = [y for y in ys[3:] if y is not None]
    if len(good) == 2:
        cols.append((good[1] - good[0]) / 2.0)
    elif len(good) == 1:
        cols.append((good[0] - ys[0]) * (1.0 if lengths[0] > L else -1.0))
    J = np.column_stack(cols)
    F = J.T @ (J * ww[:, None])
    chi2 = float(np.sum((vv - ys[0]) ** 2 * ww))
    scale = max(1.0, chi2 / max(int(tq.size) - J.shape[1], 1))
    try:
        return np.linalg.inv(F) * scale
    except np.linalg.LinAlgError:
        return None


def shape_fields(ctx, fr, j, N, warnings, depth_sigma):
    """``stiffness_ratio``, ``stiffness_ratio_interval``, ``length_grains``, ``length_grains_interval`` (90 %)
    and ``count`` of object ``j`` of the final fit ``fr``, with the notes ``stiffness_unresolved`` and
    ``length_unresolved`` appended to ``warnings`` when the record cannot tell them apart (see the module
    docstring). Where a shape was fitted but the record cannot choose it (it lost by the evidence rule, or
    explains the echo no better than to far beyond the noise), the object's place is known only to within both
    fits: ``depth_interval`` (from ``depth_sigma``, grains) then also spans the shaped fit's depth ± ½ grain
    (its integer profile's resolution), and is returned too."""
    rm = ctx["rm"]
    d = float(fr.objects[j][0])
    L, kappa = own_shape(rm, int(round(d)))
    tried = [s for a, s in ctx.get("object_shapes", {}).items() if abs(a - d) <= ANCHOR_TOL]
    sf, kept = tried[0] if tried else (None, False)
    tie = unexplained = False
    if kept:
        lo_k, hi_k = sf.stiffness_interval()
        (lo_L, hi_L), tie = sf.length_interval(ctx["z_th"])
        # still far from the noise: the search found no shape that explains the echo, only a better one
        unexplained = sf.chi2 / max(sf.n - 3, 1) > screen_rchi2(sf.n, ctx["z_th"], ctx["z_one"])
    else:
        cov = _default_jacobian(ctx, fr, j, N)
        lo_k, hi_k, lo_L, hi_L = STIFFNESS_BOUNDS[0], STIFFNESS_BOUNDS[1], LENGTHS[0], LENGTHS[-1]
        if cov is not None and np.all(np.isfinite(np.diag(cov))) and np.all(np.diag(cov) >= 0):
            sk = math.hypot(math.sqrt(cov[1, 1]), LNK_FLOOR)
            lo_k, hi_k = kappa * math.exp(-Z90 * sk), kappa * math.exp(Z90 * sk)
            half = math.floor(Z90 * math.sqrt(cov[2, 2])) if cov.shape[0] > 2 else LENGTHS[-1]
            lo_L, hi_L = max(LENGTHS[0], L - half), min(LENGTHS[-1], L + half)
        if tried and sf is None:          # a refinement that could not be simulated: nothing excluded
            lo_k, hi_k = STIFFNESS_BOUNDS
        elif tried:                       # one that lost by the evidence rule: what its fit allowed is open too
            a, b = sf.stiffness_interval()
            (c, e), _ = sf.length_interval(ctx["z_th"])
            lo_k, hi_k, lo_L, hi_L = min(lo_k, a), max(hi_k, b), min(lo_L, c), max(hi_L, e)
    lo_k, hi_k = max(lo_k, STIFFNESS_BOUNDS[0]), min(hi_k, STIFFNESS_BOUNDS[1])
    if (tried and not kept) or unexplained or hi_k / lo_k > STIFFNESS_SPAN or (kept and lo_k <= 1.0 <= hi_k):
        warnings.append(CodedWarning(f"the record does not resolve the contact stiffness of the object at {d:.1f} "
                                     f"(ratio to the host's {kappa:.3g}, interval [{lo_k:.3g}, {hi_k:.3g}]): its "
                                     "depth stands", "stiffness_unresolved", depth=d))
    if tie or unexplained or hi_L - lo_L >= 2:
        warnings.append(CodedWarning(f"the record does not resolve the length of the object at {d:.1f}: lengths "
                                     f"{lo_L} to {hi_L} grains fit about as well, traded against its mass and "
                                     "stiffness", "length_unresolved", depth=d))
    out = dict(stiffness_ratio=float(kappa), stiffness_ratio_interval=(float(lo_k), float(hi_k)),
               length_grains=int(L), length_grains_interval=(int(lo_L), int(hi_L)), count=int(L))
    if sf is not None and (unexplained or not kept):
        half = Z90 * depth_sigma
        out["depth_interval"] = (min(d - half, sf.depth - 0.5), max(d + half, sf.depth + 0.5))
    return out
