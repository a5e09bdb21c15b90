"""minefinder.survey: a line of probes estimated once each, resumable, the same on every backend."""

import importlib.util
import json

import numpy as np
import pytest

from minefinder.base.errors import EstimateError, OutputError, SignalError
from minefinder import survey
from minefinder.survey.inputs import plan_records

from .conftest import LINE, OPTIONS


def _estimates(result):
    return {r["record"]: r["estimate"] for r in result.records}


def _check_line(result, indices):
    """Rows, objects and the map of a line survey of the probes ``indices`` of LINE."""
    by_record = {}
    for row in result.rows:
        by_record.setdefault(row["record"], []).append(row)
    assert len(by_record) == len(indices)
    for i in indices:
        rows = by_record[f"probe{i:02d}.csv"]
        truth = LINE[i]
        if truth is None:
            assert [r["status"] for r in rows] == ["none"]
        else:
            assert [r["status"] for r in rows] == ["detected"]
            assert rows[0]["depth_low"] <= truth <= rows[0]["depth_high"]
            assert rows[0]["reflector"] == "light"
        assert abs(rows[0]["bottom"] - 700) < 1.0
    depths = sorted({LINE[i] for i in indices} - {None})
    assert [round(o["depth"]) for o in sorted(result.objects, key=lambda o: o["depth"])] == depths
    for o in result.objects:
        under = [i for i in indices if LINE[i] == round(o["depth"])]
        assert o["probes"] == len(under) and o["x_min"] == 0.5 * min(under) and o["x_max"] == 0.5 * max(under)
    assert result.layout.kind == "line"
    assert (result.folder / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    csv_lines = (result.folder / "objects.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + len(depths)
    jsonl = [json.loads(x) for x in (result.folder / "results.jsonl").read_text().splitlines()]
    assert [j["record"] for j in jsonl] == [f"probe{i:02d}.csv" for i in indices]


@pytest.mark.parametrize("backends", [(), pytest.param(("loky", "dask"), marks=pytest.mark.slow)],
                         ids=["serial", "loky+dask"])
def test_line_survey_resumes_after_ctrl_c_and_is_the_same_on_every_backend(line3, tmp_path, backends):
    paths, positions = line3
    out = tmp_path / "serial"
    calls = []

    def interrupt_after_one(done, total, fresh):
        calls.append(fresh)
        if fresh == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        survey.run(paths, positions, out, estimate_options=OPTIONS, progress=interrupt_after_one)
    kept = (out / "results.csv").read_text().splitlines()
    assert len(kept) == 2 and kept[1].startswith("probe04.csv")     # the finished record is in the summary
    assert len([p for p in (out / "records").glob("*.json") if not p.name.startswith(".")]) == 1
    serial = survey.run(paths, positions, out, estimate_options=OPTIONS)
    assert serial.fresh == 2 and serial.missing == 0             # only the unfinished records ran
    _check_line(serial, (4, 5, 6))
    # a changed option changes the key (so the result to run) of only the records it changes
    before = [r.key for r in plan_records(paths, survey.read_positions(positions), OPTIONS)]
    after = [r.key for r in plan_records(paths, survey.read_positions(positions), OPTIONS,
                                         {"probe06.csv": {"noise": 1e-5}})]
    assert before == [r["key"] for r in serial.records]
    assert after[:2] == before[:2] and after[2] != before[2]
    for backend in backends:    # a worker pool costs seconds to start: the backends' leg runs under -m slow
        other = survey.run(paths, positions, tmp_path / backend, estimate_options=OPTIONS, backend=backend, n_jobs=2)
        assert _estimates(other) == _estimates(serial), backend
        assert other.objects == serial.objects


def test_columns_without_pandas_and_dataframe_with_it(line3, tmp_path):
    paths, positions = line3
    bad = tmp_path / "garbage.csv"
    bad.write_text("not,a\nsignal,at all\n")
    res = survey.run([bad], {"garbage": (0.0, 0.0)}, tmp_path / "out", estimate_options=OPTIONS, draw_map=False)
    cols = res.columns()
    assert list(cols["status"]) == ["failed"] and np.isnan(cols["depth"][0])
    if importlib.util.find_spec("pandas") is None:
        with pytest.raises(ImportError, match="pandas"):
            res.to_dataframe()
    else:
        assert list(res.to_dataframe()["status"]) == ["failed"]


def test_unreadable_records_become_rows_and_never_stop_the_survey(tmp_path):
    bad = tmp_path / "garbage.csv"
    bad.write_text("not,a\nsignal,at all\n")
    missing = tmp_path / "gone.csv"
    res = survey.run([bad, missing], {"garbage.csv": (0, 0), "gone.csv": (1, 0)}, tmp_path / "out",
                     estimate_options=OPTIONS)
    assert [r["status"] for r in res.rows] == ["failed", "failed"]
    assert all(r["severity"] == "error" and r["error"].startswith("SignalError") for r in res.rows)
    text = (tmp_path / "out" / "results.csv").read_text()
    assert "garbage.csv" in text and "gone.csv" in text
    assert (tmp_path / "out" / "objects.csv").read_text().count("\n") == 1


def test_bad_inputs_are_refused_before_any_work(line3, tmp_path):
    paths, positions = line3
    with pytest.raises(EstimateError, match="no position for record") as exc:
        survey.run(paths, {"probe04.csv": (0, 0)}, tmp_path / "a", estimate_options=OPTIONS)
    assert exc.value.parameter == "positions"
    with pytest.raises(SignalError, match="given twice"):
        survey.run([paths[0], paths[0]], positions, tmp_path / "b", estimate_options=OPTIONS)
    copy = tmp_path / "copy.csv"
    copy.write_bytes(paths[0].read_bytes())
    with pytest.raises(SignalError, match="same bytes"):
        survey.run([paths[0], copy], {**survey.read_positions(positions), "copy.csv": (9, 0)}, tmp_path / "c",
                   estimate_options=OPTIONS)
    with pytest.raises(EstimateError, match="unknown option") as exc:
        survey.run(paths, positions, tmp_path / "d", estimate_options={"depth": 3})
    dup = tmp_path / "dup.csv"
    dup.write_text("record,x\nprobe04.csv,0\nprobe04.csv,1\n")
    with pytest.raises(EstimateError, match="twice"):
        survey.run(paths, dup, tmp_path / "e", estimate_options=OPTIONS)
    assert not any((tmp_path / n).exists() for n in "abcde")
    # a folder holding another survey's results (its manifest says whose)
    bad = tmp_path / "garbage.csv"
    bad.write_text("x\n")
    survey.run([bad], {"garbage.csv": (0, 0)}, tmp_path / "mine", estimate_options=OPTIONS, draw_map=False)
    before = sorted(p.name for p in (tmp_path / "mine").iterdir())
    with pytest.raises(OutputError, match="another survey") as exc:
        survey.run([bad], {"garbage.csv": (5, 0)}, tmp_path / "mine", estimate_options=OPTIONS)
    assert exc.value.parameter == "out"
    assert sorted(p.name for p in (tmp_path / "mine").iterdir()) == before
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="not a survey"):
        survey.run([bad], {"garbage.csv": (0, 0)}, other, estimate_options=OPTIONS)
    assert [p.name for p in other.iterdir()] == ["notes.txt"]      # left as it was found


def test_a_record_changed_since_it_was_planned_is_reported_not_estimated(tmp_path):
    from minefinder.survey.task import estimate_probe

    p = tmp_path / "r.csv"
    p.write_text("t,v\n0,-0.05\n0.002,-0.04\n")
    result = estimate_probe(str(p), "0" * 64, OPTIONS)
    assert result["estimate"] is None and result["error"]["type"] == "SignalError"
    assert "changed" in result["error"]["message"]


def test_manifest_options_override_the_global_ones(tmp_path):
    m = tmp_path / "manifest.csv"
    m.write_text("# per-record options\nrecord,noise,medium\na.csv,1e-4,\nb.csv,,fit\n")
    assert survey.read_manifest(m) == {"a.csv": {"noise": 1e-4}, "b.csv": {"medium": "fit"}}
    m.write_text("record,noise\na.csv,loud\n")
    with pytest.raises(EstimateError, match="not a number"):
        survey.read_manifest(m)


def test_workers_times_threads_is_the_cores(monkeypatch):
    """Each estimate runs as many simulations at once as its share of the cores: two workers on two cores run
    one each instead of competing with a second simulation each."""
    from minefinder.calibrate import sweep
    from minefinder.survey.run import worker_threads

    for cores, expected in ((2, {("serial", 1): 2, ("loky", 1): 2, ("loky", 2): 1, ("loky", -1): 1,
                                 ("loky", 8): 1, ("threads", 2): 1, ("dask", 2): 1}),
                            (4, {("serial", 1): 4, ("loky", 2): 2, ("loky", 3): 1, ("loky", -1): 1})):
        monkeypatch.setattr(sweep, "usable_cores", lambda: cores)
        for (backend, n_jobs), threads in expected.items():
            assert worker_threads(backend, n_jobs, None, None) == threads, (cores, backend, n_jobs)
    assert worker_threads("dask", 2, "tcp://elsewhere:8786", None) is None      # another machine's cores
    assert worker_threads("loky", 2, None, 3) == 3
    for bad in (0, -2, 1.5, True):
        with pytest.raises(EstimateError, match="threads_per_worker") as exc:
            worker_threads("loky", 2, None, bad)
        assert exc.value.parameter == "threads_per_worker"


def test_summary_rewrites_stay_a_small_part_of_the_survey(tmp_path, monkeypatch):
    """The summary files grow with the survey: they are rewritten at most once per SUMMARY_SPACING times their
    last rewrite took, however short SUMMARY_SECONDS is."""
    import sys
    import time

    module = sys.modules["minefinder.survey.run"]
    writes = []
    original = module.write_results

    def slow_write(result):
        writes.append(len(result.records))
        time.sleep(0.05)                 # a large survey's summary
        original(result)

    monkeypatch.setattr(module, "write_results", slow_write)
    monkeypatch.setattr(module, "SUMMARY_SECONDS", 0.0)
    paths = []
    for i in range(6):                   # records that fail at once in the task (distinct bytes each)
        p = tmp_path / f"bad{i}.csv"
        p.write_text(f"not,a\nsignal,{i}\n")
        paths.append(p)
    res = survey.run(paths, {p.name: (float(i), 0.0) for i, p in enumerate(paths)}, tmp_path / "out",
                     estimate_options=OPTIONS, draw_map=False)
    assert [r["status"] for r in res.rows] == ["failed"] * 6
    assert writes == [0, 6]              # at the start and at the end: none of 2.5 s due in between
