"""Every example runs end to end in its --quick mode (into a temporary directory) and writes what it promises.

The heaviest (custom_medium, lab_record, detection_roc) and the SI steel example run under ``-m slow``."""

import contextlib
import importlib.util
import io
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
#: Committed outputs that a quick run must never touch.
COMMITTED = ("docs", "benchmarks/results")
PNG = b"\x89PNG\r\n\x1a\n"


def run_example(name, *args, cwd):
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), "--quick", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{name} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def run_example_main(name, *args, cwd, monkeypatch):
    """Run ``main(["--quick", *args])`` of an example in this process, in ``cwd``; return what it printed.

    The session's imports and compiled kernels are shared, so a run costs its own work only (a subprocess pays
    seconds of imports first); an example that fails raises, which fails the test."""
    spec = importlib.util.spec_from_file_location(f"example_{Path(name).stem}", EXAMPLES / name)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.chdir(cwd)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        spec.loader.exec_module(module)
        module.main(["--quick", *map(str, args)])
    return out.getvalue()


def is_png(path):
    return path.is_file() and path.read_bytes()[:8] == PNG


@pytest.fixture(scope="module")
def shipped():
    from minefinder.tables import available_default_tables

    have = available_default_tables()
    if 2.5 not in have:
        pytest.skip("no shipped Hertz table")
    return have


def committed_state():
    """``git status`` of the committed outputs and their files' modification times (read-only)."""
    status = None
    if shutil.which("git") and (REPO / ".git").exists():
        status = subprocess.run(["git", "status", "--porcelain", "--", *COMMITTED], cwd=REPO, capture_output=True,
                                text=True, check=True).stdout
    stamps = {p: p.stat().st_mtime_ns for d in COMMITTED for p in (REPO / d).rglob("*") if p.is_file()}
    return status, stamps


def test_paper_figures(tmp_path, shipped, monkeypatch):
    before = committed_state()
    # no --out: a quick run picks a temporary folder
    stdout = run_example_main("paper_figures.py", cwd=tmp_path, monkeypatch=monkeypatch)
    assert committed_state() == before                          # docs/figures untouched
    out = Path(re.search(r"wrote (.+)README\.md", stdout).group(1).strip())
    assert REPO not in out.parents
    names = ["fig1a", "fig1b", "fig2", "fig3a", "fig3b", "fig4", "fig5", "table-n2.5"]
    for name in names:
        png = out / f"{name}.png"
        assert is_png(png), name
        assert png.stat().st_size < 200_000, name
    readme = (out / "README.md").read_text(encoding="utf-8")
    for value in ("0.250", "0.167", "0.417", "0.378"):      # the paper's values beside ours
        assert value in readme
    for name in names:
        assert f"]({name}.png)" in readme
    assert "done in" in stdout


# Every trial is two estimates per depth and SNR: the default run draws 4 noisy records per case, `slow` 12.
# both under -m slow: each trial is an estimate, and the clean records end at the bottom's echo, whose onset
# the whole-record search fits (and tries as an interface) for minutes in all
@pytest.mark.parametrize("trials", [pytest.param(4, marks=pytest.mark.slow), pytest.param(12, marks=pytest.mark.slow)])
def test_detection_roc(tmp_path, shipped, trials, monkeypatch):
    before = committed_state()
    stdout = run_example_main("detection_roc.py", "--trials", trials, cwd=tmp_path, monkeypatch=monkeypatch)
    assert committed_state() == before                          # docs/figures/detection_roc.png untouched
    out = Path(re.search(r"wrote (.+\.png) in", stdout).group(1))
    assert is_png(out) and REPO not in out.parents
    assert "AUC" in stdout and "empty records above the threshold" in stdout


def test_bench_effects_figure(tmp_path, monkeypatch):
    """The kick/striker, ideal/low-pass figure: a quick run without --out writes into a new temporary folder
    (here redirected under tmp_path), never over the committed picture, and measures what the README states."""
    import tempfile

    committed = REPO / "docs" / "figures" / "bench_effects.png"
    assert is_png(committed) and committed.stat().st_size < 200_000
    before = committed_state()

    def mkdtemp(prefix=""):
        folder = tmp_path / f"{prefix}quick"
        folder.mkdir()
        return str(folder)

    monkeypatch.setattr(tempfile, "mkdtemp", mkdtemp)
    stdout = run_example_main("bench_effects_figure.py", cwd=tmp_path, monkeypatch=monkeypatch)
    assert committed_state() == before                          # docs/figures/bench_effects.png untouched
    out = Path(re.search(r"wrote (.+\.png) in", stdout).group(1))
    assert is_png(out) and tmp_path in out.parents and out.stat().st_size < 200_000
    # the low-pass takes a fifth to a third off the echo's leading peak, and delays it
    attenuation = int(re.search(r"leading echo peak attenuated by (\d+) % and \+([0-9.]+)", stdout).group(1))
    assert 20 <= attenuation <= 30
    # each striker's echo starts before the kick's; a heavy striker's second dip is as deep as its first
    onsets = [float(x) for x in re.findall(r"striker, mass \d, speed [0-9.]+: onset ([-+][0-9.]+)", stdout)]
    assert len(onsets) == 2 and all(x < 0 for x in onsets)
    ratios = [float(x) for x in re.findall(r"second/first ([0-9.]+)", stdout)]
    assert len(ratios) == 3 and ratios[0] < 0.5 and ratios[2] > 0.9


def test_python_api(tmp_path, shipped):
    stdout = run_example("python_api.py", "--out", tmp_path / "api", cwd=tmp_path)
    for name in ("report.png", "echo_and_posterior.png"):
        assert is_png(tmp_path / "api" / name)
    assert (tmp_path / "api" / "record.csv").is_file()
    assert "truth 437:" in stdout and "echo detected" in stdout


@pytest.mark.slow   # 10 s on an idle 2-core machine: the default suite keeps the other examples
def test_custom_medium(tmp_path, shipped, monkeypatch):
    out = tmp_path / "cm"
    stdout = run_example_main("custom_medium.py", "--out", out, cwd=tmp_path, monkeypatch=monkeypatch)
    for name in ("table.png", "estimate.png"):
        assert is_png(out / name)
    assert (out / "custom.npz").is_file() and (out / "spec.toml").is_file()
    assert not (out / "custom.npz.parts").exists()          # checkpoints removed once the table is written
    assert "with the medium's own table" in stdout
    # the spec file round-trips into the same spec (what `minefinder calibrate --spec` would read)
    from minefinder.calibrate import CalibrationSpec

    spec = CalibrationSpec.from_toml(out / "spec.toml")
    assert spec.base_scene.chain.grains == 400 and spec.base_scene.chain.top_load == 20.0


@pytest.mark.slow   # 10 s on an idle 2-core machine: the default suite keeps the other examples
def test_lab_record_wav_to_depth(tmp_path, shipped, monkeypatch):
    out = tmp_path / "lab"
    stdout = run_example_main("lab_record.py", "--out", out, cwd=tmp_path, monkeypatch=monkeypatch)
    assert (out / "bench.wav").is_file() and is_png(out / "estimate.png")
    assert "inside the interval" in stdout and "light reflector" in stdout


def test_readme_python_snippet_runs(monkeypatch, capsys, shipped):
    """The README's Python API snippet runs as written (every name it uses is imported)."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("## Python API", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(REPO)
    exec(compile(code, "README.md (Python API)", "exec"), {})
    out = capsys.readouterr().out
    assert "depth" in out and "0.3746" in out
