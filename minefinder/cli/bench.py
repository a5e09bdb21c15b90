"""``minefinder bench``: measurements of what accuracy costs.

The work lives in :mod:`minefinder.bench`; this module only parses options, reports progress on stderr and
prints the summary (``--json`` on stdout).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._output import emit_json, err

bench_app = typer.Typer(help="Benchmarks: what accuracy costs in compute time.", no_args_is_help=True,
                        add_completion=False, rich_markup_mode=None)


@bench_app.command("accuracy-cost")
def accuracy_cost(
    out: Annotated[Path, typer.Option("--out", "-o", help="Directory for accuracy_cost.csv/.png and README.md.",
                                      file_okay=False)],
    quick: Annotated[bool, typer.Option("--quick", help="Smaller run (under 2 minutes on 2 cores).")] = False,
    tiny: Annotated[bool, typer.Option("--tiny", hidden=True, help="Smoke-test size (seconds).")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON summary on stdout.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress messages.")] = False,
):
    """Measure the accuracy-cost frontier: integrators, time steps, shortcuts, scaling, cheaper tables.

    Writes OUT/accuracy_cost.csv (one row per configuration), OUT/accuracy_cost.png and OUT/README.md (tables,
    the machine, the recommended default). The full run takes several minutes; --quick about one.
    """
    from .. import bench
    from ..base.atomic import terminate_as_interrupt

    profile = "tiny" if tiny else "quick" if quick else "full"
    log = None if quiet else (lambda m: err(f"bench: {m}"))
    # every output before the study (minutes of work): an existing folder's files, else the folder to be made
    bench.check_results(out)
    with terminate_as_interrupt():
        summary = bench.run_accuracy_cost(profile, log=log)
        paths = bench.write_results(summary, out)                 # all three or none
    ms = summary["must_show"]
    rec = summary["recommendation"]
    short = ms.get("shortcuts", {})
    result = {
        "profile": profile,
        "seconds": summary["seconds"],
        "files": {k: str(v) for k, v in paths.items()},
        "machine": summary["machine"],
        "srkn4_seconds_at_target": ms["srkn4"]["seconds"],
        "verlet_seconds_at_target": ms["verlet"]["seconds"],
        "verlet_over_srkn4": ms["verlet_over_srkn4"],
        "gear_drift": ms["gear_drift"],
        "shortcuts": short,
        "recommendation": {"method": rec["method"], "fraction": rec["fraction"],
                           "strong_fraction": rec["strong_fraction"], "strong_ratio": rec["strong_ratio"]},
        "orders": {f"{m} v={v:g}": fit["order"] for (m, v), fit in summary["info"]["orders"].items()},
        "downstream": _downstream(summary),
    }
    if as_json:
        emit_json(result)
    else:
        err(f"wrote {paths['csv']}, {paths['png']}, {paths['readme']} ({summary['seconds']:.0f} s)")
        err(f"srkn4 reaches echo error {bench.TARGET_ECHO_ERROR:g} with {ms['verlet_over_srkn4']:.1f}x less "
            f"compute than velocity Verlet")
        if short:
            err(f"shortcuts: {short['grain_steps_reduction']:.1f}x fewer grain-steps on N = {short['grains']} "
                f"(impurity at {short['depth']}), max |signal difference| {short['signal_diff']:.3g}")
        for d in ms["gear_drift"]:
            err(f"Gear energy drift at dt = {d['dt']:g}: {d['drift_per_step']:+.3g} per step "
                f"({d['drift_per_time']:+.3g} per time unit)")
        err(f"recommended default: {rec['method']} at dt = {rec['fraction']:g} x stability limit "
            f"({rec['strong_fraction']:g} x when the impulse's force exceeds {rec['strong_ratio']:g} x the top load)")
        err(f"downstream: {summary['downstream_note']}")


def _downstream(summary: dict) -> dict:
    """The downstream section for the JSON summary: every table setting and the cheapest good one."""
    ds = summary.get("downstream") or {}
    keys = ("table_setting", "method", "dt", "dt_fraction", "table_grid", "runs", "calibration_seconds",
            "seconds_ratio", "depth_error_median", "depth_error_max", "depth_error_vs_best", "good")
    settings = [{k: r[k] for k in keys} for r in summary["rows"] if r["section"] == "downstream"]
    cheapest = ds.get("cheapest")
    return {"note": summary["downstream_note"], "tolerance": ds.get("tolerance"), "settings": settings,
            "cheapest_good": cheapest["table_setting"] if cheapest else None,
            "speedup_vs_best": ds.get("speedup")}

