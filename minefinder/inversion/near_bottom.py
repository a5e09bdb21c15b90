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
from .scan import echo_floor, fitted_statistic
from .simfit import fit_objects, profile_bottom

#: Rounds of profiling the chain length and refitting the object above the wall, in turn.
JOINT_ROUNDS = 3
#: Chain lengths (grains from the wall alone's) beside whose wall the object above it is first fitted.
LENGTH_OFFSETS = (0, 1, -1, 2, -2)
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
    N0, _, _, c2 = bottom_fit
    c_alone = min(c2.values())
    z_th2 = ctx["z_th"] ** 2
    w = ctx["w"]
    tq = t[sel]
    # The wall alone is read a grain or so off by the object's echo inside its own, and the object fitted
    # beside a misplaced wall takes a wrong mass: the object is fitted beside walls of neighbouring lengths.
    got, z, N = None, 0.0, N0
    for dn in LENGTH_OFFSETS:
        n = N0 + dn
        cur = rm.signal(_cfg(objects), n)
        res = ctx["obank"].scan(v - cur, w, echo_floor(ctx, cur - ctx["pristine"]), float(tq[0]), float(tq[-1]))
        if res is None or not res["z"].size:
            continue
        i = int(np.argmax(np.abs(res["z"])))
        if abs(res["z"][i]) < ctx["z_th"]:
            continue
        rival = got[0].chi2 if got is not None else math.inf
        try:
            f = fit_one(list(objects), float(res["t"][i]), float(res["a"][i]), n, sel, rival)
        except SceneError:
            continue
        if f is not None and f[0].chi2 < rival:
            got, z, N = f, float(res["z"][i]), n
    if got is None:
        return None
    fr = got[0]
    objs = list(fr.objects)
    k = len(objs) - 1
    depth, sigma = float(N), 1.0
    for _ in range(JOINT_ROUNDS):
        N_new, depth, sigma, _ = profile_bottom(rm, v, w, objs, N, sel, max_steps=steps)
        try:
            fr = fit_objects(rm, v, w, objs, [k], N_new, sel)
        except SceneError:          # the profile left the object no room above the wall
            return None
        objs = list(fr.objects)
        if N_new == N:
            break
        N = N_new
    if not fr.chi2 < c_alone - z_th2:
        return None
    # the object's echo on the record minus the model of everything else (the wall included)
    rest = rm.at(rm.fine_signal(_cfg(objs[:k]), N, float(tq[-1]) + 4 * rm.fine), tq)
    z_fit = fitted_statistic(ctx, v[sel] - rest, fr.model - rest, w[sel], float(fr.arrivals[k]))
    if abs(z_fit) <= ctx["z_one"]:
        return None
    return dict(N=int(N), depth=float(depth), sigma=float(sigma), chi2=float(fr.chi2), fit=fr, z=z)


def truncated_wall_start(ctx, T):
    """Chain length whose wall echo peaks :data:`TAIL_LEAD` after the record's end, when the candidate at ``T``
    lies within :data:`TAIL_SPAN` of that end and may be the rise of a wall echo the end cuts; else None."""
    t_end = float(ctx["t"][-1])
    if T < t_end - TAIL_SPAN:
        return None
    n, _ = ctx["wall"](t_end + TAIL_LEAD)
    return None if n is None or not math.isfinite(n) else float(n)
