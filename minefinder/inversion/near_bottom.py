"""The chain's bottom with what lies next to its echo in a record: an object just above the wall, whose echo
overlaps the wall's, and a record that ends on the wall echo's rise.

**An object just above the bottom.** Twenty grains above the wall of a 1000-grain chain, an object's echo
arrives 0.45 time units before the wall's, which is four times stronger and as long: the two overlap, and
neither the wall alone nor a single object explains their sum. A single object is more flexible than the
wall (it has a mass to fit), so a very heavy object (mass ratio ~100, as reflective as the wall) wins a
comparison against the wall alone, and the chain is read 60 grains too long. :func:`joint_bottom_fit` gives
the bottom hypothesis the same freedom: the residual of the wall alone is scanned over the fit's window with
the object templates, the strongest significant echo is fitted as an object with the wall in the model, and
the chain length and that object are then fitted in turn (:data:`JOINT_ROUNDS`). The bottom's χ² is the
joint one when it is lower by more than the detection threshold²; the object is kept only if it passes the
tests of any object (its fitted echo significant at the single-trial level, its mass distinguishable from
the host's).

**A record that ends on the bottom echo's rise.** When the record stops at (or shortly after) the onset of
the wall's echo, the only trace of the bottom is the rise of its leading lobe, far weaker than the wall
echo's peak, so its amplitude is not wall-like; modelled without a bottom, that rise is read as objects
(phantoms 10–30 grains above the wall). :func:`truncated_wall_start` names the chain length whose wall echo
peaks just after the record's end for a candidate within :data:`TAIL_SPAN` of the end: that echo is tried
as the bottom like any wall-like echo (the bottom wins unless an object fits significantly better).
"""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import SceneError
from .scan import CLUSTER, echo_floor, fitted_statistic
from .simfit import fit_objects, profile_bottom

#: Rounds of profiling the chain length and refitting the object above the wall, in turn.
JOINT_ROUNDS = 3
#: Chain lengths (grains from the wall alone's) beside whose wall the object above it is first fitted.
LENGTH_OFFSETS = (0, 1, -1, 2, -2)
#: Reduced χ² of the object's fit beside the wall up to which its start from the residual's strongest echo
#: stands; beyond it starts on a grid (:func:`_grid_start`) are simulated too.
GOOD_RCHI2 = 3.0
#: Grains above the wall, their step, and the mass ratios of the grid of starts.
GRID_SPAN, GRID_STEP, GRID_MASSES = 24, 2, (0.5, 2.0)
#: Fraction of the wall alone's χ² the joint fit must come below: an object beside the wall is taken only when it
#: explains most of what the wall alone leaves (an object on the wall, which neither model holds, gained < 3×).
EXPLAINED = 0.1
#: Time units after the joint window's start from which its residual is scanned (an echo's rise to its peak).
SCAN_AFTER = 0.6
#: Time units before a record's end within which a candidate may be the rise of a wall echo cut by the end
#: (the wall echo's leading lobe rises over ~0.5 time units from onset to peak on the shipped media).
TAIL_SPAN = 0.8
#: Time units after the record's end at which the cut wall echo's leading peak is first sought.
TAIL_LEAD = 0.3


def _cfg(objects):
    return [(int(round(d)), m) for d, m in objects]


def joint_bottom_fit(ctx, objects, bottom_fit, sel, fit_one, steps):
    """The bottom fitted together with an object whose echo overlaps the wall's (see the module docstring).

    Parameters
    ----------
    ctx : dict
        The inversion's context (:mod:`.multiecho`); ``ctx["w"]`` are the weights the rival fits used.
    objects : list of (float, float)
        (depth, mass ratio) of the objects found so far.
    bottom_fit : tuple
        ``(N, depth, sigma, chi2)`` of the wall alone (:func:`~.simfit.profile_bottom`).
    sel : ndarray of bool, shape (M,)
        Samples of the wall-like echo's fit window.
    fit_one : callable
        ``fit_one(objects, T, a, N, sel, rival) -> (ObjectFit, start depth) or None``: a single new object's fit
        of an echo at ``T`` of amplitude ``a`` in a chain of ``N`` grains (``rival``: the χ² to beat).
    steps : int
        Most steps of each chain-length profile.

    Returns
    -------
    dict or None
        ``N``, ``depth``, ``sigma``, ``chi2`` (of the joint fit over ``sel``), ``fit`` (the object's
        :class:`~.simfit.ObjectFit`, the object last in its ``objects``), ``z`` (its scan statistic); None
        when no significant echo is left beside the wall's, or the joint fit is not better by more than the
        detection threshold².
    """
    rm, v, t = ctx["rm"], ctx["v"], ctx["t"]
    N0 = bottom_fit[0]
    z_th2 = ctx["z_th"] ** 2
    w = ctx["w"]
    # The scan's earliest-echo rule passes over an object's echo up to CLUSTER before the wall's (far weaker
    # than the wall's, it is taken for its precursor): the joint fit's window starts that much earlier.
    ext = sel | ((t >= t[sel][0] - CLUSTER) & (t <= t[sel][0]))
    in_sel = sel[ext]
    tq = t[ext]
    # The wall alone is read a grain or so off by the object's echo inside its own, and the object fitted
    # beside a misplaced wall takes a wrong mass: the object is fitted beside walls of neighbouring lengths.
    alone = rm.signal(_cfg(objects), N0)
    c_alone = float(np.sum((v - alone)[ext] ** 2 * w[ext]))
    if c_alone <= z_th2:
        return None         # the acceptance rule below asks for a χ² under c_alone − z_th², and χ² ≥ 0
    got, z, N = None, 0.0, N0
    for dn in LENGTH_OFFSETS:
        if got is not None and got[0].chi2 <= GOOD_RCHI2 * got[0].n:
            break           # explained to the noise: the profile below moves the wall to its best length
        n = N0 + dn
        cur = alone if dn == 0 else rm.signal(_cfg(objects), n)
        res = ctx["obank"].scan(v - cur, w, echo_floor(ctx, cur - ctx["pristine"]), float(tq[0]) + SCAN_AFTER,
                                float(tq[-1]))
        if res is None or not res["z"].size:
            continue
        i = int(np.argmax(np.abs(res["z"])))
        if abs(res["z"][i]) < ctx["z_th"]:
            continue
        rival = got[0].chi2 if got is not None else math.inf
        try:
            f = fit_one(list(objects), float(res["t"][i]), float(res["a"][i]), n, ext, rival)
        except SceneError:
            continue
        if f is not None and f[0].chi2 < rival:
            got, z, N = f, float(res["z"][i]), n
    if got is None or got[0].chi2 > GOOD_RCHI2 * got[0].n:
        # An object a dozen grains above the wall echoes inside the wall's leading lobe, where the residual's
        # strongest peak is the misplaced wall's: its start is sought on a grid of simulated objects instead.
        start = _grid_start(ctx, objects, N0, ext)
        try:
            f = None if start is None else fit_objects(rm, v, w, list(objects) + [start[1:]], [len(objects)],
                                                       start[0], ext)
        except SceneError:
            f = None
        if f is not None and (got is None or f.chi2 < got[0].chi2):
            got, z, N = (f, start[1]), None, start[0]
    if got is None:
        return None
    fr = got[0]
    objs = list(fr.objects)
    k = len(objs) - 1
    depth, sigma = float(N), 1.0
    for _ in range(JOINT_ROUNDS):
        N_new, depth, sigma, _ = profile_bottom(rm, v, w, objs, N, ext, max_steps=steps)
        try:
            fr = fit_objects(rm, v, w, objs, [k], N_new, ext)
        except SceneError:          # the profile left the object no room above the wall
            return None
        objs = list(fr.objects)
        if N_new == N:
            break
        N = N_new
    if not fr.chi2 < min(c_alone - z_th2, EXPLAINED * c_alone):
        return None         # no object beside the wall explains its echo (one on the wall, a softer wall): no gain
    # the object's echo on the record minus the model of everything else (the wall included)
    rest = rm.at(rm.fine_signal(_cfg(objs[:k]), N, float(tq[-1]) + 4 * rm.fine), tq)
    # confirmed at the single-trial level with the wall's echo in the amplitude floor (its model error too)
    walled = dict(ctx, floor_now=echo_floor(ctx, rm.signal(_cfg(objs), N) - ctx["pristine"]))
    z_fit = fitted_statistic(walled, v[ext] - rest, fr.model - rest, w[ext], float(fr.arrivals[k]))
    if abs(z_fit) <= ctx["z_one"]:
        return None
    # compared with the rival hypotheses on their own samples
    chi2 = float(np.sum((v[sel] - fr.model[in_sel]) ** 2 * w[sel]))
    return dict(N=int(N), depth=float(depth), sigma=float(sigma), chi2=chi2, fit=fr, z=z_fit if z is None else z)


def _grid_start(ctx, objects, N0, ext):
    """(chain length, depth, mass ratio) of least χ² over ``ext`` among simulated objects at every
    :data:`GRID_STEP`-th depth within :data:`GRID_SPAN` grains above the wall, of the masses :data:`GRID_MASSES`,
    beside walls within a grain of the length the wall alone (``N0`` grains) implies behind such an object;
    None when no depth is free."""
    rm, v, w = ctx["rm"], ctx["v"], ctx["w"]
    tq = ctx["t"][ext]
    dur = float(tq[-1]) + 4 * rm.fine
    cfg = _cfg(objects)
    depths = [d for d in range(N0 - GRID_SPAN, N0 - rm.count - 1, GRID_STEP)
              if d >= 1 and all(abs(d - o) >= rm.count + 1 for o, _ in cfg)]
    # The wall alone is read later behind a heavy object, earlier behind a light one: by the object's extra
    # transit time, about count·(√m − 1) grains' worth (2 grains for 5 grains of mass 2, −1.5 for 0.5).
    reqs = [(cfg + [(d, m)], n + int(round(N0 - rm.count * (math.sqrt(m) - 1.0))), dur)
            for n in (-1, 0, 1) for d in depths for m in GRID_MASSES]
    rm.prefetch(reqs)
    best = None
    for c, n, _ in reqs:
        try:
            y = rm.at(rm.fine_signal(c, n, dur), tq)
        except SceneError:
            continue
        chi2 = float(np.sum((v[ext] - y) ** 2 * w[ext]))
        if best is None or chi2 < best[0]:
            best = (chi2, n, float(c[-1][0]), float(c[-1][1]))
    return None if best is None else best[1:]


def add_by_depth(objects, zs, fits, obj, z, fit):
    """Append an object ``(depth, mass)``, its detection statistic and its fit to the three parallel lists,
    which are kept shallowest first."""
    objects.append(tuple(obj))
    zs.append((float(obj[0]), float(z)))
    fits.append(fit)
    order = np.argsort([o[0] for o in objects])
    for a in (objects, zs, fits):
        a[:] = [a[i] for i in order]


def truncated_wall_start(ctx, T):
    """Chain length whose wall echo peaks :data:`TAIL_LEAD` after the record's end, when the candidate at ``T``
    lies within :data:`TAIL_SPAN` of that end and may be the rise of a wall echo the end cuts; else None."""
    t_end = float(ctx["t"][-1])
    if T < t_end - TAIL_SPAN:
        return None
    n, _ = ctx["wall"](t_end + TAIL_LEAD)
    return None if n is None or not math.isfinite(n) else float(n)
