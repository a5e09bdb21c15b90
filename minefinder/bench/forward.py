"""The forward sections of the study: integrators against their step, shortcuts, scaling, drift, kernel speed.

Every function returns plain rows (dicts with the columns of :data:`~minefinder.bench.runs.COLUMNS`).
"""

from __future__ import annotations

import math

import numpy as np

from ..scene.schema import Scene, paper_scene
from .frontier import convergence_order, mark_frontier
from .runs import (METHODS, EchoRun, References, compare_runs, cpu_timed, echo_run, energy_error, log_message,
                   new_row, run_cost, sqrt_floor_ns)

# -- forward accuracy ---------------------------------------------------------------------------------

def _measure(base: Scene, ref: EchoRun, method, dt, *, repeats, energy_interval=None, **row) -> dict:
    """One configuration's row: echo/arrival errors against ``ref``, cost, and (optionally) energy error."""
    vi = base.impulse.velocity
    row = new_row(method=method, dt=dt, grains=base.chain.grains, depth=base.impurities[0].depth, velocity=vi,
               shortcuts="window+cone", **row)
    try:
        run = echo_run(base, method, dt, repeats=repeats)
        row.update(dt=run.result.dt, duration=float(run.result.t[-1]), **compare_runs(run, ref, vi), **run_cost(run))
        if energy_interval:
            row["energy_error"] = energy_error(base, method, dt, energy_interval)
    except Exception as exc:   # divergence near the limit is a result, not a crash
        row.update(echo_error=math.inf, note=f"failed: {str(exc).splitlines()[0]}")
    return row


def forward_rows(profile: dict, refs: References, log=None) -> tuple[list[dict], dict]:
    """Every integrator from its stability limit down by factors of 2, for each impulse velocity.

    Returns
    -------
    rows : list of dict
    info : dict
        ``reference_floor[v]``, ``orders[(method, v)]`` (fitted slope and local slopes), ``contacts_open[v]``.
    """
    from ..forward import AUTO_METHOD, AUTO_SAFETY, resolve_solver

    rows, info = [], {"reference_floor": {}, "orders": {}, "contacts_open": {}}
    for vi in profile["velocities"]:
        base = paper_scene(depth=profile["depth"], velocity=vi, grains=profile["grains"])
        ref, floor = refs.get(base)
        info["reference_floor"][vi] = floor
        opened = info["contacts_open"][vi] = opened_contacts(base)
        common = dict(section="forward", impulse_load_ratio=impulse_load_ratio(base), contacts_opened=opened,
                      repeats=profile["repeats"], energy_interval=profile["energy_interval"])
        _, _, lim_auto = resolve_solver(base.with_(solver={"method": AUTO_METHOD}))
        auto_row = _measure(base, ref, "auto", "auto",
                            label=f"auto ({AUTO_METHOD} at {AUTO_SAFETY[AUTO_METHOD]:g})", **common)
        auto_row["dt_fraction"] = auto_row["dt"] / lim_auto
        rows.append(auto_row)
        for method in METHODS:
            _, _, lim = resolve_solver(base.with_(solver={"method": method}))
            n_halve = profile["halvings"][vi][method]
            log_message(log, f"forward: v_i = {vi}: {method}, {n_halve + 1} steps from the stability limit {lim:.4g}")
            for j in range(n_halve + 1):
                # Just below the limit: the limit itself is a bound, and an explicit dt above it is refused.
                dt = lim * 0.999 / 2 ** j
                rows.append(_measure(base, ref, method, dt, label=f"{method} dt_lim/2^{j}",
                                     dt_fraction=dt / lim, **common))
        this_v = [r for r in rows if r["velocity"] == vi]
        for r in this_v:
            r["seconds_ratio"] = r["seconds"] / auto_row["seconds"] if r["seconds"] != "" else ""
            r["ratio_baseline"] = "auto"
        for method in METHODS:
            fit = convergence_order([r for r in this_v if r["method"] == method], floor)
            info["orders"][(method, vi)] = fit
            for r in this_v:
                if r["method"] == method:
                    r["order"] = fit["order"]
    mark_frontier(rows)
    return rows, info


def candidate_rows(profile: dict, refs: References, method: str = "srkn4", log=None) -> list[dict]:
    """``method`` at the candidate default fractions, over impulse velocities and impurity depths.

    Where contacts open hard the error is erratic in dt (it depends on where in a step a contact re-closes),
    so the default is chosen from this dense grid rather than interpolated along a halving sweep.
    """
    from ..forward import resolve_solver

    rows = []
    for depth in profile["candidate_depths"]:
        for vi in profile["candidate_velocities"]:
            base = paper_scene(depth=depth, velocity=vi, grains=profile["grains"])
            ref, floor = refs.get(base)
            _, _, lim = resolve_solver(base.with_(solver={"method": method}))
            ratio = impulse_load_ratio(base)
            log_message(log, f"candidates: {method}, impurity at {depth}, v_i = {vi}")
            for f in profile["candidate_fractions"]:
                rows.append(_measure(base, ref, method, f * lim, repeats=1, section="candidates",
                                     label=f"{method} {f:g}×limit", dt_fraction=f,
                                     impulse_load_ratio=ratio, note=f"reference floor {floor:.2g}"))
    return rows


def opened_contacts(scene: Scene, interval: float = 0.004) -> int:
    """How many contacts open (overlap <= 0) at some snapshot during the scene's record.

    Opening happens at the top, right after the impulse and again when later waves return; snapshots every
    ``interval`` of a srkn4 run at dt = 1e-3 catch contacts that stay open for more than a few steps.
    """
    from ..forward import simulate

    r = simulate(scene.with_(solver={"method": "srkn4", "dt": 1e-3}), snapshots=interval)
    u = r.snapshot_u
    below = np.concatenate((u[:, 1:], np.zeros((u.shape[0], 1))), axis=1)
    overlap = r.model.overlaps + below - u
    return int(np.count_nonzero((overlap <= 0.0).any(axis=0)))


def impulse_load_ratio(scene: Scene) -> float:
    """The impulse's peak dynamic force over the static load of the top contact (how hard the top is hit)."""
    from ..physics import equilibrium as eq

    ch = scene.chain
    f_imp = eq.impulse_force(scene.impulse.velocity, ch.mass, ch.contact_coefficient, ch.exponent)
    f0 = ch.top_load + ch.gravity * scene.masses()[0]
    return float(f_imp / f0) if f0 > 0 else math.inf


# -- shortcuts ------------------------------------------------------------------------------------------

SHORTCUT_COMBOS = (("none", False, False), ("window", True, False), ("cone", False, True),
                   ("window+cone", True, True))


def shortcut_rows(profile: dict, log=None) -> list[dict]:
    """Active window and light cone on/off on each ``(grains, depth)`` case (srkn4, default step)."""
    rows = []
    for grains, depth in profile["shortcut_cases"]:
        vi = 0.05
        sc = paper_scene(depth=depth, velocity=vi, grains=grains)
        runs = {}
        for name, window, cone in SHORTCUT_COMBOS:
            log_message(log, f"shortcuts: N = {grains}, depth {depth}: {name}")
            runs[name] = echo_run(sc, active_window=window, light_cone=cone, repeats=profile["repeats"])
        full = runs["none"]
        for name, _, _ in SHORTCUT_COMBOS:
            run = runs[name]
            cost = run_cost(run)
            rows.append(new_row(
                section="shortcuts", label=f"N={grains} depth={depth} {name}", method=run.result.method,
                dt=run.result.dt, grains=grains, depth=depth, velocity=vi, shortcuts=name,
                duration=float(run.result.t[-1]), **cost,
                seconds_ratio=cost["seconds"] / full.seconds, ratio_baseline="none",
                grain_steps_ratio=cost["grain_steps"] / full.result.grain_steps,
                signal_diff=float(np.max(np.abs(run.result.v - full.result.v))),
                note=f"echo differs from the full chain's by {np.max(np.abs(run.echo - full.echo)):.3g}"))
    return rows


# -- scaling --------------------------------------------------------------------------------------------

def scaling_rows(profile: dict, log=None) -> list[dict]:
    """Compute against N (impurity at 500) and against depth (in the longest chain), shortcuts on and off.

    Shortcuts off is measured for the N series only: there it shows the cost that grows with N.
    """
    rows = []
    vi = 0.05
    depth_n = min(500, profile["scaling_grains"][0] // 2)
    for grains in profile["scaling_grains"]:
        sc = paper_scene(depth=depth_n, velocity=vi, grains=grains)
        for name, window, cone in (("window+cone", True, True), ("none", False, False)):
            log_message(log, f"scaling: N = {grains}, depth {depth_n}: {name}")
            run = echo_run(sc, active_window=window, light_cone=cone, repeats=profile["repeats"])
            rows.append(new_row(section="scaling", series=f"N {name}", label=f"N={grains} depth={depth_n} {name}",
                             method=run.result.method, dt=run.result.dt, grains=grains, depth=depth_n,
                             velocity=vi, shortcuts=name, duration=float(run.result.t[-1]), **run_cost(run)))
    big = profile["scaling_depth_grains"]
    for depth in profile["scaling_depths"]:
        sc = paper_scene(depth=depth, velocity=vi, grains=big)
        log_message(log, f"scaling: N = {big}, depth {depth}")
        run = echo_run(sc, repeats=profile["repeats"])
        row = new_row(section="scaling", series="depth", label=f"N={big} depth={depth} window+cone",
                   method=run.result.method,
                   dt=run.result.dt, grains=big, depth=depth, velocity=vi, shortcuts="window+cone",
                   duration=float(run.result.t[-1]), **run_cost(run))
        if profile["scaling_errors"]:
            # The default's echo error at depth: shows how the error grows with the record's length.
            ref = echo_run(sc, "srkn4", 5e-4)
            row.update(compare_runs(run, ref, vi))
            row["note"] = "echo_error against srkn4 dt = 5e-4"
        rows.append(row)
    # Ratios against the first configuration of each series, measured in the same run.
    for name in ("N window+cone", "N none", "depth"):
        series = [r for r in rows if r["series"] == name]
        for r in series:
            r["seconds_ratio"] = r["seconds"] / series[0]["seconds"]
            r["grain_steps_ratio"] = r["grain_steps"] / series[0]["grain_steps"]
            r["ratio_baseline"] = series[0]["label"]
    return rows


# -- Gear's energy drift ----------------------------------------------------------------------------------

def drift_rows(profile: dict, log=None) -> tuple[list[dict], dict]:
    """Energy over a long run (``drift_steps`` Gear steps at 1e-3), Gear at several steps beside Verlet and srkn4.

    The drift is the least-squares slope of ``(E(t) - E(0)) / E(0)`` against time; per step it is that
    times ``dt``. Returns the rows and the energy series (for the figure).
    """
    from ..forward import resolve_solver, simulate

    vi = 0.05
    t_end = profile["drift_steps"] * 1e-3
    base = paper_scene(depth=min(500, profile["grains"] // 2), velocity=vi, grains=profile["grains"])
    base = base.with_(sensor={"duration": t_end, "sample_interval": 0.05})
    _, dt_auto, _ = resolve_solver(base.with_(solver={"method": "srkn4"}))
    cases = [("gear3", dt) for dt in profile["drift_dts"]] + [("verlet", 1e-3), ("srkn4", dt_auto)]
    rows, series = [], {}
    interval = t_end / 200.0
    for method, dt in cases:
        log_message(log, f"drift: {method} dt = {dt:.4g} to t = {t_end:g}")
        sec, r = cpu_timed(simulate, base.with_(solver={"method": method, "dt": dt}), snapshots=interval)
        e = r.energy()
        rel = (e - e[0]) / e[0]
        t = r.snapshot_times
        slope = float(np.polyfit(t, rel, 1)[0])
        series[f"{method} dt={dt:.3g}"] = (t, rel)
        rows.append(new_row(section="drift", label=f"{method} dt={dt:.4g}", method=method, dt=dt,
                         grains=base.chain.grains, depth=base.impurities[0].depth, velocity=vi,
                         shortcuts="window", duration=t_end, energy_error=float(np.max(np.abs(rel))),
                         drift_per_time=slope, drift_per_step=slope * dt, seconds=sec,
                         grain_steps=r.grain_steps, force_evaluations=r.force_evaluations,
                         ns_per_grain_step=1e9 * sec / r.grain_steps,
                         ns_per_force_eval=1e9 * sec / r.force_evaluations,
                         note=f"{r.n_steps} steps; final energy change {rel[-1]:+.3e}"))
    return rows, series


# -- kernel speed -----------------------------------------------------------------------------------------


def kernel_rows(profile: dict, log=None) -> list[dict]:
    """Each integrator's full-chain ns per grain force evaluation against the sqrt floor of this run."""
    from ..forward import simulate

    log_message(log, "kernel: sqrt floor and ns per force evaluation")
    grains = profile["kernel_grains"]
    floor = sqrt_floor_ns(n=grains, repeats=profile["kernel_repeats"])
    rows = [new_row(section="kernel", label="sqrt floor", grains=grains, ns_per_force_eval=floor,
                 seconds_ratio=1.0, ratio_baseline="sqrt floor",
                 note="exact sqrt over the chain's length, vectorised, same run")]
    sc = paper_scene(depth=grains // 2, velocity=0.05, grains=grains).with_(
        sensor={"duration": profile["kernel_duration"]})
    for method in METHODS:
        runs = [cpu_timed(simulate, sc.with_(solver={"method": method}), active_window=False, light_cone=False)
                for _ in range(profile["kernel_repeats"])]
        sec, best = min(runs, key=lambda x: x[0])
        ns = 1e9 * sec / best.force_evaluations
        rows.append(new_row(section="kernel", label=f"{method} full chain", method=method, dt=best.dt,
                         grains=grains, shortcuts="none", duration=profile["kernel_duration"],
                         seconds=sec, grain_steps=best.grain_steps, force_evaluations=best.force_evaluations,
                         ns_per_grain_step=1e9 * sec / best.grain_steps, ns_per_force_eval=ns,
                         seconds_ratio=ns / floor, ratio_baseline="sqrt floor (ns per evaluation)"))
    return rows
