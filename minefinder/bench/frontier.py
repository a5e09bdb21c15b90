"""What the forward rows say: orders of convergence, the frontier, and the recommended default step."""

from __future__ import annotations

import math

import numpy as np

from .runs import METHODS

#: The echo error srkn4 is asked to reach (relative to the impulse velocity).
TARGET_ECHO_ERROR = 1e-5
#: The recommended default must meet the target by this factor in every tested regime.
RECOMMEND_MARGIN = 2.0
#: Step fractions of the stability limit a default may be rounded down to.
NICE_FRACTIONS = (0.05, 0.1, 0.125, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5)

#: Impulses whose dynamic force exceeds the top contact's static load by more than this count as "strong": the
#: top grain rebounds and the first contacts open and re-close (none opened up to 12.3 = vᵢ 0.3 on the paper's
#: chain, the top one from 22.8 = vᵢ 0.5). There the error no longer falls smoothly with dt (it depends on where
#: in a step a contact re-closes), so the strong default is held to the target without the margin.
STRONG_IMPULSE_RATIO = 15.0


def convergence_order(rows: list[dict], floor: float, *, ceiling: float = 1e-2,
                      floor_factor: float = 10.0) -> dict:
    """Slope of log(echo error) against log(dt) on the asymptotic part of one method's curve.

    Points count when their error lies between ``floor_factor ×`` the reference's own error (below, the
    reference limits what is measured) and ``ceiling`` (above, the step is not yet asymptotic). With fewer
    than two such points the two smallest steps above the floor are used (``asymptotic = False``).

    Returns
    -------
    dict
        ``order`` (least-squares slope; NaN without two usable points), ``points`` used, ``asymptotic`` and
        ``local`` slopes between successive halvings (largest step first).
    """
    pts = sorted(((r["dt"], r["echo_error"]) for r in rows
                  if isinstance(r["echo_error"], float) and math.isfinite(r["echo_error"])
                  and r["echo_error"] > 0), reverse=True)
    local = [math.log(e0 / e1) / math.log(d0 / d1) for (d0, e0), (d1, e1) in zip(pts, pts[1:])]
    above = [(d, e) for d, e in pts if e > floor_factor * floor]
    use = [(d, e) for d, e in above if e < ceiling]
    asymptotic = len(use) >= 2
    if not asymptotic:
        use = above[-2:]
    if len(use) < 2:
        return {"order": math.nan, "points": len(use), "asymptotic": False, "local": local}
    slope = float(np.polyfit(np.log([d for d, _ in use]), np.log([e for _, e in use]), 1)[0])
    return {"order": slope, "points": len(use), "asymptotic": asymptotic, "local": local}


def mark_frontier(rows: list[dict]) -> None:
    """Set ``frontier = 1`` on rows no other row of the same velocity beats in both seconds and echo error."""
    for vi in {r["velocity"] for r in rows}:
        cand = [r for r in rows if r["velocity"] == vi and r["seconds"] != ""
                and math.isfinite(r["echo_error"])]
        for r in cand:
            dominated = any(o is not r and o["seconds"] <= r["seconds"] and o["echo_error"] <= r["echo_error"]
                            and (o["seconds"] < r["seconds"] or o["echo_error"] < r["echo_error"]) for o in cand)
            r["frontier"] = 0 if dominated else 1


def cost_at_error(rows: list[dict], method: str, vi: float, target: float, order: float | None = None) -> dict:
    """Seconds ``method`` needs for an echo error of ``target`` (log-log interpolation of its measured curve).

    Outside the measured range the curve is extended from its nearest point with ``seconds ∝ error**(-1/order)``
    (cost ∝ 1/dt, error ∝ dt**order) and flagged ``extrapolated``.
    """
    pts = sorted((r["echo_error"], r["seconds"], r["dt"]) for r in rows
                 if r["method"] == method and r["velocity"] == vi and r["seconds"] != ""
                 and math.isfinite(r["echo_error"]) and r["echo_error"] > 0)
    for (e0, s0, d0), (e1, s1, d1) in zip(pts, pts[1:]):
        if e0 <= target <= e1:
            w = math.log(target / e0) / math.log(e1 / e0) if e1 > e0 else 0.0
            return {"seconds": math.exp(math.log(s0) + w * math.log(s1 / s0)),
                    "dt": math.exp(math.log(d0) + w * math.log(d1 / d0)), "extrapolated": False}
    if not pts or not order or not math.isfinite(order):
        return {"seconds": math.nan, "dt": math.nan, "extrapolated": True}
    e0, s0, d0 = pts[0] if target < pts[0][0] else pts[-1]
    return {"seconds": s0 * (e0 / target) ** (1.0 / order), "dt": d0 * (target / e0) ** (1.0 / order),
            "extrapolated": True}


def envelope_fraction(rows: list[dict], bound: float) -> tuple[float, float]:
    """Largest fraction whose echo error, and that of every smaller fraction measured, is <= ``bound``.

    Returns the fraction (NaN if even the smallest misses) and the worst error up to it.
    """
    pts = sorted((r["dt_fraction"], r["echo_error"]) for r in rows)
    best, worst = math.nan, 0.0
    for f, e in pts:
        if not e <= bound:
            break
        best, worst = f, max(worst, e)
    return best, worst


def choose_method(forward: list[dict], info: dict) -> dict:
    """The integrator reaching ``TARGET_ECHO_ERROR / RECOMMEND_MARGIN`` in the fewest seconds.

    Judged at the smallest tested impulse (contacts closed: the paper's regime, where every method shows its
    asymptotic order); the seconds at every tested impulse are returned too.
    """
    bound = TARGET_ECHO_ERROR / RECOMMEND_MARGIN
    vels = sorted({r["velocity"] for r in forward})
    costs = {m: {v: cost_at_error(forward, m, v, bound, info["orders"].get((m, v), {}).get("order"))
                 for v in vels} for m in METHODS}
    finite = [m for m in METHODS if math.isfinite(costs[m][vels[0]]["seconds"])]
    method = min(finite, key=lambda m: costs[m][vels[0]]["seconds"], default="srkn4")
    return {"method": method, "bound": bound, "cost_at_bound": costs, "judged_at": vels[0]}


def recommend_default(choice: dict, candidates: list[dict]) -> dict:
    """The default method and step fraction, chosen from the measured frontier.

    Rule:

    1. the method: :func:`choose_method` — the one reaching an echo error of
       ``TARGET_ECHO_ERROR / RECOMMEND_MARGIN`` (1e-5·vᵢ with a margin of 2) in the fewest seconds;
    2. the step, for impulses up to ``STRONG_IMPULSE_RATIO`` (dynamic force over the top contact's static
       load): for each tested (impulse, depth) the largest candidate fraction of the stability limit at which
       the echo error — and that of every smaller candidate — stays within ``TARGET_ECHO_ERROR /
       RECOMMEND_MARGIN``; the default is the smallest of these;
    3. the same for the strong impulses, held to ``TARGET_ECHO_ERROR`` (no margin: there the error is erratic
       in dt and a margin is not bought reliably by a smaller step);
    4. both rounded down to a fraction in ``NICE_FRACTIONS``.
    """
    from ..forward import AUTO_METHOD, AUTO_SAFETY, AUTO_SAFETY_OPENING, OPENING_FORCE_RATIO

    bounds = {"normal": choice["bound"], "strong": TARGET_ECHO_ERROR}
    cases = []
    for key in sorted({(r["velocity"], r["depth"]) for r in candidates}):
        sub = [r for r in candidates if (r["velocity"], r["depth"]) == key]
        ratio = sub[0]["impulse_load_ratio"]
        regime = "strong" if ratio > STRONG_IMPULSE_RATIO else "normal"
        frac, worst = envelope_fraction(sub, bounds[regime])
        cases.append({"velocity": key[0], "depth": key[1], "impulse_load_ratio": ratio, "regime": regime,
                      "bound": bounds[regime], "fraction": frac, "worst": worst,
                      "errors": {r["dt_fraction"]: r["echo_error"] for r in sub},
                      "peak_errors": {r["dt_fraction"]: r["peak_error"] for r in sub}})

    def nice(regime):
        # A case no candidate satisfies counts as 0: the smallest nice fraction is returned, not skipped.
        lim = min((c["fraction"] if math.isfinite(c["fraction"]) else 0.0 for c in cases if c["regime"] == regime),
                  default=math.nan)
        if not math.isfinite(lim):
            return math.nan, lim
        return max((f for f in NICE_FRACTIONS if f <= lim + 1e-12), default=NICE_FRACTIONS[0]), lim

    f_normal, lim_normal = nice("normal")
    f_strong, lim_strong = nice("strong")
    method = choice["method"]
    current = AUTO_SAFETY[AUTO_METHOD]
    return {
        "method": method, "fraction": f_normal, "fraction_limit": lim_normal, "bound": bounds["normal"],
        "strong_fraction": f_strong, "strong_fraction_limit": lim_strong, "strong_bound": bounds["strong"],
        "strong_ratio": STRONG_IMPULSE_RATIO, "cases": cases, "cost_at_bound": choice["cost_at_bound"],
        "judged_at": choice["judged_at"],
        "current": {"method": AUTO_METHOD, "fraction": current, "strong_fraction": AUTO_SAFETY_OPENING[AUTO_METHOD],
                    "strong_ratio": OPENING_FORCE_RATIO},
        "speedup_vs_current": f_normal / current if method == AUTO_METHOD else math.nan,
    }


def auto_envelope(candidates: list[dict]) -> dict:
    """The validated accuracy envelope of the automatic step: worst echo error against the step fraction.

    Cases (impulse, depth) are split into the regimes :func:`recommend_default` uses (``"normal"``; and
    ``"opening"``, above :data:`STRONG_IMPULSE_RATIO`, where contacts open). For each regime and measured fraction:

    * ``worst`` — the largest echo error over the regime's cases at that fraction;
    * ``envelope`` — the largest at that fraction *or any smaller one* (the bound :func:`envelope_fraction`
      applies, over every case at once): a tolerance met by ``envelope`` at ``f`` is met at every measured
      fraction up to ``f``, so an erratic dip at a larger step is never taken for a validated one;
    * ``monotone`` — whether every case's error grew with the fraction up to this one (it does while the
      contacts stay closed; where they open it does not, which the envelope absorbs);
    * ``failed`` — cases whose run failed (diverged) at this fraction; the envelope is infinite from there.

    Parameters
    ----------
    candidates : list of dict
        Rows of :func:`~minefinder.bench.forward.candidate_rows`.

    Returns
    -------
    dict
        ``{regime: [{"fraction", "worst", "envelope", "monotone", "failed", "worst_case"}, ...]}``, fractions
        ascending; ``worst_case`` is the ``(velocity, depth)`` of the worst error.
    """
    out = {}
    for regime in ("normal", "opening"):
        sub = [r for r in candidates if (r["impulse_load_ratio"] > STRONG_IMPULSE_RATIO) == (regime == "opening")]
        cases = sorted({(r["velocity"], r["depth"]) for r in sub})
        if not cases:
            continue
        errs = {(r["velocity"], r["depth"], r["dt_fraction"]): r["echo_error"] for r in sub}
        fracs = sorted({r["dt_fraction"] for r in sub})
        rows, envelope, monotone = [], 0.0, True
        for j, f in enumerate(fracs):
            at = {c: errs.get((*c, f), math.inf) for c in cases}
            at = {c: (e if isinstance(e, float) and math.isfinite(e) else math.inf) for c, e in at.items()}
            worst_case = max(at, key=at.get)
            worst = at[worst_case]
            envelope = max(envelope, worst)
            if j:
                monotone = monotone and all(at[c] >= errs.get((*c, fracs[j - 1]), math.inf) for c in cases)
            rows.append({"fraction": f, "worst": worst, "envelope": envelope, "monotone": monotone,
                         "failed": sum(1 for e in at.values() if not math.isfinite(e)), "worst_case": worst_case})
        out[regime] = rows
    return out


def envelope_constants(envelope: dict, digits: int = 2) -> dict:
    """``{regime: ((fraction, envelope error), ...)}`` of :func:`auto_envelope`, finite points only, errors
    rounded *up* to ``digits`` significant digits (a shipped bound never understates a measured error)."""
    def up(x):
        if x <= 0:
            return 0.0
        scale = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
        return float(f"{math.ceil(x / scale - 1e-9) * scale:.{digits}g}")

    return {regime: tuple((r["fraction"], up(r["envelope"])) for r in rows if math.isfinite(r["envelope"]))
            for regime, rows in envelope.items()}
