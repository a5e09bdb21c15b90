"""``minefinder estimate``'s text output, messages, --trigger and --scale, and its progress callback."""

import io
import json
import sys
import time

import numpy as np
import pytest

from minefinder.cli import run
from minefinder.forward import simulate
from minefinder.inversion import estimate_record
from minefinder.inversion.result import ESTIMATE_STAGES
from minefinder.scene import paper_scene


@pytest.fixture(scope="module")
def record():
    """Four time units of the paper's chain with its five light grains at 60 (no bottom echo in it)."""
    res = simulate(paper_scene(depth=60, velocity=0.1).with_(sensor={"duration": 4.0}))
    return res.t, res.v


@pytest.fixture(scope="module")
def fitted(record):
    """The estimate in the fitted medium (the command's default), with the stages its progress was told."""
    stages = []
    result = estimate_record(record, 0.1, medium_model="fit", progress=lambda k, name: stages.append((k, name)))
    return result, stages


def _csv(path, t, v):
    np.savetxt(path, np.c_[t, v], delimiter=",", header="t,v", comments="")
    return path


def test_progress_is_told_each_stage_in_order(fitted):
    _, stages = fitted
    indices = [k for k, _ in stages]
    assert indices[:2] == [0, 1] and indices == sorted(set(indices))
    assert all(name == ESTIMATE_STAGES[k] for k, name in stages)


def test_text_output_is_the_json_in_words(fitted, record, tmp_path, capsys):
    result, _ = fitted
    rec = result.record
    assert rec["notes"], "the record was chosen to carry a note"
    assert run(["estimate", str(_csv(tmp_path / "r.csv", *record)), "--vi", "0.1"]) == 0
    out = capsys.readouterr().out
    for note in rec["notes"]:           # the notes were only in --json
        assert f"note: {note}" in out.splitlines()
    # the record's own units, as in --json (the fitted medium's time factor is not exactly 1)
    assert f"arrival {rec['arrival_time']:.4f}" in out
    assert "estimating" not in out
    assert result.summary() == out.rstrip("\n")


def _si_scene(tmp_path):
    scene = paper_scene(depth=None, velocity=0.1).converted("si")
    path = tmp_path / "medium_si.toml"
    path.write_text(scene.to_toml())
    program = paper_scene(depth=None).scales()
    si = scene.scales()
    return path, si.time / program.time, si.velocity / program.velocity


def test_si_text_output_quotes_the_json_in_seconds(tmp_path, capsys):
    # the features of an echo from 200 grains (program units: t = 6.682, v = -0.005926 for vi = 0.1), in SI
    path, tf, vf = _si_scene(tmp_path)
    args = ["estimate", "--vr", f"{-0.005926 * vf!r}", "--tr", f"{6.682 * tf!r}", "--vi", f"{0.1 * vf!r}",
            "--units", "si", "--scene", str(path)]
    assert run(args + ["--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert run(args) == 0
    out = capsys.readouterr().out
    assert f"arrival {rec['arrival_time']:.6g} ± {rec['arrival_time_sigma']:.2g} s" in out, out
    assert "m/s" in out and "arrival 6.68" not in out


def test_no_arguments_say_what_is_missing(capsys):
    assert run(["estimate"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "SIGNAL" in err[0] and "--vr" in err[0] and "--tr" in err[0], err


def test_an_inverted_scale_is_named(record, tmp_path, capsys):
    # a sensor read the right way round, given a negative scale: the impulse points up
    path = _csv(tmp_path / "r.csv", record[0][:500], record[1][:500] / 0.1)
    assert run(["estimate", str(path), "--scale", "-0.1", "--vi", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("error: ") and "inverted" in err[-1] and "--scale 0.1" in err[-1], err


def test_trigger_takes_a_time_in_the_records_unit(record, tmp_path, capsys):
    # 1000 samples (2 time units) of an offset before the impulse; "2.0" was refused as "not a number"
    t, v = record[0][:500], record[1][:500]
    dt = float(t[1] - t[0])
    before = np.full(1000, 0.003)
    path = _csv(tmp_path / "pre.csv", np.arange(1500) * dt, np.concatenate([before, v + 0.003]))
    assert run(["estimate", str(path), "--trigger", f"{1000 * dt:g}", "--vi", "0.1", "--json"]) == 0
    captured = capsys.readouterr()
    assert "sample 1000" in captured.err and "given trigger time" in captured.err, captured.err
    assert json.loads(captured.out)["units"] == "program"


def test_trigger_must_be_auto_or_a_time(record, tmp_path, capsys):
    path = _csv(tmp_path / "r.csv", record[0][:100], record[1][:100])
    assert run(["estimate", str(path), "--trigger", "soon"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--trigger" in err[0] and "auto" in err[0], err


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_spinner_names_the_stage_on_a_terminals_stderr_only(monkeypatch, capsys):
    from minefinder.cli.progress import stage_spinner

    fake = _Terminal()
    monkeypatch.setattr(sys, "stderr", fake)
    with stage_spinner(show_after=0.0) as update:
        update(1, "object search")
        time.sleep(0.5)
    assert "object search" in fake.getvalue()
    assert capsys.readouterr().out == ""
    with stage_spinner(show_after=30.0) as update:      # a quick estimate shows nothing
        update(0, "medium fit")
    assert "medium fit" not in fake.getvalue()


def test_text_output_marks_each_warning_as_a_warning_or_a_note(record, tmp_path, capsys):
    """Every item of --json's warnings is printed, as "warning [code]: …" or "note [code]: …"."""
    path = _csv(tmp_path / "r.csv", *record)
    args = ["estimate", str(path), "--vi", "0.12", "--medium", "table"]      # vi 20 % off: replaced
    assert run(args + ["--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert run(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert {w["severity"] for w in rec["warnings"]} == {"warning", "note"}
    assert "vi_replaced" in rec["warning_codes"]
    for w in rec["warnings"]:
        assert f"{w['severity']} [{w['code']}]: {w['message']}" in lines
