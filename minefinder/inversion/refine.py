"""Full-waveform refinement: objects and medium fitted jointly to a record, the simulator in the loop.

:func:`refine` starts from an estimate (its ``echoes``) and a fitted medium (:class:`~.medium_fit.MediumFit`)
and fits, with :func:`scipy.optimize.least_squares`, ::

    p = (d_1, ln m_1, …, d_K, ln m_K, ln s, γ, vᵢ)

to the record's head wave (the medium fit's window) and the stretch the echoes occupy (from
``WINDOW_BEFORE`` before the first echo's leading peak to ``WINDOW_AFTER`` after the last), with the chain
length held at the estimate's bottom (unbounded when none was found). Every evaluation simulates the medium
``a·s``, dashpot ``γ``, impulse ``vᵢ`` with the objects at their integer depths ``floor(d_j)``; fractional
depths are the time-aligned blend of each object's echoes at ``floor(d_j)`` and ``floor(d_j) + 1``
(:meth:`~.simmodel.RecordModel.blend`, as the estimate's own fits use). The light cone keeps each run to the
grains that can reach the surface in time; depth derivatives reuse the cached runs (no new simulation).

Weights are the noise σ and the estimate's model floor (``MODEL_FLOOR``·vᵢ; ``FLOOR_HEAD``·vᵢ in the head wave).
The Jacobian's columns in ln m, ln s, γ, vᵢ hold the runs without each object at the current point (1 + K runs a
column instead of 1 + 2K). 90 % intervals come from its covariance, scaled by the worst window's reduced χ²
when above 1 (said in ``message``), with model floors in quadrature (depth and ln m as the estimate's; ln s,
vᵢ and γ). A fit that stops short of its tolerances, or that a Gauss–Newton step would still move, is
reported as not converged, without intervals.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ..base.validate import number, positive_int
from ..base.errors import EstimateError, SceneError
from ..echo.features import lead_time
from ..io.signal import as_signal
from .medium_fit import DAMPING_NEGLIGIBLE, WINDOW_END, Z90, MediumFit, depth_log_s_derivative
from .known_medium import load_estimate_table
from .result import Estimate
from .sequential import MODEL_FLOOR, FLOOR_HEAD, HEAD_FLOOR_END, WINDOW_AFTER, WINDOW_BEFORE
from .simfit import DEPTH_FLOOR, LNM_FLOOR, MASS_BOUNDS
from .simmodel import FINE_DS, N_UNBOUNDED, RecordModel, map_pairwise

#: Finite-difference steps of the Jacobian: depth (grains), ln m, ln s, γ, vᵢ (relative).
STEPS = dict(depth=0.02, lnm=0.01, log_s=1e-4, damping=2e-3, vi=1e-4)
#: Stiffness scales the fit may reach.
S_BOUNDS = (0.2, 5.0)
#: Floors added in quadrature (the model's own coherent error against a record made at another step): ln s
#: (the medium fit's: a record at the automatic step moves s by up to ~8e-5), relative vᵢ and relative γ.
LOG_S_FLOOR, VI_FLOOR, DAMPING_FLOOR = 1e-4, 2e-5, 1e-3
#: Solver step of a damped medium's runs: a 20 %-loss record made at 5e-4 is refitted at this step to γ within
#: 1e-5 (relative) and vᵢ within 2e-6; at 4e-3 the head wave's model error moves vᵢ by 9e-6.
DAMPED_DT = 2e-3
#: Reduced χ² above which the record holds what the refined model does not (an unmodelled object, clutter).
MISFIT_RCHI2 = 3.0


@dataclass(frozen=True)
class Refinement:
    """Result of :func:`refine` (the medium fit's units: the table's program units). Intervals are 90 %.

    Attributes
    ----------
    depths, depth_intervals : tuple of float, tuple of (float, float)
        Refined 1-based depth of each object's shallowest grain (grains), shallowest first.
    mass_ratios, mass_ratio_intervals : tuple of float, tuple of (float, float)
    stiffness_scale, stiffness_scale_interval : float, (float, float)
        ``s = a_record / a_table``.
    damping, damping_interval : float, (float, float)
        Contact dashpot γ (clipped at 0).
    vi, vi_interval : float, (float, float)
        Impulse velocity (the signal's velocity units).
    rchi2, rchi2_head, rchi2_echoes : float
        Reduced χ² of the fit over all fitted samples, the head wave and the echoes' window.
    rms_residual, interval_scale : float
        RMS residual over vᵢ in the echoes' window; ``√max(1, χ²/ν)`` (the worst window's) on the covariance.
    window : (float, float)
        The echoes' window (the signal's time units); the head wave ``[ds, fitted_window[1]]`` is fitted too.
    grains : int
        Chain length held (:data:`~.simmodel.N_UNBOUNDED` without a bottom).
    n_forward, n_evaluations : int
        Simulations run (cache hits not counted); model evaluations (function and Jacobian columns).
    converged : bool
        The least squares met its tolerances. Unconverged: values are the last iterate, intervals are None.
    message : str
        The optimiser's message, the interval scaling and what the misfit says.
    cpu_time, wall_time : float
        Seconds of process CPU time and of wall clock.
    """

    depths: tuple
    depth_intervals: tuple | None
    mass_ratios: tuple
    mass_ratio_intervals: tuple | None
    stiffness_scale: float
    stiffness_scale_interval: tuple | None
    damping: float
    damping_interval: tuple | None
    vi: float
    vi_interval: tuple | None
    rchi2: float
    rchi2_head: float
    rchi2_echoes: float
    rms_residual: float
    interval_scale: float
    window: tuple
    grains: int
    n_forward: int
    n_evaluations: int
    converged: bool
    message: str
    cpu_time: float = 0.0
    wall_time: float = 0.0

    def to_dict(self) -> dict:
        """JSON-ready dict (the ``refinement`` block of ``minefinder estimate --refine --json``)."""
        d = {k: _plain(getattr(self, k)) for k in ("depths", "depth_intervals", "mass_ratios",
             "mass_ratio_intervals", "stiffness_scale", "stiffness_scale_interval", "damping", "damping_interval",
             "vi", "vi_interval", "window", "grains", "n_forward", "converged", "message", "cpu_time")}
        d["misfit"] = {"rchi2": _plain(self.rchi2), "rchi2_head": _plain(self.rchi2_head),
                       "rchi2_echoes": _plain(self.rchi2_echoes), "rms_residual_per_vi": _plain(self.rms_residual),
                       "interval_scale": self.interval_scale}
        return d

    def summary(self) -> str:
        """Several human-readable lines."""
        state = "converged" if self.converged else "NOT converged (last iterate, no intervals)"
        lines = [f"full-waveform refinement ({state}, {self.n_forward} simulations, {self.cpu_time:.1f} s CPU):"]
        for k, (d, m) in enumerate(zip(self.depths, self.mass_ratios)):
            lines.append(f"  object depth {d:.3f}{_iv(self.depth_intervals, '.2f', k)}, mass ratio {m:.4g}"
                         f"{_iv(self.mass_ratio_intervals, '.4g', k)}")
        lines.append(f"  stiffness x{self.stiffness_scale:.5f}{_iv(self.stiffness_scale_interval, '.5f')}, damping "
                     f"{self.damping:.4g}{_iv(self.damping_interval, '.4g')}, vi {self.vi:.6g}"
                     f"{_iv(self.vi_interval, '.6g')}")
        lines.append(f"  misfit: reduced chi2 {self.rchi2:.3g} (head wave {self.rchi2_head:.3g}, echoes "
                     f"{self.rchi2_echoes:.3g}), rms residual {self.rms_residual:.2g}·vi")
        if self.message:
            lines.append(f"  note: {self.message}")
        return "\n".join(lines)


def _apart(echoes, count):
    """``(kept, merged)``: the echoes (shallowest first) each at least ``count + 1`` grains below the one kept
    before it, and the depths of those dropped. Two objects closer than that share grains in the model (or
    would, at the blend's ``floor(d) + 1``); the record cannot tell them from one longer object."""
    kept, merged = [], []
    for e in echoes:
        if kept and float(e.depth) < float(kept[-1].depth) + count + 1:
            merged.append(float(e.depth))
        else:
            kept.append(e)
    return kept, merged


def depth_boxes(depths, count, grains):
    """Bounds ``(lo, hi)`` (lists of K floats, grains) on the depths of K objects of ``count`` grains starting
    at ``depths`` (ascending, each ``count + 1`` below the previous): every choice inside the boxes keeps each
    object, and the integer depth above it that the blend uses, clear of its neighbours and of the wall under
    grain ``grains``. Neighbours split the gap between them at its middle."""
    k = len(depths)
    mid = [0.5 * (depths[j] + depths[j + 1]) for j in range(k - 1)]
    lo = [1.0] + [m + 0.5 * (count + 1) for m in mid]
    hi = [m - 0.5 * (count + 1) for m in mid] + [float(grains - count - 1)]
    return lo, hi


def _iv(x, fmt, k=None):
    x = x if k is None or x is None else x[k]
    return "" if x is None else f" [{x[0]:{fmt}}, {x[1]:{fmt}}]"


def _plain(x):
    """Tuples as lists, numpy numbers as floats, non-finite floats as None (recursively)."""
    if isinstance(x, (tuple, list)):
        return [_plain(y) for y in x]
    if isinstance(x, (bool, int, str)) or x is None:
        return x
    return float(x) if math.isfinite(float(x)) else None


def _start(estimate, medium_fit, table_scene):
    """(exponent, s, γ, vᵢ, head-window end, table scene, time factor of the estimate's frame)."""
    if medium_fit is not None:
        if not isinstance(medium_fit, MediumFit):
            raise EstimateError(f"medium_fit must be a MediumFit, got {type(medium_fit).__name__}",
                                parameter="medium_fit")
        m, mapped = medium_fit, estimate.medium is not None     # mapped: the estimate saw t·f, v·f
        return (m.exponent, m.stiffness_scale, m.damping if m.damped else 0.0, m.vi, m.fitted_window[1],
                m.table_scene, m.time_factor if mapped else 1.0)
    if table_scene is None:
        raise EstimateError("give the fitted medium, or the table's base scene", parameter="medium_fit")
    med = estimate.medium
    if med is None:               # the table's own medium
        return (estimate.exponent, 1.0, 0.0, estimate.vi, WINDOW_END, table_scene, 1.0)
    s = float(med["stiffness_scale"])
    f = s ** (1.0 / (2.0 * (float(med["exponent"]) - 1.0)))
    g = float(med["damping"])
    if med.get("damping_law") == "viscoelastic":         # ``damping`` is then the viscoelastic law's η
        table_scene = table_scene.with_(chain={"damping_law": "viscoelastic"})
    return (float(med["exponent"]), s, g if g > DAMPING_NEGLIGIBLE else 0.0, float(med["vi"]),
            float(med["fitted_window"][1]), table_scene, f)


class _Model:
    """The record's model at ``x = (d_1, ln m_1, …, ln s, γ, vᵢ)`` on the fitted samples ``tq``."""

    def __init__(self, table_scene, exponent, t, tq, count, contact_ratios, grains, dt, k):
        self.table_scene, self.exponent, self.t, self.tq = table_scene, float(exponent), t, tq
        self.count, self.contact_ratios, self.grains, self.dt, self.k = count, contact_ratios, grains, dt, k
        self.duration, self.n_sims, self.calls = float(tq[-1]) + 4 * (t[1] - t[0]), 0, 0

    def record_model(self, log_s, gamma, vi):
        ch = self.table_scene.chain
        chain = replace(ch, contact_coefficient=ch.contact_coefficient * math.exp(log_s),
                        wall_contact_coefficient=None if ch.wall_contact_coefficient is None
                        else ch.wall_contact_coefficient * math.exp(log_s),
                        exponent=self.exponent, damping=max(float(gamma), 0.0), mass_spread=0.0,
                        diameter_spread=0.0, material=None, wall_material=None)
        base = replace(self.table_scene, chain=chain, impurities=())
        return RecordModel(base, vi, self.t, count=self.count, dt=self.dt, contact_ratios=self.contact_ratios)

    def __call__(self, x, hold=None, hold_times=False):
        """The model at ``x`` on ``tq``; ``self.parts`` keeps each object's run without it and echo times.

        ``hold``: another evaluation's ``parts``, reused (a run ``r`` without the object enters the blend only as
        ``(1 − f)·r(t − fΔ) + f·r(t + (1 − f)Δ) − r(t)``, second order in Δ); ``hold_times``: their times too.
        """
        y, self.parts, n = self.evaluate(x, hold, hold_times)
        self.calls += 1
        self.n_sims += n
        return y

    def evaluate(self, x, hold=None, hold_times=False):
        """``(y, parts, simulations run)`` at ``x``, touching no state of its own (safe on two threads)."""
        k = self.k
        d = [float(x[2 * j]) for j in range(k)]
        m = [math.exp(float(x[2 * j + 1])) for j in range(k)]
        rm = self.record_model(x[2 * k], x[2 * k + 1], x[2 * k + 2])
        cfg = [(int(math.floor(d[j])), m[j]) for j in range(k)]
        tq, dur, N = self.tq, self.duration, self.grains
        s0f = rm.fine_signal(cfg, N, dur)
        y = rm.at(s0f, tq)
        parts = []
        for j in range(k):
            f = d[j] - cfg[j][0]
            if hold is None:
                try:
                    e_lo, e_hi, T_lo, T_hi = rm.echo_pair(cfg, j, N, dur)
                except SceneError:    # lo + 1 would overlap a neighbour or the wall: the depth is held at lo
                    parts.append(None)
                    continue
                parts.append((s0f - e_lo, T_lo, T_hi))
            else:
                if hold[j] is None or f <= 0:
                    parts.append(hold[j])
                    continue
                ref, T_lo, T_hi = hold[j]
                hi = list(cfg)
                hi[j] = (cfg[j][0] + 1, m[j])
                e_lo, e_hi = s0f - ref, rm.fine_signal(hi, N, dur) - ref
                if not hold_times:
                    T_lo, T_hi = lead_time(e_lo, rm.fine), lead_time(e_hi, rm.fine)
                parts.append((ref, T_lo, T_hi))
            if f > 0:
                y = y + rm.blend(e_lo, e_hi, T_lo, T_hi, f, tq) - rm.at(e_lo, tq)
        return y, parts, rm.n_sims


def refine(signal, estimate: Estimate, medium_fit: MediumFit | None = None, *, noise: float | None = None,
           table=None, table_scene=None, dt: float | None = None, max_evaluations: int = 40) -> Refinement:
    """Refine every echo's depth and mass and the medium's ``s``, ``γ``, ``vᵢ`` jointly (module docstring).

    Parameters
    ----------
    signal : Signal, SimulationResult or (t, v)
        The record in the medium fit's units (the table's program units, before the fitted medium's
        similarity), uniformly sampled from the impulse (``t[0] = 0``), shape (M,).
    estimate : Estimate
        A first estimate with at least one echo (``estimate_in_medium(...).estimate``, or :func:`estimate`'s
        in the table's medium); its bottom, if found, fixes the chain length.
    medium_fit : MediumFit, optional
        The fitted medium (start of ``s``, ``γ``, ``vᵢ`` and the head-wave window). Without it the estimate's
        ``medium`` block is the start (or, with none, the table's medium); ``table_scene`` is then required.
    noise : float, optional
        White-noise σ of the record (velocity units); default the estimate's, in the record's frame.
    table : Table, path or None
        The table whose objects' contact law and count the model uses (default: the exponent's shipped one).
    table_scene : Scene, optional
        The table's base scene, when no ``medium_fit`` is given.
    dt : float, optional
        Fixed solver step of every run (below the sample interval: rounded down to divide it); default
        :data:`DAMPED_DT` for a damped start, else the start medium's automatic step (mass-0.2 object).
    max_evaluations : int
        Most function evaluations of the least squares (not counting Jacobians).

    Returns
    -------
    Refinement

    Raises
    ------
    EstimateError
        No echo to refine, an argument of the wrong type or range, a record that does not start at 0.
    """
    from scipy.optimize import least_squares

    clock, cpu = time.perf_counter(), time.process_time()
    if not isinstance(estimate, Estimate):
        raise EstimateError(f"estimate must be an Estimate, got {type(estimate).__name__}", parameter="estimate")
    if not estimate.echoes:
        raise EstimateError("the estimate has no echoes: nothing to refine", parameter="estimate")
    max_evaluations = positive_int(max_evaluations, "max_evaluations", error=EstimateError, maximum=10_000,
                                   parameter="max_evaluations")
    sig = as_signal(signal)
    t, v = np.asarray(sig.t, float), np.asarray(sig.v, float)
    ds = float(t[1] - t[0])
    if abs(t[0]) > 1e-9 * ds:
        raise EstimateError("the refinement needs a record starting at the impulse (t = 0)", parameter="signal")
    n_exp, s0, g0, vi0, head_end, tscene, f = _start(estimate, medium_fit, table_scene)
    tab = load_estimate_table(table, n_exp)
    sigma = (float(estimate.noise_sigma) / f if noise is None else
             number(noise, "noise", error=EstimateError, minimum=0.0, maximum=1e100, parameter="noise"))
    dt = None if dt is None else number(dt, "dt", error=EstimateError, minimum=1e-6, maximum=1.0, parameter="dt")
    count = int(min(estimate.echoes, key=lambda e: e.depth).count or tab.count)
    echoes, merged = _apart(sorted(estimate.echoes, key=lambda e: e.depth), count)
    k = len(echoes)
    grains = int(round(estimate.bottom.depth)) if estimate.bottom is not None else N_UNBOUNDED
    x0 = [q for e in echoes for q in (float(e.depth), math.log(float(e.mass_ratio)))]
    x0 += [math.log(s0), max(g0, 0.0), vi0]

    # the echoes' window and the head wave's
    fine = ds / math.ceil(ds / FINE_DS - 1e-9)
    if dt is None:
        dt = DAMPED_DT if g0 > 0 else float(_Model(tscene, n_exp, t, t[:2], count, tab.impurity_contact_ratios,
                                                   grains, None, k).record_model(math.log(s0), 0.0, vi0).dt)
    if dt < fine:               # a step finer than the samples divides them (as the medium fit's does)
        dt = fine / math.ceil(fine / dt - 1e-9)
    arr = [float(e.arrival_time) / f for e in echoes]      # the estimate's frame → the record's
    lo_t, hi_t = min(arr) - WINDOW_BEFORE, min(max(arr) + WINDOW_AFTER, float(t[-1]))
    if not lo_t < hi_t:
        raise EstimateError(f"the record ends (t = {t[-1]:.4g}) before its echoes", parameter="signal")
    head, win = (t >= ds) & (t <= head_end), (t >= lo_t) & (t <= hi_t)
    sel = head | win
    tq, vq = t[sel], v[sel]
    floor = vi0 * np.where(tq < HEAD_FLOOR_END, FLOOR_HEAD, MODEL_FLOOR)
    sw = 1.0 / np.sqrt(sigma**2 + floor**2)
    model = _Model(tscene, n_exp, t, tq, count, tab.impurity_contact_ratios, grains, dt, k)

    memo, last = {}, {}
    # finite-difference steps, also the least squares' variable scales
    scale = np.array([STEPS["depth"], STEPS["lnm"]] * k + [STEPS["log_s"], STEPS["damping"], STEPS["vi"] * vi0])

    def resid(x):
        key = np.asarray(x, float).tobytes()
        if key not in memo:
            memo.clear()
            memo[key] = ((model(x) - vq) * sw, model.parts)
        return memo[key][0]

    def jac(x):
        r0 = resid(x)
        parts = memo[np.asarray(x, float).tobytes()][1]
        J = np.empty((r0.size, x.size))

        def column(i):
            h = float(scale[i])
            if i < 2 * k and i % 2 == 0 and math.floor(x[i] + h) != math.floor(x[i]):
                h = -h                  # stay on the same pair of integer depths: the runs are cached
            q = x + h * (np.arange(x.size) == i)
            if i < 2 * k and i % 2 == 0:          # depth: the same runs, blended at another fraction
                y, _, n = model.evaluate(q)
            else:                                  # the runs without each object are held at x
                y, _, n = model.evaluate(q, hold=parts, hold_times=i >= 2 * k)
            return ((y - vq) * sw - r0) / h, n

        # columns two at a time (the simulation kernel releases the GIL)
        for i, (col, n) in enumerate(map_pairwise(column, range(x.size))):
            J[:, i] = col
            model.calls += 1
            model.n_sims += n
        last["J"] = J
        return J

    def settled(intermediate_result):
        # Stop once an iteration moves every parameter by less than a tenth of its standard error.
        x, prev = intermediate_result.x, last.get("x")
        last["x"] = np.array(x, float)
        if prev is not None and "J" in last and np.all(
                np.abs(x - prev) < 0.1 * np.sqrt(np.abs(np.diag(np.linalg.pinv(last["J"].T @ last["J"]))))):
            raise StopIteration

    d_lo, d_hi = depth_boxes([float(e.depth) for e in echoes], count, grains)
    lb = np.array([q for j in range(k) for q in (d_lo[j], math.log(MASS_BOUNDS[0]))]
                  + [math.log(S_BOUNDS[0]), 0.0, 0.5 * vi0])
    ub = np.array([q for j in range(k) for q in (d_hi[j], math.log(MASS_BOUNDS[1]))]
                  + [math.log(S_BOUNDS[1]), np.inf, 2.0 * vi0])
    x0 = np.clip(np.array(x0), lb, ub)
    try:
        res = least_squares(resid, x0, jac=jac, bounds=(lb, ub), x_scale=scale, method="trf", ftol=1e-6,
                            xtol=1e-8, gtol=1e-8, max_nfev=max_evaluations, callback=settled)
    except SceneError as exc:       # the depth boxes keep the objects apart: a medium the scene refuses
        raise EstimateError(f"the refinement left the modelled media: {exc}") from exc
    x, J = res.x, res.jac
    r, F = resid(x), J.T @ J
    rh, re_ = r[head[sel]], r[win[sel]]
    rchi2 = float(r @ r) / max(r.size - x.size, 1)
    rchi2_head = float(rh @ rh) / max(rh.size - 3, 1) if rh.size else float("nan")
    rchi2_echo = float(re_ @ re_) / max(re_.size - 2 * k, 1)
    worst = max(c for c in (rchi2, rchi2_head, rchi2_echo) if math.isfinite(c))
    iscale = math.sqrt(max(1.0, worst))
    rms = float(np.sqrt(np.mean((re_ / sw[win[sel]]) ** 2))) / float(x[-1])
    notes = ["settled: the last step moved every parameter by < 0.1 σ" if res.status == -2 else str(res.message)]
    notes += [f"the object at {d:.1f} lies within one object's length of the one above it: refined as one object"
              for d in merged]
    converged = bool(res.status > 0 or res.status == -2)
    dn, cov = 1.0 / np.sqrt(np.maximum(np.diag(F), 1e-300)), None
    if not converged:
        notes.append("the least squares stopped before its tolerances: the values are its last iterate")
    elif not np.all(np.isfinite(F)) or np.linalg.cond(F * np.outer(dn, dn)) > 1e12:
        notes.append("the normal equations are singular: no intervals")
    else:
        cov = np.linalg.inv(F) * iscale**2
    if iscale > 1:
        notes.append(f"intervals scaled by sqrt of the reduced chi2 {worst:.3g}")
    if worst > MISFIT_RCHI2:
        notes.append(f"the refined model does not explain the record (reduced chi2 {worst:.3g}): it holds "
                     "something the model lacks (another object, clutter, another medium)")
    sd = np.sqrt(np.diag(cov)) if cov is not None else None
    if sd is not None:
        # Converged also means: a Gauss–Newton step from here moves no parameter by a quarter of its spread.
        if np.any(np.abs(np.linalg.solve(F, -(J.T @ r))) > 0.25 * np.maximum(sd, scale)):
            converged, sd = False, None
            notes.append("a further Gauss-Newton step would still move the parameters: not converged")
    depths = tuple(float(x[2 * j]) for j in range(k))
    masses = tuple(math.exp(float(x[2 * j + 1])) for j in range(k))
    d_iv = m_iv = s_iv = g_iv = v_iv = None
    if sd is not None:
        def sym(c, sigma):
            return (c - Z90 * sigma, c + Z90 * sigma)

        # the stiffness floor moves the depth along the arrival-time ridge (d ∝ s^0.4 for Hertz)
        d_iv = tuple(sym(d, math.hypot(sd[2 * j], DEPTH_FLOOR, LOG_S_FLOOR * depth_log_s_derivative(
            tscene, n_exp, d))) for j, d in enumerate(depths))
        m_iv = tuple(tuple(np.exp(sym(math.log(m), math.hypot(sd[2 * j + 1], LNM_FLOOR))))
                     for j, m in enumerate(masses))
        s_iv = tuple(np.exp(sym(float(x[2 * k]), math.hypot(sd[2 * k], LOG_S_FLOOR))))
        g = float(x[2 * k + 1])
        g_iv = sym(g, math.hypot(sd[2 * k + 1], DAMPING_FLOOR * g))
        g_iv = (max(0.0, g_iv[0]), g_iv[1])
        v_iv = sym(float(x[-1]), math.hypot(sd[2 * k + 2], VI_FLOOR * float(x[-1])))
    return Refinement(
        depths=depths, depth_intervals=d_iv, mass_ratios=masses, mass_ratio_intervals=m_iv,
        stiffness_scale=math.exp(float(x[2 * k])), stiffness_scale_interval=s_iv,
        damping=max(float(x[2 * k + 1]), 0.0), damping_interval=g_iv, vi=float(x[2 * k + 2]), vi_interval=v_iv,
        rchi2=rchi2, rchi2_head=rchi2_head, rchi2_echoes=rchi2_echo, rms_residual=rms, interval_scale=iscale,
        window=(float(lo_t), float(hi_t)), grains=grains, n_forward=model.n_sims, n_evaluations=model.calls,
        converged=converged, message="; ".join(notes), cpu_time=time.process_time() - cpu,
        wall_time=time.perf_counter() - clock)


def refine_record(result, *, noise: float | None = None, max_evaluations: int = 40) -> Refinement | None:
    """:func:`refine` of a :class:`~.medium.RecordEstimate` (what ``minefinder estimate --refine`` runs).

    Parameters
    ----------
    result : RecordEstimate
        From :func:`~.medium.estimate_record` of a SIGNAL (its ``t``, ``v`` are the record in the table's
        units, mapped by the fitted medium's similarity when the medium was fitted).
    noise : float, optional
        White-noise σ of the record in the record's own units.
    max_evaluations : int
        As for :func:`refine`.

    Returns
    -------
    Refinement or None
        None when the estimate has no echo. ``vi``, its interval and ``window`` are in the record's units.
    """
    est = result.estimate
    if result.t is None:
        raise EstimateError("the refinement needs a SIGNAL (features alone hold no waveform)", parameter="signal")
    if not est.echoes:
        return None
    med = est.medium
    f = 1.0 if med is None else float(med["stiffness_scale"]) ** (1.0 / (2.0 * (float(med["exponent"]) - 1.0)))
    vf = result.mapping.velocity_factor / f          # table velocity per record velocity, before the fit's map
    ref = refine((np.asarray(result.t) / f, np.asarray(result.v) / f), est, None,
                 noise=None if noise is None else noise * vf, table=result.table,
                 table_scene=result.table.base_scene, max_evaluations=max_evaluations)
    tf = result.mapping.time_factor / f
    return replace(ref, vi=ref.vi / vf, vi_interval=None if ref.vi_interval is None
                   else (ref.vi_interval[0] / vf, ref.vi_interval[1] / vf),
                   window=(ref.window[0] / tf, ref.window[1] / tf))
