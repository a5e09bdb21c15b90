"""The downstream section: depth error of ``estimate`` with tables calibrated by cheaper settings."""

from __future__ import annotations

import math
import os

import numpy as np

from .runs import cpu_timed, log_message, new_row, warm_up

#: A table setting is "good" when, on every synthetic case, its depth error exceeds the best table's by at most
#: this many grains.
DOWNSTREAM_TOLERANCE = 0.1
#: Seed of the synthetic cases (fixed: every run and every table sees the same cases).
DOWNSTREAM_SEED = 515
#: Verlet and Gear make one force evaluation per step against srkn4's six; per grain-step they measured about
#: 5× and 2.7× cheaper (section ``kernel``: 1.17, 2.15 and 5.88 ns). At the automatic srkn4 step divided by
#: these they cost about as much as it.
COMPARABLE_COST_DIVISOR = {"verlet": 5.0, "gear3": 3.0}

#: Sizes of the downstream section per profile: the shipped spec's grids (calibration/paper-n2.5.toml)
#: restricted to what the profile affords; cases are drawn inside the grids.
DOWNSTREAM_PROFILES = {
    "tiny": dict(grains=300, vi=(0.01, 0.03, 0.1), depths=(20, 40, 80, 160), masses=(0.5,),
                 cases=3, case_depths=(25, 150), case_masses=(0.5,), repeats=1),
    "quick": dict(grains=1000, vi=(0.01, 0.03, 0.1), depths=(20, 29, 40, 55, 75, 102, 139, 190, 259, 354, 483),
                  masses=(0.5,), cases=16, case_depths=(25, 475), case_masses=(0.5,), repeats=2),
    "full": dict(grains=1000, vi=(0.005, 0.01, 0.02, 0.05, 0.1, 0.2),
                 depths=(20, 25, 29, 34, 40, 47, 55, 64, 75, 87, 102, 119, 139, 162, 190, 222, 259, 303, 354, 413,
                         483, 564, 659, 770, 900, 950),
                 masses=(0.25, 0.5, 0.75, 2.0), cases=32, case_depths=(25, 940),
                 case_masses=(0.3, 0.4, 0.5, 0.6, 0.7), repeats=1),
}


def every_second(grid) -> tuple:
    """Every second value of ``grid``, its last value kept (the sparse grid spans the same range)."""
    out = list(grid[::2])
    if out[-1] != grid[-1]:
        out.append(grid[-1])
    return tuple(out)


def downstream_spec(size: dict, **changes):
    """The shipped spec of the paper's medium (n = 2.5) on the grids of ``size``, with ``changes`` applied."""
    from dataclasses import replace

    from ..calibrate import CalibrationSpec
    from ..tables.format import shipped_table_dir

    spec = CalibrationSpec.from_toml(shipped_table_dir() / "paper-n2.5.toml", vi=list(size["vi"]),
                                     depths=list(size["depths"]), mass_ratios=list(size["masses"]))
    base = spec.base_scene
    if base.chain.grains != size["grains"]:
        base = base.with_(chain={"grains": size["grains"]})
    # Fit range inside the grid (a tiny chain's grid ends above the shipped 900).
    fit_max = min(spec.fit_depth_max, float(max(changes.get("depths", size["depths"]))))
    return replace(spec, base_scene=base, method="srkn4", dt="auto", fit_depth_max=fit_max, **changes)


def stability_limit(spec) -> float:
    """Stability-limit step of ``spec.method`` for the stiffest run of the spec (as ``make_plan`` sizes it).

    The lightest impurity at the deepest depth at the largest vᵢ: the highest frequency of any run.
    """
    from ..scene.schema import Impurity
    from ..forward import resolve_solver

    sc = spec.base_scene.with_(
        impulse={"velocity": spec.vi[-1]}, solver={"method": spec.method, "dt": "auto"},
        impurities=[Impurity(depth=spec.depths[-1], count=spec.count,
                             mass=min(spec.mass_ratios[0], 1.0) * spec.base_scene.chain.mass)])
    return resolve_solver(sc)[2]


def downstream_settings(size: dict) -> list[tuple[str, object]]:
    """``(name, spec)`` of every table setting compared, the reference (the "best") first."""
    from dataclasses import replace

    from ..calibrate import make_plan

    default = downstream_spec(size)
    dt0 = make_plan(default).dt
    ds = default.sample_interval
    lim = stability_limit(default)
    # The reference: 8× smaller than the automatic step, a divisor of the sample interval.
    dt_ref = ds / math.ceil(8.0 * ds / dt0 - 1e-9)
    out = [
        ("reference", replace(default, dt=dt_ref)),
        ("srkn4 auto", default),
        ("srkn4 0.5×limit", replace(default, dt=0.5 * lim)),
        ("srkn4 0.8×limit", replace(default, dt=0.8 * lim)),
    ]
    for method, div in COMPARABLE_COST_DIVISOR.items():
        out.append((f"{method} ≈ cost of auto", replace(default, method=method, dt=dt0 / div)))
    sparse_d, sparse_v = every_second(default.depths), every_second(default.vi)
    if sparse_d != default.depths:
        out.append(("depths every 2nd", downstream_spec(size, depths=sparse_d)))
    if sparse_v != default.vi:
        out.append(("vᵢ every 2nd", downstream_spec(size, vi=sparse_v)))
    return out


def downstream_cases(size: dict, log=None) -> list[dict]:
    """Fresh synthetic cases off the grids (fixed seed), each simulated once with a converged setting.

    Depths are integers in ``case_depths`` not on the depth grid, vᵢ strictly between two grid values
    (log-uniform in the middle half), masses drawn from ``case_masses``; noiseless. Every case is integrated
    by srkn4 at a quarter of its own automatic step, shortcuts on (they are exact).
    """
    from ..scene.schema import Impurity, paper_scene
    from ..forward import resolve_solver, simulate

    rng = np.random.default_rng(DOWNSTREAM_SEED)
    grid_d = set(size["depths"])
    log_vi = np.log(np.array(size["vi"], dtype=float))
    lo, hi = size["case_depths"]
    cases = []
    for _ in range(size["cases"]):
        while True:
            d = int(rng.integers(lo, hi + 1))
            if d not in grid_d:
                break
        k = int(rng.integers(0, log_vi.size - 1))
        vi = float(np.exp(log_vi[k] + rng.uniform(0.25, 0.75) * (log_vi[k + 1] - log_vi[k])))
        m = float(rng.choice(size["case_masses"]))
        sc = paper_scene(depth=None, velocity=vi, grains=size["grains"]).with_(
            impurities=[Impurity(depth=d, count=5, mass=m)])
        _, dt_auto, _ = resolve_solver(sc)
        res = simulate(sc.with_(solver={"method": "srkn4", "dt": dt_auto / 4.0}))
        cases.append({"depth": d, "vi": vi, "mass": m, "t": res.t, "v": res.v.copy(), "dt": res.dt})
    log_message(log, f"downstream: {len(cases)} synthetic cases (srkn4 at a quarter of the automatic step)")
    return cases


def depth_errors(table, cases: list[dict]) -> np.ndarray:
    """``estimate(...).depth - truth`` per case (grains); NaN where nothing was detected or no depth came out."""
    from ..inversion import estimate

    out = []
    for c in cases:
        est = estimate((c["t"], c["v"]), c["vi"], table=table)
        out.append(est.depth - c["depth"] if est.detected and est.depth is not None else math.nan)
    return np.array(out)


def _size(quick) -> tuple[str, dict]:
    if isinstance(quick, str):
        name = quick
    else:
        name = "quick" if quick else "full"
    return name, DOWNSTREAM_PROFILES[name]


def downstream_rows(quick=True, log=None) -> tuple[list[dict], str]:
    """Depth error of ``estimate`` with tables built by cheaper settings, against calibration seconds.

    For every setting of :func:`downstream_settings` a Hertz table of the paper's medium is calibrated into a
    temporary directory (serial backend, one job: the seconds are comparable; CPU seconds of this thread,
    best of ``repeats``), and ``estimate`` is run with it on the same fresh synthetic cases
    (:func:`downstream_cases`). The first setting, the reference, is the "best" every other is compared to.

    Parameters
    ----------
    quick : bool or {"tiny", "quick", "full"}
        ``True``/``False`` for the quick/full sizes (:data:`DOWNSTREAM_PROFILES`), or a profile name.
    log : callable, optional

    Returns
    -------
    rows : list of dict
        One per setting: the CSV columns plus ``case_errors`` (signed, per case) and ``case_depths``.
    note : str
        The result in one sentence (:func:`downstream_summary`).
    """
    import tempfile

    from ..calibrate import calibrate

    _, size = _size(quick)
    cases = downstream_cases(size, log)
    settings = downstream_settings(size)
    # Every method's kernel compiled before the first calibration is timed.
    warm_up()
    rows = []
    with tempfile.TemporaryDirectory(prefix="minefinder-bench-") as tmp:
        for i, (name, spec) in enumerate(settings):
            log_message(log, f"downstream: calibrating '{name}' ({spec.method}, dt = {spec.dt if spec.dt == 'auto' else f'{spec.dt:.4g}'}, "
                      f"{spec.n_runs} runs)")
            best_sec, table = math.inf, None
            for r in range(max(1, size["repeats"])):
                sec, tab = cpu_timed(calibrate, spec, os.path.join(tmp, f"table-{i}-{r}.npz"), backend="serial",
                                     n_jobs=1, progress=False)
                if sec < best_sec:
                    best_sec, table = sec, tab
            err = depth_errors(table, cases)
            V, D, M = spec.grid_shape
            rows.append(new_row(
                section="downstream", label=name, table_setting=name, method=spec.method, dt=table.dt,
                dt_fraction=table.dt / stability_limit(spec), grains=spec.base_scene.chain.grains,
                table_grid=f"{V} vᵢ × {D} depths × {M} mass{'es' if M > 1 else ''}", runs=spec.n_runs,
                echo_error=math.nan, arrival_error=math.nan, energy_error=math.nan,
                seconds=best_sec, calibration_seconds=best_sec,
                grain_steps=int(np.sum(table.grain_steps)), ns_per_grain_step=math.nan,
                case_errors=err, case_depths=np.array([c["depth"] for c in cases])))
    ref = rows[0]
    ref_est = ref["case_errors"]
    ref_ok = np.isfinite(ref_est)
    ref_abs = np.abs(ref_est)
    for r in rows:
        a = np.abs(r["case_errors"])
        missed = int(np.count_nonzero(~np.isfinite(a)))
        a_inf = np.where(np.isfinite(a), a, math.inf)
        r["depth_error_median"] = float(np.median(a_inf))
        r["depth_error_max"] = float(np.max(a_inf))
        # Worst excess over the best table's error on the same case: "within 0.1 grain of the best" (on the
        # cases the best table gives a depth for; a case it misses counts against nobody).
        r["depth_error_vs_best"] = float(np.max(a_inf[ref_ok] - ref_abs[ref_ok])) if ref_ok.any() else math.nan
        r["seconds_ratio"] = r["seconds"] / ref["seconds"]
        r["ratio_baseline"] = "reference table"
        r["good"] = int(missed == 0 and r["depth_error_vs_best"] <= DOWNSTREAM_TOLERANCE)
        shift = float(np.max(np.abs(r["case_errors"] - ref_est)[ref_ok])) if missed == 0 and ref_ok.any() \
            else math.inf
        r["note"] = (f"{len(cases)} cases, {missed} without a depth; max |depth - reference table's depth| "
                     f"{shift:.3g}; grain_steps: impurity runs only")
    return rows, downstream_summary(rows)["sentence"]


def _excess(x: float) -> str:
    """A worst excess over the best table's error, for prose (never worse than the best: say so)."""
    return f"{x:.2g} grain" if x > 0 else "0 grain (never worse than the best's)"


def downstream_summary(rows: list[dict], tolerance: float = DOWNSTREAM_TOLERANCE) -> dict:
    """The cheapest "good" setting: every case's depth error within ``tolerance`` grains of the best table's.

    ``rows`` are :func:`downstream_rows`'s, the reference (the best) first. Returns ``cheapest`` (its row),
    ``best`` (the reference row), ``speedup`` (reference seconds / cheapest's) and a one-line ``sentence``.
    """
    rows = [r for r in rows if r.get("section", "downstream") == "downstream"]
    if not rows:
        return {"cheapest": None, "best": None, "speedup": math.nan, "sentence": "no downstream rows"}
    best = rows[0]
    good = [r for r in rows if r["depth_error_vs_best"] <= tolerance and math.isfinite(r["depth_error_max"])]
    if not good:
        return {"cheapest": None, "best": best, "speedup": math.nan, "tolerance": tolerance, "good": [],
                "sentence": f"no setting keeps every case's depth error within {tolerance:g} grain of the best"}
    cheapest = min(good, key=lambda r: r["calibration_seconds"])
    speedup = best["calibration_seconds"] / cheapest["calibration_seconds"]
    auto = next((r for r in rows if r["table_setting"] == "srkn4 auto"), None)
    vs_auto = ""
    if auto is not None and cheapest is not auto:
        vs_auto = f"; {auto['calibration_seconds'] / cheapest['calibration_seconds']:.1f}× cheaper than srkn4 auto"
    sentence = (f"the cheapest good setting is {cheapest['table_setting']} ({cheapest['method']}, dt = "
                f"{cheapest['dt']:.3g}, {cheapest['table_grid']}): {speedup:.1f}× cheaper than the best "
                f"(the reference table: {cheapest['calibration_seconds']:.3g} s against "
                f"{best['calibration_seconds']:.3g} s{vs_auto}), depth error within "
                f"{_excess(cheapest['depth_error_vs_best'])} of it on every case (median "
                f"{cheapest['depth_error_median']:.3f}, max {cheapest['depth_error_max']:.3f} grains against "
                f"{best['depth_error_median']:.3f} and {best['depth_error_max']:.3f})")
    return {"cheapest": cheapest, "best": best, "speedup": speedup, "tolerance": tolerance,
            "good": [r["table_setting"] for r in good], "sentence": sentence}
