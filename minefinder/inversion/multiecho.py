"""Every object of a record and the chain's bottom, with the simulator as the model (:func:`invert`).

1. **Record checks.** ``vᵢ`` defaults to ``−v(0)``, refined on the simulated head wave
   (:mod:`.headwave`); a given ``vᵢ`` the head wave contradicts is warned about and replaced; a record that
   no medium's head wave reproduces (it does not start at the impulse, or is of another medium) is refused.
   A constant baseline (a sensor's DC offset) is part of the model (:func:`~.headwave.median_offset`,
   :func:`~.headwave.residual_offset`), removed with a note.
2. **Exponent** (when not given): the shipped medium whose head wave fits best; a given one that fits
   clearly worse is replaced, with a warning naming both (:func:`~.headwave.exponent_contradicted`).
3. **Model**: ``simulate(medium + objects, N, vᵢ)`` (:mod:`.simmodel`), fractional depths by time-aligned
   blending; ``medium`` is the hook for a fitted medium.
4. **Sequential detection** (:mod:`.sequential`) over the whole record: every depth whose echo arrives before
   the record ends, below the table's depths too (:mod:`.reach`; the table is a first guess, never the
   search's bounds), the bottom found, not assumed, at any chain length; its interval spans the
   readings of walls :data:`~.bottom.WALL_STIFFNESS_RANGE` times stiffer and softer (the wall's stiffness is
   an unknown), and an object's length when a wall alone does not explain its echo (a warning).
5. **Joint refit** of all objects on the whole record when their echoes overlap (otherwise the sequential
   fits stand), intervals from the Jacobian with the noise + model-floor covariance, scaled by
   ``max(1, χ²/ν)``, with the parameter floors :data:`DEPTH_FLOOR` and :data:`LNM_FLOOR` in quadrature.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..base.errors import EstimateError
from ..base.stats import Z90_4DP as Z90  # the two-sided 90 % normal quantile to four decimals
from ..echo.noise import block_noise, robust_sigma
from ..physics.equilibrium import chain_travel_time
from ..tables.model import table_model
from . import headwave
from . import scan as SC
from . import sequential as S
from .bottom import bottom_data, wall_stiffness_shifts
from .detection import threshold
from .interface import detect_with_interface, widened_below
from .object_shape import shape_fields
from .reach import DepthReach, round_trip_table
from .simfit import DEPTH_FLOOR, LNM_FLOOR, fit_objects
from .simmodel import N_UNBOUNDED, RecordModel
from .source import check_start, instrument_banks, probe_known
from .result import CodedWarning, warning_codes
from .wall_arrival import profile_wall

#: Added in quadrature (grains, ln m) when the object fit was still moving at its last iteration.
UNCONVERGED_DEPTH, UNCONVERGED_LNM = 0.25, 0.1
#: Reduced chi2 of a final fit above which an object's interval spans the unexplained echo (ln m: GROSS_LNM).
GROSS_RCHI2, GROSS_LNM = 100.0, 0.7
#: Largest half-width of a mass interval in ln m (beyond it the mass is reported as unconstrained).
MAX_LN_SPREAD = 5.0
#: Relative vᵢ tolerance of a given vᵢ against the head wave's (beyond 4 σ of the fit).
VI_TOL = 2e-4
#: Best head-wave reduced χ² above which the record is refused.
REFUSE_RCHI2 = 1e3
#: Reduced χ² of the final fit above which the model is said not to explain the record.
MISFIT_RCHI2 = 3.0
#: Echo separation (time units) below which objects are refitted jointly.
INTERACT = 3.0
#: Half-span (time units, plus 5 % of the time) around k·T in which an echo's k-th surface multiple is sought.
MULTIPLE_SPAN = 0.4


class RecordError(EstimateError):
    """The record contradicts what the inversion needs (no impulse at its start, or no medium reproduces it)."""


def shipped_tables():
    """Exponent → shipped table (each loaded once per process)."""
    from ..tables.format import available_default_tables

    return {n: _shipped_table(n) for n in available_default_tables()}


def _shipped_table(exponent: float):
    from ..tables.format import shipped_table
    return shipped_table(exponent)


def invert(t, v, vi=None, *, table=None, exponent=None, noise=None, false_alarm=1e-3, medium=None, echo_test=None):
    """Run the inversion on a record in program units (see the module docstring).

    Parameters
    ----------
    t, v : ndarray, shape (M,)
        Uniform sample times from 0 and the top-grain velocity (positive upward).
    vi : float, optional
    table : Table, optional
        When given, its medium and exponent are used (no other medium is tried).
    exponent : float, optional
    noise : float, optional
    false_alarm : float
    medium : Scene, optional
        Base scene of the model (a fitted medium); default the table's base scene.
    echo_test : callable, optional
        ``echo_test(t, residual, echo, others) -> str``: judges each fitted echo on the record minus the model
        of every *other* object (pristine response and bottom included); ``others`` are the other echoes (the
        kept ones and those not judged yet). A non-empty return is the reason the echo is dropped (a warning).

    Returns
    -------
    dict
        Everything :func:`~minefinder.inversion.estimate` reports.
    """
    clock = time.perf_counter()
    warnings, notes = [], []
    dt = float(t[1] - t[0])
    if abs(t[0]) > 0.5 * dt:
        raise RecordError(f"the record starts at t = {t[0]:g}, not at the impulse (t = 0)", parameter="signal")
    t = t - t[0]
    check_start(t, v, float(noise or 0.0), probe_known(medium))
    vi0 = headwave.start_speed(medium, t, v, vi)
    if not vi0 > 0:
        raise RecordError(f"v(0) = {v[0]:g} is not a downward impulse and no vi was given", parameter="signal")
    # A constant baseline (a sensor's DC offset) is part of the record's model: first seen as the record's median
    # after the head wave (not with a known striker or instrument: their tail is not a kick's), then the residual's.
    offset = headwave.median_offset(t, v, vi0) if not probe_known(medium) else 0.0
    if offset:
        v = v - offset
        vi0 = headwave.start_speed(medium, t, v, vi)
    sig_head = float(noise) if noise is not None else robust_sigma(v[t <= headwave.HEAD_END])
    if medium is not None:
        if table is None:
            table = shipped_tables().get(float(medium.chain.exponent))
            if table is None:
                raise EstimateError(f"no table ships for the medium's exponent {medium.chain.exponent:g}",
                                    parameter="medium")
        media, tabs, given = {float(medium.chain.exponent): medium}, {float(medium.chain.exponent): table}, None
    elif table is not None:
        media, tabs, given = {float(table.exponent): table.base_scene}, {float(table.exponent): table}, None
    else:
        tabs = shipped_tables()
        media = {n: tb.base_scene for n, tb in tabs.items()}
        given = None if exponent is None else float(exponent)
        if given is not None and given not in media:
            from ..tables.format import load_default_table

            load_default_table(given)            # raises the TableError listing what ships
    for _ in range(2):      # again once a baseline the pristine model shows is removed: the head wave sees it too
        n_used, head, w_head = headwave.choose_medium(media, t, v, vi0, sig_head, given)
        head_warnings = list(w_head)
        best = min(head, key=lambda k: head[k][2])
        if head[best][2] > REFUSE_RCHI2:
            raise RecordError(f"no medium reproduces the record's first time unit (best reduced chi2 "
                              f"{head[best][2]:.3g} with exponent {best:g}): the record does not start at the "
                              "impulse, or its medium is not the table's", parameter="signal")
        if head[n_used][2] > 4.0:
            head_warnings.append(CodedWarning(f"the head wave fits worse than the noise allows (reduced chi2 "
                                              f"{head[n_used][2]:.3g}): the medium may differ from the table's",
                                              "head_wave_misfit"))
        vi_fit, vi_sig, _ = head[n_used]
        tab = tabs[n_used]
        model = table_model(tab)
        if vi is None:
            vi_used, vi_source = vi_fit, "fitted"
        else:
            vi_used, vi_source = float(vi), "given"
            if vi_contradicted(float(vi), vi_fit, vi_sig):
                head_warnings.append(vi_warning(float(vi), vi_fit, vi_sig))
                vi_used, vi_source = vi_fit, "replaced"
        vi_used = model.check_vi(vi_used)
        scene0 = media[n_used]
        rm = RecordModel(scene0, vi_used, t, count=int(tab.count), contact_ratios=tab.impurity_contact_ratios)

        # background, noise and the detection threshold; the unbounded chain's wall echoes after the record
        reach = DepthReach(model, float(t[-1]))
        unbounded = max(N_UNBOUNDED, round_trip_table(scene0.chain, float(t[-1])).size)
        pristine = rm.signal([], unbounded)
        bd = bottom_data(tab)
        if bd is not None:
            bd = bd.reaching(reach.round_trip)
        sigma = float(noise) if noise is not None else block_noise(v - pristine)
        rest, offset_sigma = headwave.residual_offset(v - pristine, t, sigma, SC.MODEL_FLOOR * vi_used)
        # Only a record whose own median shows a baseline is corrected further: where echoes, their multiples
        # and codas fill much of a short record (a shallow object), the residual's median is theirs, not a
        # baseline's (a noiseless n = 3 record, object at 53, gave 1.2e-4·vi).
        if not (rest and offset):
            break
        v = v - rest
        offset += rest
        vi0 = headwave.start_speed(medium, t, v, vi)
    warnings += head_warnings
    t_head = time.perf_counter() - clock
    if offset:
        notes.append(f"a constant offset of {offset:.4g} ± {offset_sigma:.2g} ({offset / vi_used:.3g}·vi) was "
                     "removed from the record")
    floor = vi_used * np.where(t < SC.HEAD_FLOOR_END, SC.FLOOR_HEAD, SC.MODEL_FLOOR)
    # the whole record is searched, below the table's depths too (:mod:`.reach`): to the record's end, or
    # the bottom's echo once it is found
    t_lo = max(float(np.min(model.peak_time)) - 0.1, 0.0)
    t_hi = t[-1] - 0.3
    obank, bbank = instrument_banks(scene0.sensor, reach.object_bank(vi_used, dt, t_hi),   # (the record's)
                                    bd.bank(vi_used, dt) if bd is not None else None)
    t_lo_b = bd.first_time - 0.2 if bd is not None else t[-1]
    trials = obank.trials(t_lo, t_hi, t[-1])
    if bbank is not None and _bottom_reachable(bd, bbank, vi_used, math.hypot(sigma, SC.MODEL_FLOOR * vi_used),
                                               t_lo_b, t[-1] - 0.15, threshold(false_alarm, trials)):
        trials += bbank.trials(t_lo_b, t[-1] - 0.15, t[-1])
    z_th = threshold(false_alarm, trials)
    z_one = threshold(false_alarm, 0.0)          # the single-trial level confirming a fitted candidate
    # A fitted medium's residual beside a real echo (its stiffness a fraction of its σ off) fits as a weak,
    # host-like object: there the ln m model floor also enters the host-like test. In the table's own medium
    # the detection floor already holds the model's error, and the floor there would veto every weak echo.
    host_floor = LNM_FLOOR if medium is not None else 0.0
    ctx = dict(rm=rm, v=v, t=t, dt=dt, vi=vi_used, model=model, obank=obank, bbank=bbank, sigma=sigma,
               host_floor=host_floor,
               floor=floor, t_lo=t_lo, t_hi=t_hi, t_lo_b=t_lo_b, z_th=z_th, z_one=z_one, pristine=pristine,
               N_unbounded=unbounded, wall=S.wall_lookup(bd, vi_used), dT_dd=S.dT_dd(_travel(scene0, reach.grains)),
               reach=reach)
    if bd is None:
        warnings.append(CodedWarning("no bottom-echo data ship for this table's medium: the bottom was not "
                                     "searched, and an echo from it would be fitted as an object",
                                     "bottom_not_modelled"))
    z_first = 0.0
    ctx, interface, (objects, zs, bottom, N) = detect_with_interface(ctx, warnings, notes, N_UNBOUNDED)
    pristine, rm = ctx["pristine"], ctx["rm"]      # the detection may have fitted the objects' grain count
    t_seq = time.perf_counter() - clock - t_head

    # final fit: joint where echoes interact, the sequential fits' windows otherwise
    fits = _final_fits(ctx, objects, N)
    objects = [o for fr in fits for o in [fr.objects[j] for j in fr.free]]
    if bottom is not None:
        w = SC.weights(ctx, rm.signal([(int(round(d)), m) for d, m in objects], N) - pristine)
        sel_b = (t >= bottom["T"] - 0.6) & (t <= min(bottom["T"] + 1.5, t[-1]))
        Nb, depth, sig, c2_b = profile_wall(ctx, rm, v, w, objects, bottom["N"], sel_b)
        bottom.update(N=Nb, depth=depth, sigma=sig, rchi2=min(c2_b.values()) / max(int(sel_b.sum()) - 1, 1))
    echoes = []
    for e in widened_below(_echoes(ctx, fits, zs, warnings, N), interface):
        if e["host_like"]:          # indistinguishable from a host grain: the fit absorbed a neighbour's tail
            notes.append(f"a fit at depth {e['depth']:.1f} has a mass ratio consistent with the host's "
                         f"({e['mass_ratio']:.4g}): not an object, dropped")
            continue
        echoes.append(e)
    if echo_test is not None and echoes:
        echoes, objects = _judged(echo_test, ctx, echoes, objects, N, warnings)
    if not echoes:        # what is left of the record once the bottom (if any) is explained
        cur = rm.signal([], N)
        fitted = cur - pristine if bottom else None
        z_first = SC.first_statistic(ctx, v - cur, SC.weights(ctx, fitted), bottom["T"] - 0.4 if bottom else None,
                                    SC.echo_floor(ctx, fitted))
    searched = _searched(ctx, vi_used, bottom, warnings)
    if bottom is None and bd is not None:
        notes.append("no bottom echo within the record: the chain is longer than the record shows")
    b_out = None
    if bottom is not None:
        hw = max(Z90 * bottom["sigma"], 0.5)
        # the wall's stiffness is an unknown: the interval spans the readings of walls within its range
        stiff, soft = wall_stiffness_shifts(rm, objects, N, bottom["T"], ctx["dT_dd"], unbounded=unbounded)
        lo_b = bottom["depth"] - hw - max(stiff, soft, 0.0)
        hi_b = bottom["depth"] + hw - min(stiff, soft, 0.0)
        if bottom["rchi2"] > MISFIT_RCHI2:
            # A wall alone does not explain its echo: an object on or just above the wall (its echo inside the
            # wall's) shifts it by up to an object's length, and the record cannot tell them apart.
            lo_b, hi_b = min(lo_b, bottom["depth"] - rm.count), max(hi_b, bottom["depth"] + rm.count)
            warnings.append(CodedWarning(f"the bottom's echo is not explained by a wall alone (reduced chi2 "
                                         f"{bottom['rchi2']:.3g}): the bottom and any object just above it could "
                                         f"not be separated; its interval spans ±{rm.count} grains",
                                         "bottom_unresolved"))
        mult = ()
        if 2.0 * bottom["T"] - MULTIPLE_SPAN < t[-1]:
            cfg_b = [(int(round(d)), m) for d, m in objects]
            e_b = rm.fine_signal(cfg_b, N, t[-1]) - rm.fine_signal(cfg_b, unbounded, t[-1])
            mult = multiple_times(e_b, rm.fine, float(bottom["T"]), float(t[-1]))
        b_out = dict(depth=float(bottom["depth"]), depth_interval=(float(lo_b), float(hi_b)),
                     arrival_time=float(bottom["T"]), multiples=mult)
    cfg = [(int(round(d)), m) for d, m in objects]
    curves = dict(pristine=pristine, model=lambda: rm.signal(cfg, N))
    return dict(echoes=echoes, bottom=b_out, curves=curves, warnings=warnings, notes=notes, searched_depths=searched,
                round_trip_per_grain=reach.round_trip_per_grain, interfaces=[interface.report()] if interface else [],
                warning_codes=warning_codes(warnings),
                offset=offset, exponent=float(n_used), vi=vi_used, vi_source=vi_source,
                noise_sigma=sigma, model_floor=SC.MODEL_FLOOR * vi_used,
                detection_statistic=max([abs(z) for _, z in zs], default=z_first),
                detection_threshold=z_th, false_alarm=false_alarm, model=model, record_model=rm,
                fits=fits, N=N, head_rchi2={k: h[2] for k, h in head.items()},
                timing=dict(total=time.perf_counter() - clock, head=t_head, sequential=t_seq, sims=rm.n_sims,
                            sim_time=rm.sim_time))


def vi_contradicted(given: float, fitted: float, sigma: float) -> bool:
    """Whether a given vᵢ lies beyond 4 standard errors of the head wave's (``sigma``, with the relative
    tolerance :data:`VI_TOL` of the model in quadrature)."""
    return abs(given - fitted) > 4.0 * math.hypot(sigma, VI_TOL * fitted)


def vi_warning(given: float, fitted: float, sigma: float) -> CodedWarning:
    """The warning of a given vᵢ the head wave contradicts (velocity units of the record)."""
    return CodedWarning(f"the given vi = {given:g} is contradicted by the record's head wave: vi = {fitted:.6g} ± "
                        f"{sigma:.2g} (from the head wave) was used", "vi_replaced")


def _bottom_reachable(bd, bank, vi, sigma, t_lo, t_hi, u):
    """Whether noise could make a bottom-bank candidate: a bottom candidate's amplitude must lie within
    :data:`~.scan.BOTTOM_RATIO` of the wall echo's, so when that is far beyond ``u`` standard errors of
    the amplitude (``sigma`` per sample) the bottom bank cannot raise false alarms and its trials are not
    counted in the threshold."""
    if t_hi <= t_lo:
        return False
    walls = [bd.wall_at(vi, T)[1] for T in np.linspace(t_lo, t_hi, 25)]
    walls = [abs(a) for a in walls if a is not None]
    if not walls:
        return False
    se = sigma / math.sqrt(min(float(e["s"] @ e["s"]) for e in bank.entries))
    return SC.BOTTOM_RATIO[0] * min(walls) < 2.0 * u * se


def _travel(scene, grains):
    """Linear travel time (a lower bound) from grain 1 to each grain of ``grains`` of ``scene``'s medium, (grains,)."""
    ch = scene.chain
    return chain_travel_time(np.full(grains, ch.mass), ch.contact_coefficient, ch.exponent, ch.gravity, ch.top_load)


def _final_fits(ctx, objects, N):
    """Groups of interacting objects (echo arrivals within :data:`INTERACT`), each fitted jointly on the
    whole record after the group's first echo; returns the list of fits."""
    if not objects:
        return []
    rm, v, t, reach, vi = ctx["rm"], ctx["v"], ctx["t"], ctx["reach"], ctx["vi"]
    T = [float(reach.features(vi, d, 1.0)[0]) for d, _ in objects]
    groups, cur = [], [0]
    for i in range(1, len(objects)):
        if T[i] - T[cur[-1]] < INTERACT:
            cur.append(i)
        else:
            groups.append(cur)
            cur = [i]
    groups.append(cur)
    echoes = rm.signal([(int(round(d)), m) for d, m in objects], N) - ctx["pristine"]
    w = SC.weights(ctx, echoes)
    fits, objs = [], list(objects)
    seq = ctx.get("sequential_fits") or []
    for g in groups:
        if len(g) == 1 and len(seq) == len(objects):
            # an echo apart from the others: its sequential fit (the others in the model) stands
            fr = seq[g[0]]
            j = fr.free[-1]
            fr.free, fr.arrivals = [g[0]], {g[0]: fr.arrivals[j]}
            fr.objects = [objs[i] if i != g[0] else fr.objects[j] for i in range(len(objs))]
            fits.append(fr)
            continue
        lo = T[g[0]] - S.WINDOW_BEFORE
        nxt = [T[i] for i in range(len(objects)) if i > g[-1]]
        hi = min(T[g[-1]] + S.WINDOW_AFTER + 1.0, (min(nxt) - 0.3) if nxt else np.inf, t[-1])
        sel = (t >= lo) & (t <= hi)
        fr = fit_objects(rm, v, w, objs, list(g), N, sel, outer=3)
        for j in g:
            objs[j] = fr.objects[j]
        fits.append(fr)
    return fits


def _judged(echo_test, ctx, echoes, objects, N, warnings):
    """The echoes (and objects) ``echo_test`` keeps, shallowest first, each judged on the record minus every
    other object still kept (a dropped fit's model would leave its own reverberation in the others' residual)."""
    rm, v, t = ctx["rm"], ctx["v"], ctx["t"]
    kept_e, kept_o, dropped = [], list(objects), []
    for e in sorted(echoes, key=lambda o: o["depth"]):
        j = int(np.argmin([abs(d - e["depth"]) for d, _ in kept_o]))
        others = [(int(round(d)), m) for i, (d, m) in enumerate(kept_o) if i != j]
        rest = [o for o in echoes if o is not e and not any(o is x for x in dropped)]
        reason = echo_test(t, v - rm.signal(others, N), e, rest)
        if reason:
            warnings.append(reason)
            dropped.append(e)
            del kept_o[j]
        else:
            kept_e.append(e)
    return kept_e, kept_o


def _echoes(ctx, fits, zs, warnings, N):
    """One dict per object, shallowest first (see :class:`~.result.EchoEstimate`)."""
    model, rm = ctx["model"], ctx["rm"]
    out = []
    all_objs = [(int(round(d)), m) for fr in fits for d, m in [fr.objects[j] for j in fr.free]]
    for fr in fits:
        nu = max(fr.n - fr.cov.shape[0], 1)
        rchi2 = fr.chi2 / nu
        scale = math.sqrt(max(1.0, rchi2))
        one = fr.objects[fr.free[0]][0] if len(fr.free) == 1 else None       # the object a warning concerns
        if rchi2 > MISFIT_RCHI2:
            warnings.append(CodedWarning(f"the record differs from the table's model near t = "
                                         f"{min(fr.arrivals.values()):.2f} (reduced chi2 {rchi2:.3g}): intervals were "
                                         f"widened by {scale:.2g}", "model_mismatch", depth=one))
        if not fr.converged:
            warnings.append(CodedWarning("the fit of the object(s) at " + ", ".join(
                f"{fr.objects[j][0]:.1f}" for j in fr.free) + " had not fully converged", "fit_unconverged", depth=one))
        for k, j in enumerate(fr.free):
            d, m = fr.objects[j]
            vd, vl = float(fr.cov[2 * k, 2 * k]), float(fr.cov[2 * k + 1, 2 * k + 1])
            if not (math.isfinite(vd) and math.isfinite(vl) and vd >= 0 and vl >= 0):
                warnings.append(CodedWarning(f"the fit of the object at {d:.1f} does not constrain its depth and mass "
                                             "(singular normal equations): its intervals are nominal (±1 grain, ±1 "
                                             "in ln m)", "fit_singular", depth=d))
                vd, vl = 1.0, 1.0
            sd = math.hypot(math.sqrt(vd) * scale, DEPTH_FLOOR)
            sl = math.hypot(math.sqrt(vl) * scale, LNM_FLOOR)
            if not fr.converged:      # still moving between simulator iterations: allow the last swing
                sd, sl = math.hypot(sd, UNCONVERGED_DEPTH), math.hypot(sl, UNCONVERGED_LNM)
            # the record cannot tell it from a host grain (see host_floor)
            host_like = abs(math.log(m)) <= Z90 * math.hypot(math.sqrt(vl) * scale, ctx["host_floor"])
            if rchi2 > GROSS_RCHI2:
                # The model misses the echo by far more than its noise: the object lies somewhere under the
                # unexplained echo, whose extent is the object's length or the gap to a neighbour fitted into it.
                near = [abs(o[0] - d) for o in all_objs if abs(o[0] - d) > 0.5] + [float(rm.count)]
                sd = max(sd, min(near) / Z90)
                sl = max(sl, GROSS_LNM / Z90)
                warnings.append(CodedWarning(f"the depth of the object at {d:.1f} is known only to within the "
                                             f"unexplained echo: interval widened to ±{Z90 * sd:.1f} grains",
                                             "depth_unexplained", depth=d))
            if Z90 * sl > MAX_LN_SPREAD:
                warnings.append(CodedWarning(f"the record does not constrain the mass of the object at {d:.1f}: its "
                                             "interval is unbounded", "mass_unconstrained", depth=d))
                sl = MAX_LN_SPREAD / Z90
            z = min(zs, key=lambda x: abs(x[0] - d))[1] if zs else float("nan")
            T = float(fr.arrivals[j])
            idx = all_objs.index((int(round(d)), m)) if (int(round(d)), m) in all_objs else None
            t_end = float(ctx["t"][-1])
            e = rm.echo(all_objs, idx, N, T + 0.3) if idx is not None else np.zeros(1)
            mult = ()
            if 2.0 * T - MULTIPLE_SPAN < t_end:
                # the object alone in an unbounded chain: its multiples without the other objects' echoes
                # (which it changes by transmission) or the bottom's
                alone = rm.fine_signal([(int(round(d)), m)], ctx["N_unbounded"], t_end)
                ref = rm.fine_signal([], ctx["N_unbounded"], t_end)
                k = min(alone.size, ref.size)
                mult = multiple_times(alone[:k] - ref[:k], rm.fine, T, t_end)
            k0 = min(int(round(T / rm.fine)), e.size - 1)
            near = e[max(k0 - 25, 0):k0 + 26]
            peak = float(near[int(np.argmax(np.abs(near)))]) if near.size else 0.0
            if m < model.mass[0] or m > model.mass[-1]:
                warnings.append(CodedWarning(f"object at {d:.1f}: mass ratio {m:.3g} lies outside the table's grid "
                                             f"[{model.mass[0]:g}, {model.mass[-1]:g}] (simulated, but not calibrated "
                                             "there)", "mass_off_grid", depth=d))
            noise = math.sqrt(ctx["sigma"] ** 2 + (SC.MODEL_FLOOR * ctx["vi"]) ** 2)
            out.append({**dict(depth=float(d), depth_interval=(d - Z90 * sd, d + Z90 * sd),
                            depth_m=float(model.depth_in_metres(d)), arrival_time=T,
                            reflector="light" if m < 1 else "heavy", mass_ratio=float(m),
                            mass_ratio_interval=(m * math.exp(-Z90 * sl), m * math.exp(Z90 * sl)),
                            snr=abs(peak) / noise, detection_statistic=float(z), peak_velocity=peak,
                            depth_sigma=sd, rchi2=rchi2, converged=bool(fr.converged),
                            host_like=host_like, multiples=mult), **shape_fields(ctx, fr, j, N, warnings, sd)})
    out.sort(key=lambda e: e["depth"])
    return out


def multiple_times(e, fine, T, t_end, most=4):
    """Leading-peak times of the surface multiples of an echo arriving at ``T``, within ``t_end``.

    The ``k``-th multiple has gone down and back ``k`` times: it peaks near ``k·T``, a little later as it
    weakens and slows. It is located as the largest ``|e|`` within ``k·T ± (MULTIPLE_SPAN + 5 % of k·T)``
    (``e``: the object's echo on the fine grid of step ``fine``, from t = 0).

    Returns
    -------
    tuple of float
        Time units; empty when the record ends before the first multiple.
    """
    out = []
    if not T > 0:
        return ()
    for k in range(2, most + 1):
        c = k * T
        half = MULTIPLE_SPAN + 0.05 * c
        full = int((c + half) / fine)
        # an early echo's span would reach back to the previous arrival (or before t = 0): start midway
        lo = max(int((c - half) / fine), int((k - 0.5) * T / fine))
        hi = min(full, int(t_end / fine), e.size - 1)
        if hi - lo < 3:
            break
        seg = np.abs(e[lo:hi + 1])
        i = int(np.argmax(seg))
        if not seg[i] > 0 or (hi < full and i >= seg.size - 3):
            break                      # the record ends on the multiple's rise: its peak is not in it
        out.append(float((lo + i) * fine))
    return tuple(out)


def _searched(ctx, vi, bottom, warnings):
    """[shallowest, deepest] depth whose echo the record could show (grains): the table's first depth to the
    depth whose echo arrives when the search ends (the record's end, or just before the bottom's echo), at most
    an object's length above the bottom."""
    reach, rm = ctx["reach"], ctx["rm"]
    first = float(reach.model.depth[0])
    t_hi = ctx["t_hi"] if bottom is None else min(ctx["t_hi"], bottom.get("searched_to", bottom["T"] - 0.4))
    T0 = float(reach.features(vi, first, 0.5)[0])
    if t_hi <= T0:
        warnings.append(CodedWarning(f"the record ends (t = {ctx['t'][-1]:.3g}) before an echo from the shallowest "
                                     f"calibrated depth ({first:g}) could arrive: nothing was searched",
                                     "nothing_searched"))
        return (first, first)
    hi = reach.depth_at(vi, t_hi, 0.5)
    if bottom is not None:
        hi = min(hi, bottom["depth"] - rm.count)
    else:
        warnings.append(CodedWarning(f"objects deeper than {hi:.0f} grains cannot be seen in this record (it ends at "
                                     f"t = {ctx['t'][-1]:.3g} before the bottom's echo)", "search_limited"))
    return (first, float(hi))
