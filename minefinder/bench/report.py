"""The study's results on disk: the CSV of every row, the README's tables and prose, and the figure."""

from __future__ import annotations

import math

import numpy as np

from .downstream import DOWNSTREAM_SEED, DOWNSTREAM_TOLERANCE
from .frontier import NICE_FRACTIONS, RECOMMEND_MARGIN, TARGET_ECHO_ERROR
from .runs import COLUMNS, METHODS
from .study import PROFILES
from ..plotting import save_figure
from ..plotting.study import accuracy_cost_figure


def _fmt(v, digits=3) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        if v == 0:
            return "0"
        return f"{v:.{digits}g}"
    return str(v)


def _csv_field(value) -> str:
    """A CSV field that needs no quoting: commas become semicolons, quotes apostrophes, line breaks spaces, and a
    ``#`` (a comment to ``numpy.genfromtxt``) becomes ``no.``; numbers at full precision."""
    if isinstance(value, (float, np.floating)):
        return _fmt(value, 10)
    text = "" if value is None else str(value)
    for old, new in ((",", ";"), ('"', "'"), ("\r", " "), ("\n", " "), ("#", "no.")):
        text = text.replace(old, new)
    return text


def write_csv(rows: list[dict], path) -> None:
    """One row per configuration, columns :data:`COLUMNS` (full precision), written atomically.

    No field holds a comma, quote, line break or ``#``, so ``numpy.genfromtxt(path, names=True,
    delimiter=",")`` reads it as well as the :mod:`csv` module does.
    """
    import csv

    from ..base.atomic import atomic_path

    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore", quoting=csv.QUOTE_NONE,
                               escapechar=None)
            w.writeheader()
            for r in rows:
                w.writerow({c: _csv_field(r[c]) for c in COLUMNS})


def markdown_table(rows: list[dict], columns: list[tuple[str, str]]) -> str:
    """A markdown table of ``rows`` with ``(header, key)`` columns, numbers to 3 significant digits."""
    out = ["| " + " | ".join(h for h, _ in columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        out.append("| " + " | ".join(_fmt(r.get(k, "")) for _, k in columns) + " |")
    return "\n".join(out)


def write_figure(summary: dict, path) -> None:
    """The study's figure (:func:`minefinder.plotting.study.accuracy_cost_figure`), written atomically."""
    fig = accuracy_cost_figure(summary, methods=METHODS, target_echo_error=TARGET_ECHO_ERROR,
                               tolerance=DOWNSTREAM_TOLERANCE)
    save_figure(fig, path, dpi=110)


def write_readme(summary: dict, path, *, csv_name="accuracy_cost.csv", png_name="accuracy_cost.png") -> None:
    """The results' README: machine, must-show figures, recommendation and one table per section."""
    from ..base.atomic import atomic_write_text

    atomic_write_text(path, readme_text(summary, csv_name=csv_name, png_name=png_name))


def readme_text(summary: dict, *, csv_name="accuracy_cost.csv", png_name="accuracy_cost.png") -> str:
    """The results' README as markdown, from :func:`~minefinder.bench.study.run_accuracy_cost`'s summary."""
    rows = summary["rows"]
    info = summary["info"]
    mach = summary["machine"]
    ms = summary["must_show"]
    rec = summary["recommendation"]
    sec = lambda s: [r for r in rows if r["section"] == s]   # noqa: E731
    L = [f"# What accuracy costs — `minefinder bench accuracy-cost` ({summary['profile']})", ""]
    L += [f"Machine: {mach['cpu']}, {mach['usable_cores']} usable of {mach['logical_cores']} logical cores; "
          f"Python {mach['python']}, numpy {mach['numpy']}, numba {mach['numba']} ({mach['platform']}). "
          f"Whole run {summary['seconds']:.0f} s (JIT warm-up {summary['warm_up_seconds']:.1f} s, excluded from "
          f"every timing).", "",
          f"Files: [`{csv_name}`]({csv_name}) (every configuration, full precision), "
          f"[`{png_name}`]({png_name}) (the figures below).", "", f"![accuracy-cost]({png_name})", ""]

    L += ["## Must show", ""]
    v0 = ms["velocity"]
    s4, vv, g3 = ms["srkn4"], ms["verlet"], ms["gear3"]
    ext = lambda c: " (extrapolated with the measured order)" if c["extrapolated"] else " (interpolated)"  # noqa
    L.append(f"- **srkn4 vs Verlet at echo error {TARGET_ECHO_ERROR:g}·vᵢ** (N = {sec('forward')[0]['grains']}, "
             f"impurity at {sec('forward')[0]['depth']}, vᵢ = {v0:g}): srkn4 needs {s4['seconds']:.3g} s "
             f"(dt ≈ {s4['dt']:.3g}){ext(s4)}, velocity Verlet {vv['seconds']:.3g} s (dt ≈ {vv['dt']:.3g})"
             f"{ext(vv)}: **{ms['verlet_over_srkn4']:.1f}× less compute** "
             f"({'meets' if ms['verlet_over_srkn4'] >= 10 else 'MISSES'} the ≥ 10× bar). Gear needs "
             f"{g3['seconds']:.3g} s{ext(g3)}.")
    for d in ms["gear_drift"]:
        L.append(f"- **Gear's energy drift** at dt = {d['dt']:g} over {d['duration']:g} time units "
                 f"({d['note']}): {d['drift_per_step']:+.3g} of E₀ per step = {d['drift_per_time']:+.3g} per "
                 f"time unit; worst |ΔE|/E₀ {d['worst']:.3g}.")
    if "shortcuts" in ms:
        s = ms["shortcuts"]
        L.append(f"- **Shortcuts** (active window + light cone) on N = {s['grains']}, impurity at {s['depth']}: "
                 f"**{s['grain_steps_reduction']:.1f}× fewer grain-steps** "
                 f"({'meets' if s['grain_steps_reduction'] >= 5 else 'MISSES'} the ≥ 5× bar), "
                 f"{s['seconds_reduction']:.1f}× fewer seconds, surface signal max |Δv| = {s['signal_diff']:.3g} "
                 f"against the full chain.")
    ds = summary.get("downstream") or {}
    if ds.get("cheapest") is not None:
        c, b = ds["cheapest"], ds["best"]
        L.append(f"- **Downstream** (depth error of `estimate` on {len(c['case_errors'])} fresh synthetic cases with "
                 f"cheaper tables): the cheapest setting keeping every case's depth error within "
                 f"{ds['tolerance']:g} grain of the best table's is **{c['table_setting']}**, "
                 f"**{ds['speedup']:.1f}× cheaper** to calibrate than the best ({c['calibration_seconds']:.3g} s "
                 f"against {b['calibration_seconds']:.3g} s), its error "
                 + (f"at most **{c['depth_error_vs_best']:.2g} grain** above the best's on any case"
                    if c["depth_error_vs_best"] > 0 else "**never above the best's** on any case")
                 + f" (median {c['depth_error_median']:.3f}, max {c['depth_error_max']:.3f} grains against "
                 f"{b['depth_error_median']:.3f} and {b['depth_error_max']:.3f}).")
    else:
        L.append(f"- **Downstream** (depth error of `estimate` with cheaper tables): {summary['downstream_note']}.")
    L.append("")

    L += ["## Recommended default", ""]
    costs = "; ".join(f"{m}: " + ", ".join(f"{c['seconds']:.3g} s{'*' if c['extrapolated'] else ''}"
                                            for c in rec["cost_at_bound"][m].values()) for m in METHODS)
    vels = ", ".join(f"{v:g}" for v in sorted({r["velocity"] for r in sec("forward")}))
    L += [f"**`{rec['method']}` at dt = {rec['fraction']:g} × its stability limit** for impulses whose dynamic "
          f"force is at most {rec['strong_ratio']:g} × the top contact's static load (`F_imp/F₀`; no contact "
          f"opens), **{rec['strong_fraction']:g} ×** for stronger ones. Current default: "
          f"`{rec['current']['method']}` at {rec['current']['fraction']:g}, "
          f"{rec['current']['strong_fraction']:g} above F_imp/F₀ = {rec['current']['strong_ratio']:g} "
          "(`minefinder.simulate.AUTO_SAFETY`, `AUTO_SAFETY_OPENING`; "
          f"{rec['speedup_vs_current']:.2f}× as many steps as recommended in the first regime).", "",
          f"Rule (`minefinder.bench.recommend_default`): the method reaching an echo error of "
          f"{rec['bound']:g}·vᵢ (the target {TARGET_ECHO_ERROR:g}·vᵢ with a margin of {RECOMMEND_MARGIN:g}) in "
          f"the fewest seconds at vᵢ = {rec['judged_at']:g} (contacts closed); then, for every tested impulse "
          f"and depth, the largest candidate fraction at which its echo error (and that of every smaller "
          f"candidate) stays within the bound — {rec['bound']:g}·vᵢ for ordinary impulses, "
          f"{rec['strong_bound']:g}·vᵢ for strong ones, where the error is erratic in dt (it depends on where in "
          f"a step a contact re-closes) and a margin is not bought reliably by a smaller step; the smallest over "
          f"each regime, rounded down to one of {', '.join(f'{f:g}' for f in NICE_FRACTIONS)}.", "",
          f"- seconds to reach {rec['bound']:g}·vᵢ (vᵢ = {vels}; * extrapolated with the measured order) — "
          f"{costs}", ""]
    crow = []
    for c in rec["cases"]:
        d = {"velocity": c["velocity"], "depth": c["depth"], "ratio": c["impulse_load_ratio"],
             "regime": c["regime"], "bound": c["bound"], "fraction": c["fraction"], "worst": c["worst"]}
        for f, e in c["errors"].items():
            d[f"e{f:g}"] = e
        crow.append(d)
    fr_cols = sorted({f for c in rec["cases"] for f in c["errors"]})
    L += [f"Echo error / vᵢ of {rec['method']} at candidate fractions of its stability limit (each against its "
          "own converged reference; `largest ok` is the envelope fraction meeting the bound):", "",
          markdown_table(crow, [("vᵢ", "velocity"), ("depth", "depth"), ("F_imp/F₀", "ratio"),
                                ("regime", "regime")]
                         + [(f"{f:g}", f"e{f:g}") for f in fr_cols]
                         + [("bound", "bound"), ("largest ok", "fraction"), ("worst up to it", "worst")]), "",
          "Leading-peak amplitude errors (`peak_error`, relative) and arrival-time errors of these rows are in "
          "the CSV (section `candidates`); they are far smaller than the waveform error.", ""]

    fwd = sec("forward")
    L += ["## Forward accuracy", "",
          "Every integrator from just below its stability limit (ω_max·dt = 2 Verlet, 1.41 Gear, 5.03 srkn4; "
          "ω_max bounds the stiffest contact, impulse included) down by factors of 2. Reference: srkn4 at "
          f"dt = {PROFILES[summary['profile']]['ref_dt']:g}; its own error (against twice its step) is the floor "
          "below. `× auto` is seconds relative to the current default measured in the same run.", ""]
    orows = []
    for (m, vi), fit in info["orders"].items():
        orows.append({"method": m, "velocity": vi, "opened": info["contacts_open"][vi], "order": fit["order"],
                      "asym": "yes" if fit.get("asymptotic") else "no (2 smallest steps)",
                      "local": ", ".join(f"{x:.2f}" for x in fit["local"]),
                      "floor": info["reference_floor"][vi]})
    L += ["### Measured order of convergence (echo error)", "",
          markdown_table(orows, [("method", "method"), ("vᵢ", "velocity"), ("contacts opened", "opened"),
                                 ("fitted order", "order"), ("asymptotic fit", "asym"),
                                 ("local slopes, successive halvings", "local"), ("reference floor", "floor")]),
          "", "`contacts opened`: contacts whose overlap reached zero at some snapshot (every 0.004) of the "
          "record. Where they open, the Hertz force is only C¹ at zero overlap and the observed order of the "
          "high-order methods drops.", ""]
    cols = [("method", "method"), ("dt", "dt"), ("dt/limit", "dt_fraction"), ("echo error", "echo_error"),
            ("arrival error", "arrival_error"), ("energy error", "energy_error"), ("seconds", "seconds"),
            ("× auto", "seconds_ratio"), ("grain-steps", "grain_steps"), ("ns/grain-step", "ns_per_grain_step"),
            ("frontier", "frontier"), ("note", "note")]
    for vi in sorted({r["velocity"] for r in fwd}):
        L += [f"### vᵢ = {vi:g}", "", markdown_table([r for r in fwd if r["velocity"] == vi], cols), ""]

    L += ["## Shortcuts", "", "Default solver, shortcuts switched one by one; ratios against the full chain "
          "(`none`) measured in the same run; Δsignal is max |v − v_full| of the surface signal.", "",
          markdown_table(sec("shortcuts"), [("case", "label"), ("dt", "dt"), ("duration", "duration"),
                                            ("grain-steps", "grain_steps"), ("÷ full", "grain_steps_ratio"),
                                            ("seconds", "seconds"), ("÷ full (s)", "seconds_ratio"),
                                            ("Δsignal", "signal_diff"), ("note", "note")]), ""]
    L += downstream_readme(summary)
    L += ["## Scaling", "", "Default solver. The N series has the impurity fixed; the depth series uses the "
          "longest chain. Ratios against the first row of each series, same run. The step shrinks slowly with N "
          "(dt follows the stiffest contact of the whole chain, at the bottom), which is the residual N "
          "dependence with shortcuts on.", "",
          markdown_table(sec("scaling"), [("case", "label"), ("dt", "dt"), ("duration", "duration"),
                                          ("grain-steps", "grain_steps"), ("× first", "grain_steps_ratio"),
                                          ("seconds", "seconds"), ("× first (s)", "seconds_ratio"),
                                          ("echo error", "echo_error"), ("note", "note")]), ""]
    L += ["## Energy drift over a long run", "", "Drift: least-squares slope of (E(t) − E₀)/E₀; per step = "
          "per time unit × dt.", "",
          markdown_table(sec("drift"), [("method", "method"), ("dt", "dt"), ("duration", "duration"),
                                        ("worst |ΔE|/E₀", "energy_error"), ("drift / step", "drift_per_step"),
                                        ("drift / time", "drift_per_time"), ("seconds", "seconds"),
                                        ("note", "note")]), ""]
    L += ["## Kernel speed", "", "Full chain, shortcuts off; `× floor` is ns per grain force evaluation over "
          "the ns per element of an exact-sqrt loop over as many doubles, measured in the same run.", "",
          markdown_table(sec("kernel"), [("kernel", "label"), ("grains", "grains"), ("dt", "dt"),
                                         ("ns / force evaluation", "ns_per_force_eval"),
                                         ("ns / grain-step", "ns_per_grain_step"), ("× floor", "seconds_ratio"),
                                         ("note", "note")]), ""]
    L += ["## Definitions", ""] + [
        "- **echo**: surface signal minus the pristine chain's, same method, step, duration and shortcuts.",
        "- **echo error**: max of |echo − echo_ref| / vᵢ over the record up to just before the wall's echo "
        "(the window `first_echo` searches; the whole record for the impurity at 500). After the wall's echo "
        "the top contacts re-open and the signal depends erratically on the step; the whole-record figure is "
        "the CSV's `record_echo_error`.",
        "- **peak error** (CSV): relative error of the echo's leading-peak velocity.",
        "- **arrival error**: |t_peak − t_peak,ref| of the echo's leading peak (`minefinder.echo.first_echo`, "
        "sub-sample); the onset error (CSV) is quantised to the 0.002 sample interval.",
        "- **energy error**: max over snapshots (every 0.5) of |E(t) − E(0)| / (½ m₁ vᵢ²), full chain.",
        "- **seconds**: CPU seconds of the thread running the signal's `simulate` call (setup included), best "
        "of repeats after a warm-up; CPU time, not wall time, because the machine is shared. An echo costs about "
        "twice that (its pristine twin).",
        "- **grain-steps**: grains integrated summed over steps (one srkn4 grain-step = 6 force evaluations).", ""]
    return "\n".join(L)


def downstream_readme(summary: dict) -> list[str]:
    """The README's downstream section: a table of the settings and the cheapest-good sentence."""
    rows = [r for r in summary["rows"] if r["section"] == "downstream"]
    if not rows:
        return ["## Downstream: depth error with cheaper tables", "", summary["downstream_note"] + ".", ""]
    ds = summary["downstream"]
    ref = rows[0]
    n_cases = len(ref["case_errors"])
    depths = ref["case_depths"]
    L = ["## Downstream: depth error with cheaper tables", "",
         f"Hertz tables of the paper's medium (N = {ref['grains']}; the shipped spec `calibration/paper-n2.5.toml` "
         f"on {ref['table_grid']}) calibrated with each setting into a temporary directory (serial backend, one "
         "job; `seconds` = CPU seconds of the whole `calibrate` call, best of repeats), then `estimate` on the "
         f"same {n_cases} fresh synthetic cases (seed {DOWNSTREAM_SEED}; depths {int(depths.min())}–"
         f"{int(depths.max())} off the depth grid, vᵢ between grid values, light impurities of 5 grains, "
         "noiseless), each simulated once by srkn4 at a quarter of its automatic step. Depth error: "
         "|estimate − truth| in grains; `vs best`: the worst excess over the reference (best) table's error on the "
         f"same case; `good`: within {DOWNSTREAM_TOLERANCE:g} grain on every case. `÷ best (s)`: seconds over the "
         "reference table's, same run. `dt/limit`: the step over the method's stability limit for the table's "
         "stiffest run (lightest impurity, deepest depth, largest vᵢ).", "",
         markdown_table(rows, [("setting", "table_setting"), ("method", "method"), ("dt", "dt"),
                               ("dt/limit", "dt_fraction"), ("grid", "table_grid"), ("runs", "runs"),
                               ("seconds", "calibration_seconds"), ("÷ best (s)", "seconds_ratio"),
                               ("median error", "depth_error_median"), ("max error", "depth_error_max"),
                               ("vs best", "depth_error_vs_best"), ("good", "good")]), ""]
    L += [f"**Result**: {ds['sentence']}.", ""]
    return L


def result_paths(out_dir) -> dict:
    """The files the study writes into ``out_dir``: ``csv``, ``png`` and ``readme`` → path."""
    from pathlib import Path

    out = Path(out_dir)
    return {"csv": out / "accuracy_cost.csv", "png": out / "accuracy_cost.png", "readme": out / "README.md"}


def check_results(out_dir) -> dict:
    """Refuse, before any work, results that cannot be written into ``out_dir`` (a file in its place, a link
    or a directory where a result goes, an output that is an input); return :func:`result_paths`.

    Raises
    ------
    OutputError
        With ``parameter="out"``.
    """
    from ..base.atomic import check_output_folder

    paths = result_paths(out_dir)
    check_output_folder(out_dir, [p.name for p in paths.values()], parameter="out")
    return paths


def write_results(summary: dict, out_dir) -> dict:
    """Write ``accuracy_cost.csv``, ``accuracy_cost.png`` and ``README.md`` into ``out_dir``; return the paths.

    Every output is checked before the first is written, and the three are renamed into place together: a
    refused or failed one leaves none behind.
    """
    from pathlib import Path

    from ..base.atomic import atomic_paths

    paths = check_results(out_dir)
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    with atomic_paths(paths["csv"], paths["png"], paths["readme"]) as (csv_tmp, png_tmp, readme_tmp):
        write_csv(summary["rows"], csv_tmp)
        write_figure(summary, png_tmp)
        write_readme(summary, readme_tmp)
    return paths
