"""Sequential detection with the simulator in the loop: the earliest significant echo first.

:func:`detect_all` loops:

1. residual ``r = v − model(objects so far, N)`` (N unbounded until the bottom is found; the model holds every
   surface multiple and everything after the bottom, so they never look like new objects);
2. matched-filter scan of ``r`` (:mod:`.scan`, :class:`~.detection.TemplateBank`: the table's object
   templates and the bottom templates) against noise² + floor² + (κ·envelope of the fitted echoes)², the
   floors also flooring the amplitude (they are correlated over an echo); the earliest lobe of a
   significant cluster, then its strongest peak;
3. a wall-like echo (amplitude near the bottom's at that arrival) is fitted both as the bottom (χ² profile
   over N from the length whose simulated bottom echo, shifted against the residual, fits best:
   :func:`_align_bottom`) and as an object from a ladder of starting masses; the bottom wins unless the
   object fits significantly better, and a near tie is warned about — the bottom is never reported as an
   object and an object is never silently taken for the bottom; once the bottom is found, the objects fitted
   into its echo's arrival are dropped and those whose windows reached it refitted with it (:func:`_revisit`);
4. otherwise an object: table guess → alignment by cross-correlation with one simulation → least squares in
   (depth, ln m) with the simulator (:func:`~.simfit.fit_objects`); kept only if the fitted echo, used as
   the scan's template (floor included, :func:`fitted_statistic`), is significant at the single-trial level
   (the scan already chose the location at the stated level) and its mass ratio is distinguishable from the
   host's (:func:`host_like`), else the region is masked;
5. stop when nothing significant remains.
"""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import SceneError
from ..base.stats import Z90_4DP
from .scan import MODEL_FLOOR, FLOOR_HEAD, HEAD_FLOOR_END, KAPPA, candidate, echo_floor, fitted_statistic, weights

#: What other modules take from here (the floors and weights are :mod:`.scan`'s, re-exported).
__all__ = ["detect_all", "host_like", "table_guess", "wall_lookup", "dT_dd", "weights", "echo_floor",
           "fitted_statistic", "MODEL_FLOOR", "FLOOR_HEAD", "HEAD_FLOOR_END", "KAPPA", "WINDOW_BEFORE", "WINDOW_AFTER",
           "MAX_OBJECTS", "RIVAL"]
from .near_bottom import add_by_depth, joint_bottom_fit, truncated_wall_start
from .reach import table_guess_grid
from .object_shape import refine_shape
from .simfit import MASS_BOUNDS, fit_objects
from .result import CodedWarning
from .wall_arrival import profile_wall

#: Object-bank amplitude / the wall's above which the bottom hypothesis is also tried.
WALL_TRY = 0.3
#: Steps of the bottom's χ² profile from its aligned start (:func:`_align_bottom`), and the rounds of
#: refitting the objects and profiling the bottom again once the bottom is found.
BOTTOM_STEPS, REVISITS = 30, 3
#: Shifts (± time units) of the simulated bottom echo tried against the residual to start its profile, and
#: the most simulations spent on that alignment.
BOTTOM_LAGS, BOTTOM_ALIGN = 1.5, 3
#: Fit window around a candidate's arrival (time units).
WINDOW_BEFORE, WINDOW_AFTER = 0.6, 2.5
MAX_OBJECTS = 8
#: Grain counts tried for an object whose echo the table's count does not explain (reduced χ² above
#: COUNT_RCHI2 over its fit's samples).
COUNTS, COUNT_RCHI2 = tuple(range(1, 9)), 3.0
#: Another count must also cut χ² to this fraction: an echo no count explains (a misfit of another cause)
#: keeps the table's count and its misfit warning.
COUNT_GAIN = 0.25
#: Normal quantile within which a fitted mass ratio is taken for the host's (two-sided 90 %).
HOST_Z = Z90_4DP
#: Smallest |ln m| a fit starts from.
MIN_LNM = 0.05
#: Starting masses tried when an echo may be the bottom (a heavy object far outside the table's grid).
MASS_LADDER = (0.2, 0.5, 2.0, 5.0, 10.0, 30.0, 100.0)


#: Reduced chi2 of a first object fit above which it is restarted from neighbouring whole depths.
RESTART_RCHI2 = 3.0
RESTART_OFFSETS = (1, -1, 2, -2)
#: An object fit of a wall-like echo is restarted only while its χ² is below RIVAL × (the bottom's + threshold²).
RIVAL = 100.0
MASS_SEARCH = (-0.4, -0.25, -0.12, -0.05, 0.0, 0.05, 0.12, 0.25, 0.4)



#: Words of the warning that a significant residual remains beside a fitted object (code "residual_near_object").
NEARBY_RESIDUAL = "remains next to an object already fitted"

def table_guess(model, vi, T, A):
    """(depth, mass ratio) of the table whose single-object features best match arrival ``T``, peak ``A``."""
    d, m, Tm, Am = table_guess_grid(model, float(vi))
    cost = ((T - Tm) / 0.01) ** 2 + ((A - Am) / (0.1 * abs(A) + 1e-30)) ** 2
    i, j = np.unravel_index(np.argmin(cost), cost.shape)
    return float(d[i]), float(m[j])


def _overlaps(d0, objects, count):
    return any(abs(round(d0) - round(d)) < count + 1 for d, _ in objects)


def _align(ctx, objects, d0, masses, N, sel):
    """A (depth, mass) start consistent with the residual: for each starting mass one simulation's echo is
    cross-correlated with the residual over lags of ±0.5 time units; the lag (→ depth) and mass with the
    largest χ² reduction by a positive scaling win."""
    rm, v = ctx["rm"], ctx["v"]
    tq = rm.t[sel]
    dur = float(tq[-1]) + 4 * rm.fine
    cfg = [(int(round(d)), m) for d, m in objects]
    ref = rm.fine_signal(cfg, N, dur)
    ww = ctx["w"][sel]
    rw = (v[sel] - rm.at(ref, tq)) * ww
    step = min(ctx["dt"], 0.004)
    lags = np.arange(-0.5, 0.5 + step / 2, step)
    tf = np.arange(ref.size) * rm.fine
    d0 = float(np.clip(round(d0), 1, N - rm.count - 1))
    if not _overlaps(d0, objects, rm.count):
        rm.prefetch([(cfg + [(int(d0), m)], N, dur) for m in masses])     # the first run of each mass, at once
    best = None
    for m in masses:
        d = d0
        for _ in range(2):
            if _overlaps(d, objects, rm.count):
                break
            e = rm.fine_signal(cfg + [(int(d), m)], N, dur)
            k = min(e.size, ref.size)
            E = np.interp(tq[None, :] - lags[:, None], tf[:k], e[:k] - ref[:k], left=0.0, right=0.0)
            c = np.maximum(E @ rw, 0.0)
            i = int(np.argmax(c))
            gain = float(c[i] ** 2 / max(np.dot(E[i] * E[i], ww), 1e-300))
            d_new = float(np.clip(round(d + lags[i] / ctx["dT_dd"](d)), 1, N - rm.count - 1))
            if best is None or gain > best[0]:
                best = (gain, d_new, m)
            if d_new == d:
                break
            d = d_new
    return (best[1], best[2]) if best else (d0, masses[0])


def _mass_line_search(ctx, objects, d, m, N, sel):
    """The mass ratio, among ``m·exp(δ)`` on a coarse ladder, whose simulated record best fits the samples ``sel``
    with the object held at the whole depth nearest ``d`` (a start for Gauss–Newton out of a mass trap)."""
    rm, v, w = ctx["rm"], ctx["v"], ctx["w"]
    best, best_chi2 = m, math.inf
    rm.prefetch([([(int(round(o[0])), o[1]) for o in objects] + [(int(round(d)), m * math.exp(x))], N,
                  float(rm.t[-1]) + 2 * rm.fine) for x in MASS_SEARCH
                 if MASS_LADDER[0] <= m * math.exp(x) <= MASS_LADDER[-1] and (m * math.exp(x) > 1) == (m > 1)])
    for delta in MASS_SEARCH:
        mm = m * math.exp(delta)
        if not MASS_LADDER[0] <= mm <= MASS_LADDER[-1] or (mm > 1) != (m > 1):
            continue
        try:
            y = rm.signal([(int(round(o[0])), o[1]) for o in objects] + [(int(round(d)), mm)], N)
        except SceneError:
            continue
        chi2 = float(np.sum((v[sel] - np.asarray(y)[sel]) ** 2 * w[sel]))
        if chi2 < best_chi2:
            best, best_chi2 = mm, chi2
    return best


def _object_fit(ctx, objects, T, a, N, sel, ladder=False, rival=math.inf):
    """Best single-object fit of the echo at ``T`` (amplitude ``a``), or None if it points at a fitted object;
    a first fit whose χ² is not below ``rival`` is kept as it is (no restarts from neighbouring depths)."""
    d0, m0 = ctx["reach"].guess(ctx["vi"], T, a)      # over the whole reach, below the table too
    if "depth_map" in ctx:      # a medium other than the table's (a layered one): its depth of that arrival
        d0 = ctx["depth_map"](d0)
    if abs(math.log(m0)) < MIN_LNM:
        # an echo weaker than the table's weakest: mass 1 (no object) is a stationary point of the fit
        m0 = math.exp(math.copysign(MIN_LNM, a))
    # a wall-like echo may come from an object far outside the table's mass grid, which Gauss-Newton does
    # not reach from the table's guess: the ladder's masses of the echo's polarity are tried as starts too
    extra = tuple(m for m in MASS_LADDER if (m > 1) == (a > 0) and abs(math.log(m / m0)) > 0.5) if ladder else ()
    ds, ms = _align(ctx, objects, d0, (m0, 1.0 / m0) + extra, N, sel)
    if _overlaps(ds, objects, ctx["rm"].count):
        return None
    try:
        fr = fit_objects(ctx["rm"], ctx["v"], ctx["w"], objects + [(ds, ms)], [len(objects)], N, sel, rival=rival)
    except SceneError:         # the fit walked the object into a neighbour or past the chain's end
        return None
    if RESTART_RCHI2 * max(fr.n, 1) < fr.chi2 < rival:
        # Depth and mass trade off along a narrow valley with local minima a grain or two apart: a misfit
        # this large is tried again from the neighbouring whole depths, and the best fit is kept.
        d_fit, m_fit = fr.objects[-1]
        m_fit = _mass_line_search(ctx, objects, d_fit, m_fit, N, sel)
        for k in (0,) + RESTART_OFFSETS:
            start = (float(round(d_fit) + k), m_fit)
            if start[0] < 1 or start[0] + ctx["rm"].count > N or _overlaps(start[0], objects, ctx["rm"].count):
                continue
            try:
                alt = fit_objects(ctx["rm"], ctx["v"], ctx["w"], objects + [start], [len(objects)], N, sel)
            except SceneError:
                continue
            if alt.chi2 < fr.chi2:
                fr = alt
            if fr.chi2 / max(fr.n, 1) <= RESTART_RCHI2:
                break
    return fr, ds


def detect_all(ctx, warnings, notes):
    """Find the objects and the bottom of a record.

    Parameters
    ----------
    ctx : dict
        The inversion's context (record, model, banks, noise, floor, threshold; see :mod:`.multiecho`).
    warnings, notes : list of str
        Appended to.

    Returns
    -------
    objects : list of (float, float)
        (depth, mass ratio), shallowest first.
    zs : list of (float, float)
        (depth, detection statistic) of each object.
    bottom : dict or None
        ``N``, ``depth``, ``sigma``, ``T``, ``z`` of the bottom.
    N : int
        Chain length of the model.
    """
    rm, v, t = ctx["rm"], ctx["v"], ctx["t"]
    N = ctx["N_unbounded"]
    objects, zs, masks, fits = [], [], [], []
    bottom = None
    for _ in range(MAX_OBJECTS + 4):
        cur = rm.signal([(int(round(d)), m) for d, m in objects], N)
        r = v - cur
        fitted = cur - ctx["pristine"] if (objects or bottom) else None
        ctx["w"] = w = weights(ctx, fitted)
        ctx["floor_now"] = echo_floor(ctx, fitted)
        cand = candidate(ctx, r, w, bottom, masks)
        if cand is None:
            break
        T, a, z, kind, T_next = cand
        hi = min(T + WINDOW_AFTER, t[-1], T_next - 0.3 if T_next else np.inf)
        sel = (t >= T - WINDOW_BEFORE) & (t <= hi)
        chi_before = float(np.sum(r[sel] ** 2 * w[sel]))
        nb, A_wall = ctx["wall"](T) if bottom is None else (None, None)
        wall_like = nb is not None and (kind == "bottom" or (a * A_wall > 0 and a / A_wall > WALL_TRY))
        if kind == "bottom" and not wall_like:
            masks.append((T - 0.3, T + 1.0))
            notes.append(f"a wall-like echo at t = {T:.3f} after the bottom's was left unexplained")
            continue
        cut = not wall_like and bottom is None and truncated_wall_start(ctx, T) is not None
        if cut:
            nb, wall_like = truncated_wall_start(ctx, T), True      # the rise of a wall echo the record's end cuts
        if len(objects) >= MAX_OBJECTS:
            warnings.append(CodedWarning(f"stopped after {MAX_OBJECTS} objects with significant echoes left "
                                         f"(t = {T:.3f})", "objects_limit"))
            break
        if wall_like:
            nb = _align_bottom(ctx, objects, nb, N, sel)
            Nb, depth, sig, c2 = profile_wall(ctx, rm, v, w, objects, nb, sel, max_steps=BOTTOM_STEPS)
            c_bot = min(c2.values())
        # Restarts escape depth-mass traps a grain or two from the optimum; for the object alternative of a
        # wall-like echo they are spent only on a rival of the bottom (first fit within RIVAL of its χ²).
        rival = RIVAL * (c_bot + ctx["z_th"] ** 2) if wall_like else math.inf
        best = _object_fit(ctx, objects, T, a, N, sel, ladder=wall_like, rival=rival)
        if (not wall_like and nb is not None and best is not None
                and best[0].objects[-1][1] >= 0.9 * MASS_BOUNDS[1]):
            # An object at the mass bound is a wall: the bottom's echo, weakened by a heavy object above it
            # below the amplitude that makes an echo wall-like. It is profiled as the bottom from the fit's depth.
            wall_like = True
            nb = _align_bottom(ctx, objects, best[0].objects[-1][0], N, sel)
            Nb, depth, sig, c2 = profile_wall(ctx, rm, v, w, objects, nb, sel, max_steps=BOTTOM_STEPS)
            c_bot = min(c2.values())
        joint, fl = None, ctx["host_floor"]
        if wall_like:
            # the wall with an object whose echo overlaps its own (:mod:`.near_bottom`)
            joint = joint_bottom_fit(ctx, objects, (Nb, depth, sig, c2), sel, lambda o, T1, a1, n1, s1, c1:
                                     _object_fit(ctx, o, T1, a1, n1, s1, rival=c1), BOTTOM_STEPS)
            if joint is not None and joint["chi2"] < c_bot and not host_like(joint["fit"], floor=fl):
                Nb, depth, sig, c_bot = joint["N"], joint["depth"], joint["sigma"], joint["chi2"]
            else:
                joint = None
            wall_like = not cut or c_bot < chi_before - ctx["z_th"] ** 2   # a wall past the end must explain the tail
        if wall_like:
            c_obj = best[0].chi2 if best else np.inf
            at_bound = best is not None and best[0].objects[-1][1] >= 0.9 * MASS_BOUNDS[1]
            if c_obj < c_bot - ctx["z_th"] ** 2 and not at_bound:
                pass                  # an object: accepted below like any other
            else:
                if best is not None and c_obj < c_bot + ctx["z_th"] ** 2 and not at_bound:
                    d1, m1 = best[0].objects[-1]
                    warnings.append(CodedWarning(f"the echo at t = {T:.3f} was taken for the bottom (grain "
                                                 f"{depth:.1f}), but an object of mass ratio {m1:.3g} at depth "
                                                 f"{d1:.1f} fits it about as well", "bottom_or_object"))
                N = Nb
                _drop_below(objects, zs, fits, N, rm.count, warnings)
                for _ in range(REVISITS):
                    if not _revisit(ctx, objects, zs, fits, N, T, notes):
                        break
                    # objects the unbounded model had fitted into the bottom's echo are gone or refitted with
                    # the bottom in the model: the chain length is profiled again with them
                    w = weights(ctx, rm.signal([(int(round(d)), m) for d, m in objects], N) - ctx["pristine"])
                    N_old = Nb
                    Nb, depth, sig, _ = profile_wall(ctx, rm, v, w, objects, Nb, sel, max_steps=BOTTOM_STEPS)
                    N = Nb
                    _drop_below(objects, zs, fits, N, rm.count, warnings)
                    if Nb == N_old:
                        break
                if joint is not None:
                    add_by_depth(objects, zs, fits, joint["fit"].objects[-1], joint["z"], joint["fit"])
                # the objects were searched down to the wall: the window's end bounds the searched depths
                bottom = dict(N=Nb, depth=depth, sigma=sig, T=float(T), z=float(z), searched_to=float(t[sel][-1]))
                continue
        if best is None:
            masks.append((T - 0.3, T + 0.3))
            if abs(z) > 2 * ctx["z_th"]:
                warnings.append(CodedWarning(f"a significant echo at t = {T:.3f} (z = {z:.1f}) {NEARBY_RESIDUAL}: "
                                             "objects closer than their echoes' length are reported as one",
                                             "residual_near_object"))
            else:
                notes.append(f"an echo at t = {T:.3f} (z = {z:.1f}) points at an object already fitted; masked")
            continue
        if not objects:
            best = _count_search(ctx, best, T, a, N, sel, warnings)
            rm = ctx["rm"]
        fr = best[0]
        d1, m1 = fr.objects[-1]
        gain = chi_before - fr.chi2
        z_fit = fitted_statistic(ctx, r[sel], fr.model - cur[sel], w[sel], T)
        if not (gain > 0 and abs(z_fit) > ctx["z_one"] and abs(d1 - best[1]) < 30 and 1 <= d1 < N - rm.count - 1):
            masks.append((T - 0.3, T + 0.3))
            notes.append(f"an echo at t = {T:.3f} (z = {z:.1f}) could not be fitted as an object "
                         f"(chi2 gain {gain:.3g}, fitted echo's z = {z_fit:.3g}); masked")
            continue
        if host_like(fr, floor=ctx["host_floor"]):
            # A fit the record cannot tell from a host grain explains a residual (a neighbour's tail, model
            # error), not an object; kept, it would be refitted jointly with that neighbour and pull it off.
            masks.append((T - 0.3, T + 0.3))
            notes.append(f"an echo at t = {T:.3f} (z = {z:.1f}) fits only a host-like mass ratio ({m1:.4g} at "
                         f"{d1:.1f}); masked")
            continue
        fr = refine_shape(ctx, objects, fr, N, sel)      # a shape the window calls for enters the model
        rm = ctx["rm"]
        add_by_depth(objects, zs, fits, fr.objects[-1], float(z), fr)
    ctx["sequential_fits"] = fits
    return objects, zs, bottom, N


def _align_bottom(ctx, objects, nb, N, sel):
    """A chain length to start the bottom's χ² profile from: the wall lookup's ``nb`` ignores the objects
    above, which move the bottom echo by up to tens of grains, and the profile, oscillating with the echo's
    period, would settle a period away. The echo simulated at ``nb`` (``objects`` in the model, ``N`` the
    unbounded chain) is shifted by up to :data:`BOTTOM_LAGS` against the residual, unscaled (its amplitude is
    the wall's); the best shift gives the next length, while it moves (:data:`BOTTOM_ALIGN` simulations at
    most). The simulated length of least χ² is returned: never a worse start than the lookup's."""
    rm, v = ctx["rm"], ctx["v"]
    tq = rm.t[sel]
    dur = float(tq[-1]) + 4 * rm.fine
    cfg = [(int(round(d)), m) for d, m in objects]
    lowest = max([d + rm.count + 2 for d, _ in cfg], default=rm.count + 3)
    ref = rm.fine_signal(cfg, N, dur)
    ww = ctx["w"][sel]
    r = v[sel] - rm.at(ref, tq)
    step = min(ctx["dt"], 0.004)
    lags = np.arange(-BOTTOM_LAGS, BOTTOM_LAGS + step / 2, step)
    tf = np.arange(ref.size) * rm.fine
    n0 = max(int(round(nb)), lowest)
    best = (math.inf, n0)
    for _ in range(BOTTOM_ALIGN):
        e = rm.fine_signal(cfg, n0, dur)
        k = min(e.size, ref.size)
        c0 = float(np.sum((r - rm.at(e[:k] - ref[:k], tq)) ** 2 * ww))
        if c0 < best[0]:       # a shift only predicts the χ² of another length: each start tried is simulated
            best = (c0, n0)
        E = np.interp(tq[None, :] - lags[:, None], tf[:k], e[:k] - ref[:k], left=0.0, right=0.0)
        chi2 = np.sum((r[None, :] - E) ** 2 * ww[None, :], axis=1)
        n1 = max(int(round(n0 + lags[int(np.argmin(chi2))] / ctx["dT_dd"](n0))), lowest)
        if n1 == n0:
            break
        n0 = n1
    return best[1]


def _count_search(ctx, best, T, a, N, sel, warnings):
    """The first object's fit with the grain count that explains its echo.

    When the table's count leaves a misfit beyond :data:`COUNT_RCHI2` (reduced χ² over the fit's samples), the
    object is refitted with each count of :data:`COUNTS`; another count replaces the table's (for the whole
    record: the model holds one count) only if it lowers χ² by more than the detection threshold² and to
    less than :data:`COUNT_GAIN` of the table count's, so a record the table's count explains keeps it.
    Returns the chosen ``(ObjectFit, start depth)``."""
    rm = ctx["rm"]
    fr = best[0]
    if fr.chi2 / max(fr.n - 2, 1) <= COUNT_RCHI2:
        return best
    tried = {rm.count: (best, rm)}
    for c in COUNTS:
        if c in tried:
            continue
        ctx["rm"] = rm_c = rm.with_count(c)
        try:
            b = _object_fit(ctx, [], T, a, N, sel, rival=fr.chi2)     # only a count beating the table's matters
        finally:
            ctx["rm"] = rm
        if b is not None:
            tried[c] = (b, rm_c)
    c_best = min(tried, key=lambda c: tried[c][0][0].chi2)
    c2 = tried[c_best][0][0].chi2
    if c_best == rm.count or c2 > fr.chi2 - ctx["z_th"] ** 2 or c2 > COUNT_GAIN * fr.chi2:
        return best
    b, rm_c = tried[c_best]
    ctx["rm"] = rm_c
    grains = f"{c_best} grain" + ("" if c_best == 1 else "s")
    warnings.append(CodedWarning(f"the echo at t = {T:.3f} is explained by objects of {grains}, not the table's "
                                 f"{rm.count} (reduced chi2 {b[0].chi2 / max(b[0].n - 2, 1):.3g} against "
                                 f"{fr.chi2 / max(fr.n - 2, 1):.3g}): the record's objects were modelled with that "
                                 "count", "count_fitted"))
    return b


def host_like(fr, z=HOST_Z, floor=0.0):
    """Whether the last free object of a fit has a mass ratio within ``z`` of its spread (the fit's
    covariance scaled by ``max(1, χ²/ν)``, with ``floor`` in quadrature: the ln m model floor in a fitted
    medium, none in the table's, whose detection floor already holds the model's error) of the host's, 1."""
    lnm = math.log(fr.objects[fr.free[-1]][1])
    var = float(fr.cov[-1, -1])
    if not (math.isfinite(var) and var >= 0):
        return False
    scale = max(1.0, fr.chi2 / max(fr.n - fr.cov.shape[0], 1))
    return abs(lnm) <= z * math.hypot(math.sqrt(var * scale), floor)


def _revisit(ctx, objects, zs, fits, N, T_b, notes):
    """Objects fitted before the bottom (echo at ``T_b``) was known, with an unbounded chain, seen again
    with the chain of ``N`` grains: those whose echoes arrive with the bottom's (within
    :data:`WINDOW_BEFORE`) were fits of its leading edge and are dropped (their echoes are re-examined with the
    bottom in the model); those whose fit windows reached its onset are refitted with the bottom in the model.
    Returns whether any object was dropped or moved by more than 0.01 grain."""
    rm, v, t = ctx["rm"], ctx["v"], ctx["t"]
    arrivals = [float(fr.arrivals[fr.free[-1]]) for fr in fits]
    gone = [i for i, T in enumerate(arrivals) if T > T_b - WINDOW_BEFORE]
    for i in gone:
        notes.append(f"a fit at depth {objects[i][0]:.1f} (echo at t = {arrivals[i]:.3f}) was part of the bottom's "
                     "echo: dropped, and its echo examined again with the bottom in the model")
    changed = bool(gone)
    keep = [i for i in range(len(objects)) if i not in gone]
    objects[:] = [objects[i] for i in keep]
    zs[:] = [zs[i] for i in keep]
    fits[:] = [fits[i] for i in keep]
    arrivals = [arrivals[i] for i in keep]
    cfg = lambda: [(int(round(d)), m) for d, m in objects]          # noqa: E731
    for i, T in enumerate(arrivals):
        if T + WINDOW_AFTER < T_b - 1.0:
            continue                   # its window ended before the bottom's echo began: its fit stands
        w = weights(ctx, rm.signal(cfg(), N) - ctx["pristine"])
        nxt = [a for a in arrivals if a > T + 0.5]
        hi = min(T + WINDOW_AFTER, t[-1], (min(nxt) - 0.3) if nxt else np.inf)
        sel = (t >= T - WINDOW_BEFORE) & (t <= hi)
        try:
            fr = fit_objects(rm, v, w, list(objects), [i], N, sel)
        except SceneError:
            continue
        changed = changed or abs(fr.objects[i][0] - objects[i][0]) > 0.01
        objects[i] = fr.objects[i]
        fits[i] = fr
    return changed


def _drop_below(objects, zs, fits, N, count, warnings):
    """Remove objects the bottom leaves no room for (fitted before the bottom was known)."""
    keep = [i for i, o in enumerate(objects) if o[0] < N - count]
    for i, o in enumerate(objects):
        if i not in keep:
            warnings.append(CodedWarning(f"an echo first fitted as an object at {o[0]:.1f} lies below the bottom "
                                         f"found at {N}: dropped", "object_below_bottom"))
    objects[:] = [objects[i] for i in keep]
    zs[:] = [zs[i] for i in keep]
    fits[:] = [fits[i] for i in keep]


def wall_lookup(bd, vi):
    """``T → (chain length, wall echo's signed peak)`` from bottom data, or a lookup that finds nothing."""
    if bd is None:
        return lambda T: (None, None)
    return lambda T: bd.wall_at(vi, T)


def dT_dd(tt):
    """Round-trip time per grain at depth ``d`` from a one-way travel-time array ``tt`` (grain 1 first)."""
    steps = np.diff(tt)

    def f(d):
        return 2.0 * float(np.interp(d, np.arange(1, steps.size + 1), steps))
    return f

