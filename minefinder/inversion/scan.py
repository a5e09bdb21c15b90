"""The matched-filter side of sequential detection: per-sample weights and amplitude floors of a residual, the
earliest significant echo of a residual, and the statistics that confirm a fitted candidate.

The noise model of a residual is white noise σ, the solver's model floor (``MODEL_FLOOR``·vᵢ per sample,
``FLOOR_HEAD``·vᵢ in the head wave) and the fitted echoes' own model error, ``KAPPA``·their envelope. The
floors are correlated over an echo, so they also floor a candidate's amplitude (:func:`echo_floor`): a matched
filter does not average them down.
"""

from __future__ import annotations

import math

import numpy as np

from .detection import local_peaks

#: Model error of fitted echoes per sample, relative to their envelope, and the span (time units, either side)
#: over which it also floors a candidate's amplitude (:func:`echo_floor`).
KAPPA, FLOOR_HALF = 2e-3, 0.3
#: The solver's model floor per unit impulse: late, and in the head wave (before HEAD_FLOOR_END).
MODEL_FLOOR, FLOOR_HEAD, HEAD_FLOOR_END = 2e-6, 3e-5, 1.5
#: Cluster span and relative lobe level of the earliest-echo rule (time units, fraction of the largest |z|).
CLUSTER, LOBE = 1.2, 0.25
#: Bottom-bank amplitude / the wall's that makes a candidate bottom-like.
BOTTOM_RATIO = (0.55, 1.8)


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


def echo_floor(ctx, echoes=None):
    """Model floor of a candidate's amplitude at each arrival (shape (M,)): the solver floor and, where fitted
    echoes lie, κ·their envelope over ±:data:`FLOOR_HALF`. The fitted echoes' model error is correlated over
    the echo, as is the solver's: a matched filter does not average it down, so it enters the statistics as a
    floor of the amplitude, not only as per-sample variance (where it would be divided by √samples and a
    0.2 % residual of a strong echo would pass for a new object)."""
    if echoes is None:
        return ctx["floor"]
    return np.hypot(ctx["floor"], KAPPA * envelope(echoes, ctx["dt"], FLOOR_HALF))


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
    floor = ctx.get("floor_now", ctx["floor"])
    k = min(max(int(round(T / ctx["dt"])), 0), floor.size - 1)
    return float(np.dot(s * w, r) / den / math.sqrt(1.0 / den + floor[k] ** 2))


def candidate(ctx, r, w, bottom, masks):
    """Earliest significant echo in the residual: (T, a, z, kind, T of the next separate peak) or None."""
    found = []
    t_hi = ctx["t_hi"] if bottom is None else min(ctx["t_hi"], bottom["T"] - 0.4)
    floor = ctx.get("floor_now", ctx["floor"])
    res = ctx["obank"].scan(r, w, floor, ctx["t_lo"], t_hi)
    if res is not None:
        for i in local_peaks(res["z"], ctx["z_th"]):
            found.append((float(res["t"][i]), float(res["a"][i]), float(res["z"][i]), "object"))
    if bottom is None and ctx["bbank"] is not None:
        resb = ctx["bbank"].scan(r, w, floor, ctx["t_lo_b"], ctx["t"][-1] - 0.15)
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


def first_statistic(ctx, r, w, t_hi=None, floor=None):
    """Largest |z| of the object scan of the residual ``r`` up to ``t_hi`` (0 when nothing is scanned);
    ``floor`` defaults to the solver floor (see :func:`echo_floor`)."""
    t_hi = ctx["t_hi"] if t_hi is None else min(t_hi, ctx["t_hi"])
    res = ctx["obank"].scan(r, w, ctx["floor"] if floor is None else floor, ctx["t_lo"], t_hi)
    return float(np.max(np.abs(res["z"]))) if res is not None and res["z"].size else 0.0
