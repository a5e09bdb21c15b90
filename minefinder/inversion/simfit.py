"""Least squares of objects' (depth, ln mass) and of the chain length against a record, the simulator in the loop.

The surrogate around the current integer configuration (every free object at ``lo_j = floor(d_j)``, masses
``m_j``) is ::

    M(θ) = s0 + Σ_j [blend_j(f_j) − e_lo,j] + Σ_j (ln m_j − ln m_j⁰)·D_j(t − f_j·Δ_j)

with ``s0`` the simulation of that configuration, ``blend_j`` the time-aligned blend of object ``j``'s echo at
``lo_j`` and ``lo_j + 1`` (:meth:`~.simmodel.RecordModel.blend`) and ``D_j`` the numerical derivative of the
record in ``ln m_j``. Gauss–Newton runs on the surrogate (no simulations); then the configuration is recentred
and simulated again (outer loop) until the integer depths and masses settle, so at convergence the model is
the simulator, blended between two integer depths. A mass derivative is reused (shifted to the new arrival)
while the mass has moved by less than :data:`REUSE_LNM`. The runs an iteration reads are prefetched together
(:meth:`~.simmodel.RecordModel.prefetch`, in parallel). A caller comparing the fit with an alternative (the
bottom, another grain count) passes that alternative's χ² as ``rival``: a fit still above it after
:data:`SCREEN_OUTER` iterations has lost and stops there.

Objects that are not free enter at their nearest integer depth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..base.errors import SceneError

#: Step of the numerical mass derivative (ln m).
H_LNM = 0.02
#: A mass derivative is reused while ln m has moved less than this since it was simulated.
REUSE_LNM = 0.05
#: Mass ratios the fit may reach.
MASS_BOUNDS = (0.05, 1000.0)


@dataclass
class ObjectFit:
    """Fitted objects and the fit's quality.

    Attributes
    ----------
    objects : list of (float, float)
        (depth, mass ratio) of every object, free or not.
    free : list of int
        Indices of the fitted objects; ``cov`` is over ``(d, ln m)`` of each, in this order.
    cov : ndarray, shape (2F, 2F)
        Covariance from the Jacobian and the fit's weights (not yet scaled by the misfit).
    chi2 : float
        Weighted squared residual over the fitted samples.
    n : int
        Number of fitted samples.
    model : ndarray, shape (n,)
        The model at the fitted samples.
    arrivals : dict
        Object index → leading-peak time of its echo.
    converged : bool
        The integer depths and masses stopped moving.
    """

    objects: list
    free: list
    cov: np.ndarray
    chi2: float
    n: int
    model: np.ndarray
    arrivals: dict
    converged: bool


#: Extra simulator iterations allowed beyond ``outer`` while each move is below CONTRACTION × the previous.
EXTRA_OUTER, CONTRACTION = 3, 0.5
#: Fraction of a parameter's reported spread (statistical and floor) below which it has stopped moving.
MOVE_FRACTION = 0.25
#: Simulator iterations after which a fit whose χ² exceeds the caller's ``rival`` stops.
SCREEN_OUTER = 2
#: Model floors of depth (grains) and ln mass, as the inversion reports them.
DEPTH_FLOOR, LNM_FLOOR = 0.004, 0.003


def fit_objects(rm, v, w, objects, free, grains, sel, outer=4, inner=6, rival=math.inf):
    """Fit depth and ln mass of the objects ``free`` (indices into ``objects``) to the samples ``sel``.

    Parameters
    ----------
    rm : RecordModel
    v, w : ndarray, shape (M,)
        Record and inverse per-sample variance.
    objects : list of (float, float)
        Starting (depth, mass ratio) of every object.
    free : list of int
    grains : int
        Chain length.
    sel : ndarray of bool, shape (M,)
        Samples entering the fit.
    outer, inner : int
        Simulator iterations (up to EXTRA_OUTER more while the moves still contract) and Gauss–Newton steps
        per iteration.
    rival : float
        χ² that matters to the caller: a fit still above it after :data:`SCREEN_OUTER` simulator iterations
        stops there (unconverged), since more iterations would only refine a fit that has already lost.

    Returns
    -------
    ObjectFit
    """
    objs = [[float(d), float(m)] for d, m in objects]
    tq = rm.t[sel]
    vv, ww = v[sel], w[sel]
    duration = float(tq[-1]) + 4 * rm.fine
    converged = False
    derivs = {}                       # j -> (ln m it was taken at, T_lo it was taken at, Df)
    p = None
    last_move = math.inf
    for it in range(outer + EXTRA_OUTER):
        cfg = [(int(math.floor(d)) if j in free else int(round(d)), m) for j, (d, m) in enumerate(objs)]
        rm.prefetch(_needed(cfg, free, derivs, grains, duration, rm.count))
        s0f = rm.fine_signal(cfg, grains, duration)
        s0 = rm.at(s0f, tq)
        parts = {}
        for j in free:
            try:
                e_lo, e_hi, T_lo, T_hi = rm.echo_pair(cfg, j, grains, duration)
            except SceneError:        # lo + 1 would overlap a neighbour or the wall: the depth is held at lo
                e_lo = rm.echo(cfg, j, grains, duration)
                e_hi, T_lo, T_hi = e_lo, 0.0, 0.0
            lnm = math.log(cfg[j][1])
            old = derivs.get(j)
            if old is not None and abs(old[0] - lnm) < REUSE_LNM:
                Df_at = _shifted(rm, old[2], T_lo - old[1])
            else:
                cfg_m = list(cfg)
                cfg_m[j] = (cfg[j][0], cfg[j][1] * math.exp(H_LNM))
                Df = (rm.fine_signal(cfg_m, grains, duration)[:s0f.size] - s0f) / H_LNM
                derivs[j] = (lnm, T_lo, Df)
                Df_at = Df
            parts[j] = (e_lo, e_hi, T_lo, T_hi, Df_at, rm.at(e_lo, tq))
        lnm0 = {j: math.log(objs[j][1]) for j in free}
        lo = {j: cfg[j][0] for j in free}

        def surrogate(q):
            y = s0.copy()
            for k, j in enumerate(free):
                e_lo, e_hi, T_lo, T_hi, Df, e_lo_t = parts[j]
                f = q[2 * k] - lo[j]
                y += rm.blend(e_lo, e_hi, T_lo, T_hi, f, tq) - e_lo_t
                y += (q[2 * k + 1] - lnm0[j]) * rm.at(Df, tq - f * (T_hi - T_lo))
            return y

        p = np.array([x for j in free for x in (objs[j][0], lnm0[j])])
        for _ in range(inner):
            y = surrogate(p)
            J = _jacobian(surrogate, p, y)
            F = J.T @ (J * ww[:, None])
            g = J.T @ ((vv - y) * ww)
            try:
                step = np.linalg.solve(F + 1e-12 * np.diag(np.diag(F)), g)
            except np.linalg.LinAlgError:
                break
            step[0::2] = np.clip(step[0::2], -1.0, 1.0)
            step[1::2] = np.clip(step[1::2], -0.7, 0.7)
            p = p + step
            p[1::2] = np.clip(p[1::2], math.log(MASS_BOUNDS[0]), math.log(MASS_BOUNDS[1]))
            p[0::2] = _keep_apart(p[0::2], free, objs, rm.count, grains)
            if np.all(np.abs(step[0::2]) < 1e-4) and np.all(np.abs(step[1::2]) < 1e-5):
                break
        move = 0.0                    # largest move in units of its tolerance
        try:
            spread = np.sqrt(np.abs(np.diag(np.linalg.inv(F))))
        except (np.linalg.LinAlgError, NameError):
            spread = np.zeros(p.size)
        for k, j in enumerate(free):
            d_new, m_new = float(p[2 * k]), math.exp(float(p[2 * k + 1]))
            # Converged means: no longer moving by more than a fraction of the interval it will be reported
            # with (statistical spread and model floor). Crossing an integer depth by a hair is no movement.
            tol_d = MOVE_FRACTION * math.hypot(spread[2 * k], DEPTH_FLOOR)
            tol_l = MOVE_FRACTION * math.hypot(spread[2 * k + 1], LNM_FLOOR)
            move = max(move, abs(d_new - objs[j][0]) / tol_d, abs(math.log(m_new) - lnm0[j]) / tol_l)
            objs[j] = [d_new, m_new]
        if move <= 1.0:
            converged = True
            break
        if it + 1 >= SCREEN_OUTER and float(np.sum((vv - surrogate(p)) ** 2 * ww)) > rival:
            break
        # Past ``outer`` iterations, go on only while the moves still contract.
        if it + 1 >= outer and move > CONTRACTION * last_move:
            break
        last_move = move
    y = surrogate(p)
    J = _jacobian(surrogate, p, y)
    F = J.T @ (J * ww[:, None])
    try:
        cov = np.linalg.inv(F)
    except np.linalg.LinAlgError:
        cov = np.full((p.size, p.size), np.inf)
    chi2 = float(np.sum((vv - y) ** 2 * ww))
    arrivals = {j: parts[j][2] + (objs[j][0] - lo[j]) * (parts[j][3] - parts[j][2]) for j in free}
    return ObjectFit(objects=[tuple(o) for o in objs], free=list(free), cov=cov, chi2=chi2, n=int(tq.size),
                     model=y, arrivals=arrivals, converged=converged)


def _needed(cfg, free, derivs, grains, duration, count):
    """The simulations one iteration of :func:`fit_objects` at ``cfg`` reads: the configuration, each free
    object removed and moved one grain down, and the mass derivatives it cannot reuse."""
    req = [(cfg, grains, duration)]
    for j in free:
        others = [o for i, o in enumerate(cfg) if i != j]
        d, m = cfg[j]
        req.append((others, grains, duration))
        if d + 1 + count <= grains:
            req.append((others + [(d + 1, m)], grains, duration))
        old = derivs.get(j)
        if old is None or abs(old[0] - math.log(m)) >= REUSE_LNM:
            req.append((others + [(d, m * math.exp(H_LNM))], grains, duration))
    return req


def _shifted(rm, y, shift):
    """Fine-grid samples ``y`` delayed by ``shift`` time units (same grid)."""
    if shift == 0:
        return y
    return rm.at(y, np.arange(y.size) * rm.fine - shift)


def _keep_apart(d, free, objs, count, grains):
    """Clamp free depths so no two objects overlap and every object lies inside the chain."""
    d = np.array(d, dtype=float)
    for k, j in enumerate(free):
        others = [objs[i][0] if i not in free else d[free.index(i)] for i in range(len(objs)) if i != j]
        lo = max([1.0] + [o + count + 1e-6 for o in others if o < objs[j][0]])
        hi = min([grains - count - 1.0] + [o - count - 1.0 for o in others if o > objs[j][0]])
        d[k] = float(np.clip(d[k], lo, max(lo, hi)))
    return d


def _jacobian(fun, p, y, eps_d=2e-3, eps_m=1e-3):
    J = np.empty((y.size, p.size))
    for i in range(p.size):
        h = eps_d if i % 2 == 0 else eps_m
        q = p.copy()
        q[i] += h
        J[:, i] = (fun(q) - y) / h
    return J


def profile_bottom(rm, v, w, objects, N0, sel, max_steps=12):
    """Chain length by a χ² profile over integers, walking downhill from ``N0`` (objects at integer depths).

    Parameters
    ----------
    rm : RecordModel
    v, w : ndarray, shape (M,)
        Record and inverse per-sample variance.
    objects : list of (float, float)
    N0 : int
        Starting chain length.
    sel : ndarray of bool, shape (M,)
        Samples entering the profile.

    Returns
    -------
    N : int
        Best integer chain length.
    depth : float
        Parabolic vertex of the profile (grains).
    sigma : float
        Its standard error from the profile's curvature.
    chi2 : dict
        N → χ² of every length tried.
    """
    cfg = [(int(round(d)), m) for d, m in objects]
    tq = rm.t[sel]
    vv, ww = v[sel], w[sel]
    duration = float(tq[-1]) + 4 * rm.fine
    chi2 = {}
    lowest = max([d + rm.count + 1 for d, _ in cfg], default=rm.count + 2)

    def c2(N):
        N = max(N, lowest)
        if N not in chi2:
            y = rm.at(rm.integer_signal(cfg, N, duration), tq)
            chi2[N] = float(np.sum((vv - y) ** 2 * ww))
        return chi2[N]

    N = max(int(N0), lowest + 1)
    for _ in range(max_steps):
        rm.prefetch([(cfg, max(k, lowest), duration) for k in (N - 1, N, N + 1) if max(k, lowest) not in chi2])
        a, b, c = c2(N - 1), c2(N), c2(N + 1)
        if b <= a and b <= c:
            break
        N = N - 1 if a < c else N + 1
        if N - 1 < lowest:
            N = lowest + 1
            break
    a, b, c = c2(N - 1), c2(N), c2(N + 1)
    curv = a - 2 * b + c
    off = 0.5 * (a - c) / curv if curv > 0 else 0.0
    sigma = math.sqrt(2.0 / curv) if curv > 0 else 1.0
    return N, N + float(np.clip(off, -0.5, 0.5)), sigma, chi2
