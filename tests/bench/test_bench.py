"""Smoke test of `minefinder bench accuracy-cost` and unit tests of its bookkeeping (no wall-clock assertions)."""

import csv
import json
import math

import pytest

from minefinder import bench
from minefinder.cli import run

REQUIRED = ("method", "dt", "echo_error", "arrival_error", "energy_error", "seconds", "grain_steps",
            "ns_per_grain_step")
DOWNSTREAM = ("table_setting", "depth_error_median", "depth_error_max", "depth_error_vs_best",
              "calibration_seconds", "runs")


@pytest.mark.slow   # 10 s idle; test_downstream_rows_tiny_grid keeps the bench in the default suite
def test_accuracy_cost_tiny_writes_results(tmp_path, capsys):
    out = tmp_path / "results"
    code = run(["bench", "accuracy-cost", "--tiny", "--out", str(out), "--json", "--quiet"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    for name in ("accuracy_cost.csv", "accuracy_cost.png", "README.md"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0
    assert (out / "accuracy_cost.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    with open(out / "accuracy_cost.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert set(REQUIRED) <= set(rows[0])
    sections = {r["section"] for r in rows}
    assert {"forward", "candidates", "shortcuts", "scaling", "drift", "kernel", "downstream"} <= sections
    down = [r for r in rows if r["section"] == "downstream"]
    assert set(DOWNSTREAM) <= set(rows[0])
    assert all(float(r["calibration_seconds"]) > 0 and int(r["runs"]) > 0 for r in down)
    # Every integrator appears in the forward sweep, each with a finite echo error somewhere.
    for m in bench.METHODS:
        errs = [float(r["echo_error"]) for r in rows if r["section"] == "forward" and r["method"] == m]
        assert errs and any(math.isfinite(e) for e in errs)
    # The shortcuts are exact: identical surface signal, and fewer grain-steps than the full chain.
    short = [r for r in rows if r["section"] == "shortcuts"]
    assert all(float(r["signal_diff"]) == 0.0 for r in short)
    both = next(r for r in short if r["shortcuts"] == "window+cone")
    assert float(both["grain_steps_ratio"]) < 1.0

    readme = (out / "README.md").read_text(encoding="utf-8")
    for heading in ("## Must show", "## Recommended default", "## Forward accuracy", "## Shortcuts",
                    "## Scaling", "## Energy drift", "## Kernel speed", "## Downstream", "Machine:"):
        assert heading in readme
    assert "the cheapest good setting is" in readme
    assert summary["recommendation"]["method"] in bench.METHODS
    names = [s["table_setting"] for s in summary["downstream"]["settings"]]
    assert summary["downstream"]["cheapest_good"] in names


def test_convergence_order_recovers_slope():
    rows = [{"dt": 0.1 / 2**j, "echo_error": 3.0 * (0.1 / 2**j) ** 4} for j in range(5)]
    fit = bench.convergence_order(rows, floor=1e-14)
    assert fit["order"] == pytest.approx(4.0, abs=1e-9)
    assert fit["asymptotic"]
    # Points below 10x the reference floor are left out: a flat tail does not drag the slope down.
    rows.append({"dt": 0.1 / 2**5, "echo_error": 1e-9})
    assert bench.convergence_order(rows, floor=1e-9)["order"] == pytest.approx(4.0, abs=1e-9)


def test_cost_at_error_interpolates_and_extrapolates():
    rows = [{"method": "verlet", "velocity": 0.05, "echo_error": 1e-2 / 4**j, "seconds": 1.0 * 2**j,
             "dt": 1e-3 / 2**j} for j in range(3)]
    mid = bench.cost_at_error(rows, "verlet", 0.05, 1e-2 / 8)   # half way (in log) between j = 1 and 2
    assert not mid["extrapolated"] and mid["seconds"] == pytest.approx(2.0 * math.sqrt(2.0))
    far = bench.cost_at_error(rows, "verlet", 0.05, 1e-2 / 4**4, order=2.0)
    assert far["extrapolated"] and far["seconds"] == pytest.approx(16.0)


def test_envelope_fraction_stops_at_first_miss():
    rows = [{"dt_fraction": f, "echo_error": e} for f, e in ((0.1, 1e-7), (0.2, 6e-6), (0.25, 1e-6))]
    # 0.25 alone would pass, but 0.2 fails: erratic errors must not be interpolated across.
    assert bench.envelope_fraction(rows, 5e-6) == (0.1, 1e-7)
    assert math.isnan(bench.envelope_fraction(rows, 1e-8)[0])


def test_mark_frontier():
    rows = [{"velocity": 1, "seconds": s, "echo_error": e} for s, e in ((1, 1e-2), (2, 1e-3), (3, 1e-2), (4, 1e-5))]
    bench.mark_frontier(rows)
    assert [r["frontier"] for r in rows] == [1, 1, 0, 1]


def test_downstream_rows_tiny_grid():
    """Smoke test: every setting builds a table and estimates every case; the reference is the best."""
    rows, note = bench.downstream_rows("tiny")
    names = [r["table_setting"] for r in rows]
    assert names[0] == "reference" and "srkn4 auto" in names
    assert {"depths every 2nd", "vᵢ every 2nd"} <= set(names)
    assert {r["method"] for r in rows} == {"srkn4", "verlet", "gear3"}
    n_cases = bench.DOWNSTREAM_PROFILES["tiny"]["cases"]
    for r in rows:
        assert r["section"] == "downstream"
        assert len(r["case_errors"]) == n_cases
        assert r["calibration_seconds"] == r["seconds"] > 0
        assert math.isnan(r["echo_error"]) and math.isnan(r["ns_per_grain_step"])
        assert r["depth_error_max"] >= r["depth_error_median"] >= 0
    ref = rows[0]
    assert ref["depth_error_vs_best"] == 0.0 and ref["good"] == 1
    # A table that is fine to a converged step: noiseless off-grid cases come back within a grain.
    assert ref["depth_error_max"] < 1.0
    # The sparse grids really are sparser (fewer runs), the solver variants are not.
    runs = {r["table_setting"]: r["runs"] for r in rows}
    assert runs["depths every 2nd"] < runs["reference"] and runs["vᵢ every 2nd"] < runs["reference"]
    assert runs["srkn4 0.8×limit"] == runs["reference"]
    assert "cheapest good setting" in note


def _down(name, seconds, errors, ref_errors):
    errors, ref_errors = [abs(e) for e in errors], [abs(e) for e in ref_errors]
    excess = max(e - r for e, r in zip(errors, ref_errors))
    return {"section": "downstream", "table_setting": name, "method": "srkn4", "dt": 0.01,
            "table_grid": "g", "calibration_seconds": seconds, "depth_error_median": sorted(errors)[1],
            "depth_error_max": max(errors), "depth_error_vs_best": excess}


def test_downstream_summary_picks_the_cheapest_good_setting():
    ref = [0.01, 0.02, 0.03]
    rows = [_down("reference", 10.0, ref, ref),
            _down("srkn4 auto", 2.0, [0.01, 0.05, 0.03], ref),
            _down("cheap but off", 0.5, [0.01, 0.2, 0.03], ref),      # one case 0.18 grain worse
            _down("cheaper and fine", 1.0, [0.05, 0.09, 0.1], ref),   # within 0.1 on every case
            _down("lost a case", 0.1, [0.01, math.inf, 0.03], ref)]
    ds = bench.downstream_summary(rows)
    assert ds["cheapest"]["table_setting"] == "cheaper and fine"
    assert ds["best"]["table_setting"] == "reference"
    assert ds["speedup"] == pytest.approx(10.0)
    assert set(ds["good"]) == {"reference", "srkn4 auto", "cheaper and fine"}
    assert "cheaper and fine" in ds["sentence"] and "10.0× cheaper" in ds["sentence"]


def test_every_second_keeps_the_range():
    assert bench.every_second((1, 2, 3, 4, 5)) == (1, 3, 5)
    assert bench.every_second((1, 2, 3, 4)) == (1, 3, 4)
