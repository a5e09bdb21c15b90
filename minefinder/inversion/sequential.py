"""Sequential detection with the simulator in the loop: the earliest significant echo first.

:func:`detect_all` loops:

1. residual ``r = v − model(objects so far, N)`` (N unbounded until the bottom is found; the model holds every
   surface multiple and everything after the bottom, so they never look like new objects);
2. matched-filter scan of ``r`` (:class:`~.detection.TemplateBank`: the table's object templates and the
   bottom templates) against noise² + floor² + (κ·envelope of the fitted echoes)²; the earliest lobe of a
   significant cluster, then its strongest peak;
3. a wall-like echo (amplitude near the bottom's at that arrival) is fitted both as the bottom (χ² profile
   over N) and as an object from a ladder of starting masses; the bottom wins unless the object fits
   significantly better, and a near tie is warned about — the bottom is never reported as an object and an
   object is never silently taken for the bottom;
4. otherwise an object: table guess → alignment by cross-correlation with one simulation → least squares in
   (depth, ln m) with the simulator (:func:`~.simfit.fit_objects`); kept only if the fitted echo, used as
   the scan's template (floor included, :func:`fitted_statistic`), is significant at the single-trial level
   (the scan already chose the location at the stated level), else the region is masked;
5. stop when nothing significant remains.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SceneError
from .detection import local_peaks
from .simfit import MASS_BOUNDS, fit_objects, profile_bottom

#: Model error of fitted echoes per sample, relative to their envelope.
KAPPA = 2e-3
#: Model floor per unit impulse: late, and in the head wave (before HEAD_FLOOR_END).
FLOOR, FLOOR_HEAD, HEAD_FLOOR_END = 2e-6, 3e-5, 1.5
#: Cluster span and relative lobe level of the earliest-echo rule (time units, fraction of the largest |z|).
CLUSTER, LOBE = 1.2, 0.25
#: Bottom-bank amplitude / the wall's that makes a candidate bottom-like; object-bank amplitude / wall's above
#: which the bottom hypothesis is also tried.
BOTTOM_RATIO, WALL_TRY = (0.55, 1.8), 0.3
#: Fit window around a candidate's arrival (time units).
WINDOW_BEFORE, WINDOW_AFTER = 0.6, 2.5
MAX_OBJECTS = 8
#: Grain counts tried for an object whose echo the table's count does not explain (reduced χ² above
#: COUNT_RCHI2 over its fit's samples).
COUNTS, COUNT_RCHI2 = tuple(range(1, 9)), 3.0
#: Another count must also cut χ² to this fraction: an echo no count explains (a misfit of another cause)
#: keeps the table's count and its misfit warning.
COUNT_GAIN = 0.25
#: Smallest |ln m| a fit starts from.
MIN_LNM = 0.05
#: Starting masses tried when an echo may be the bottom (a heavy object far outside the table's grid).
MASS_LADDER = (0.2, 0.5, 2.0, 5.0, 10.0)


#: Reduced chi2 of a first object fit above which it is restarted from neighbouring whole depths.
RESTART_RCHI2 = 3.0
RESTART_OFFSETS = (1, -1, 2, -2)
MASS_SEARCH = (-0.4, -0.25, -0.12, -0.05, 0.0, 0.05, 0.12, 0.25, 0.4)


def envelope(y, dt, half=0.1):
    """Running maximum of ``|y|`` over ±``half`` time units (shape like ``y``)."""
    from numpy.lib.stride_tricks import sliding_window_view

    k = max(int(half / dt), 1)
    return sliding_window_view(np.pad(np.abs(y), (k, k)), 2 * k + 1).max(axis=1)


def weights(ctx, echoes=None):
    """Inverse per-sample variance: noise, the model floor and κ·envelope of the fitted echoes."""
    var = ctx["sigma"] ** 2 + ctx["floor"] ** 2
    if echoes is not None:
        var = var + (KAPPA * envelope(echoes, ctx["dt"])) ** 2
    return 1.0 / np.maximum(var, 1e-300)


def table_guess(model, vi, T, A):
    """(depth, mass ratio) of the table whose single-object features best match arrival ``T``, peak ``A``."""
    d = np.linspace(model.depth[0], model.depth[-1], 1200)
    m = np.exp(np.linspace(model.log_m[0], model.log_m[-1], 41))
    Tm, Am = model.features(vi, d[:, None], m[None, :])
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


def _object_fit(ctx, objects, T, a, N, sel, ladder=False):
    """Best single-object fit of the echo at ``T`` (amplitude ``a``), or None if it points at a fitted object."""
    d0, m0 = table_guess(ctx["model"], ctx["vi"], T, a)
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
        fr = fit_objects(ctx["rm"], ctx["v"], ctx["w"], objects + [(ds, ms)], [len(objects)], N, sel)
    except SceneError:         # the fit walked the object into a neighbour or past the chain's end
        return None
    if fr.chi2 / max(fr.n, 1) > RESTART_RCHI2:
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
        ctx["w"] = w = weights(ctx, cur - ctx["pristine"] if (objects or bottom) else None)
        cand = _candidate(ctx, r, w, bottom, masks)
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
        if len(objects) >= MAX_OBJECTS:
            warnings.append(f"stopped after {MAX_OBJECTS} objects with significant echoes left (t = {T:.3f})")
            break
        best = _object_fit(ctx, objects, T, a, N, sel, ladder=wall_like)
        if wall_like:
            Nb, depth, sig, c2 = profile_bottom(rm, v, w, objects, int(round(nb)), sel)
            c_bot = min(c2.values())
            c_obj = best[0].chi2 if best else np.inf
            at_bound = best is not None and best[0].objects[-1][1] >= 0.9 * MASS_BOUNDS[1]
            if c_obj < c_bot - ctx["z_th"] ** 2 and not at_bound:
                pass                  # an object: accepted below like any other
            else:
                if best is not None and c_obj < c_bot + ctx["z_th"] ** 2 and not at_bound:
                    d1, m1 = best[0].objects[-1]
                    warnings.append(f"the echo at t = {T:.3f} was taken for the bottom (grain {depth:.1f}), but an "
                                    f"object of mass ratio {m1:.3g} at depth {d1:.1f} fits it about as well")
                bottom = dict(N=Nb, depth=depth, sigma=sig, T=float(T), z=float(z))
                N = Nb
                _drop_below(objects, zs, fits, N, rm.count, warnings)
                continue
        if best is None:
            masks.append((T - 0.3, T + 0.3))
            if abs(z) > 2 * ctx["z_th"]:
                warnings.append(f"a significant echo at t = {T:.3f} (z = {z:.1f}) remains next to an object "
                                "already fitted: objects closer than their echoes' length are reported as one")
            else:
                notes.append(f"an echo at t = {T:.3f} (z = {z:.1f}) points at an object already fitted; masked")
            continue
        if not objects:
            best = _count_search(ctx, best, T, a, N, sel, notes)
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
        objects.append((d1, m1))
        zs.append((d1, float(z)))
        fits.append(fr)
        order = np.argsort([o[0] for o in objects])
        objects[:] = [objects[i] for i in order]
        zs[:] = [zs[i] for i in order]
        fits[:] = [fits[i] for i in order]
    ctx["sequential_fits"] = fits
    return objects, zs, bottom, N


def _count_search(ctx, best, T, a, N, sel, notes):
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
            b = _object_fit(ctx, [], T, a, N, sel)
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
    notes.append(f"the echo at t = {T:.3f} is explained by objects of {c_best} grains, not the table's {rm.count} "
                 f"(reduced chi2 {b[0].chi2 / max(b[0].n - 2, 1):.3g} against {fr.chi2 / max(fr.n - 2, 1):.3g}): "
                 "the record's objects were modelled with that count")
    return b


def fitted_statistic(ctx, r, e, w, T):
    """The scan's statistic with the fitted echo as its template: ``z = â / sqrt(1/Σs²w + floor(T)²)`` for
    ``s = e / max|e|`` and ``â = Σswr / Σs²w`` (``r``, ``e``, ``w`` over the fit's samples, shape (n,)).

    The location was already chosen by the scan at the stated false-alarm level, so this only confirms that
    the fit explains the candidate, at the single-trial level. Unlike the χ² gain it carries the model floor
    (correlated, not averaged down by the samples): a record that differs from the model only by the
    simulator's own error never confirms an object, while on noise it passes as often as the scan's peak.
    """
    peak = float(np.max(np.abs(e))) if e.size else 0.0
    if not peak > 0:
        return 0.0
    s = e / peak
    den = float(np.dot(s * s, w))
    if not den > 0:
        return 0.0
    k = min(max(int(round(T / ctx["dt"])), 0), ctx["floor"].size - 1)
    return float(np.dot(s * w, r) / den / math.sqrt(1.0 / den + ctx["floor"][k] ** 2))


def _drop_below(objects, zs, fits, N, count, warnings):
    """Remove objects the bottom leaves no room for (fitted before the bottom was known)."""
    keep = [i for i, o in enumerate(objects) if o[0] < N - count]
    for i, o in enumerate(objects):
        if i not in keep:
            warnings.append(f"an echo first fitted as an object at {o[0]:.1f} lies below the bottom found at {N}: "
                            "dropped")
    objects[:] = [objects[i] for i in keep]
    zs[:] = [zs[i] for i in keep]
    fits[:] = [fits[i] for i in keep]


def _candidate(ctx, r, w, bottom, masks):
    """Earliest significant echo in the residual: (T, a, z, kind, T of the next separate peak) or None."""
    found = []
    t_hi = ctx["t_hi"] if bottom is None else min(ctx["t_hi"], bottom["T"] - 0.4)
    res = ctx["obank"].scan(r, w, ctx["floor"], ctx["t_lo"], t_hi)
    if res is not None:
        for i in local_peaks(res["z"], ctx["z_th"]):
            found.append((float(res["t"][i]), float(res["a"][i]), float(res["z"][i]), "object"))
    if bottom is None and ctx["bbank"] is not None:
        resb = ctx["bbank"].scan(r, w, ctx["floor"], ctx["t_lo_b"], ctx["t"][-1] - 0.15)
        if resb is not None:
            for i in local_peaks(resb["z"], ctx["z_th"]):
                T, a = float(resb["t"][i]), float(resb["a"][i])
                n, A_wall = ctx["wall"](T)
                if n is not None and a * A_wall > 0 and BOTTOM_RATIO[0] <= a / A_wall <= BOTTOM_RATIO[1]:
                    found.append((T, a, float(resb["z"][i]), "bottom"))
    found = [f for f in found if not any(lo <= f[0] <= hi for lo, hi in masks)]
    if not found:
        return None
    found.sort()
    # the earliest lobe that matters: |z| at least LOBE × the largest within CLUSTER after it (precursor
    # correlations and noise lobes ahead of a strong echo are far weaker), then its strongest neighbour
    for f in found:
        near = [g for g in found if f[0] <= g[0] <= f[0] + CLUSTER]
        if abs(f[2]) >= LOBE * max(abs(g[2]) for g in near):
            break
    lobe = [g for g in found if f[0] <= g[0] <= f[0] + 0.25]
    bott = [g for g in near if g[3] == "bottom"]
    best = max(bott or lobe, key=lambda g: abs(g[2]))
    later = [g[0] for g in found if g[0] > best[0] + 0.5 and abs(g[2]) >= LOBE * abs(best[2])]
    return best[0], best[1], best[2], best[3], (min(later) if later else None)


def first_statistic(ctx, r, w, t_hi=None):
    """Largest |z| of the object scan of the residual ``r`` up to ``t_hi`` (0 when nothing is scanned)."""
    t_hi = ctx["t_hi"] if t_hi is None else min(t_hi, ctx["t_hi"])
    res = ctx["obank"].scan(r, w, ctx["floor"], ctx["t_lo"], t_hi)
    return float(np.max(np.abs(res["z"]))) if res is not None and res["z"].size else 0.0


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

