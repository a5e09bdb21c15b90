"""What a new user asked of the figures: the estimate drawn on its own chain, nothing clipped or off the edge,
times quoted in the axis' units, "1 grain", snapshots that say which frames were drawn, and a bench figure and CSV
that show and read what they hold."""

import json
import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from minefinder import plotting  # noqa: E402
from minefinder.cli import run  # noqa: E402
from minefinder.inversion.result import BottomEstimate, EchoEstimate, Estimate  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def fake_estimate(t, *, echoes=3, count=5, warnings=(), bottom=True):
    """An estimate of ``echoes`` objects and a bottom, built by hand (nothing simulated), with a pristine curve."""
    objs = tuple(EchoEstimate(depth=100.0 + 80 * k, depth_interval=(99.5 + 80 * k, 100.5 + 80 * k), depth_m=0.1,
                              arrival_time=4.0 + 2.1 * k, reflector="light", mass_ratio=0.5,
                              mass_ratio_interval=(0.45, 0.55), snr=50.0, detection_statistic=40.0,
                              peak_velocity=-1e-3, count=count, multiples=(8.0 + 4.2 * k,) if k == 0 else ())
                 for k in range(echoes))
    e = objs[0]
    return Estimate(detected=True, depth=e.depth, depth_interval=e.depth_interval, depth_m=0.1,
                    depth_m_interval=(0.09, 0.11), arrival_time=e.arrival_time, arrival_time_sigma=0.01,
                    peak_velocity=-1e-3, peak_velocity_sigma=1e-5, polarity=-1, reflector="light", mass_ratio=0.5,
                    mass_ratio_interval=(0.45, 0.55), snr=50.0, noise_sigma=1e-5, detection_statistic=40.0,
                    detection_threshold=5.0, false_alarm=1e-3, depth_powerlaw=95.0, vi=0.1, exponent=2.5,
                    echoes=objs, warnings=tuple(warnings), searched_depths=(20.0, 950.0),
                    notes=("a note at t = 3.2",),
                    bottom=BottomEstimate(depth=900.0, depth_interval=(899.5, 900.5), arrival_time=14.0)
                    if bottom else None,
                    curves={"pristine": -0.1 * np.exp(-t)})


def _record(t):
    rng = np.random.default_rng(3)
    return -0.1 * np.exp(-t) + rng.normal(0.0, 1e-5, t.size)


def _outside(fig):
    """The visible texts and legends of ``fig`` whose drawn extent leaves the figure (more than half a pixel)."""
    from matplotlib.legend import Legend
    from matplotlib.text import Text

    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    bad = []
    for art in fig.findobj(lambda a: isinstance(a, (Text, Legend))):
        if not art.get_visible() or (isinstance(art, Text) and not art.get_text().strip()):
            continue
        if isinstance(art, Text) and art.axes is not None and art.get_clip_on() and art not in art.axes.texts:
            continue     # tick labels beyond the view are never drawn
        ext = art.get_window_extent(renderer)
        if ext.x0 < box.x0 - 0.5 or ext.y0 < box.y0 - 0.5 or ext.x1 > box.x1 + 0.5 or ext.y1 > box.y1 + 0.5:
            bad.append(art.get_text()[:60] if isinstance(art, Text) else "legend")
    return bad


# -- the estimate's own chain ----------------------------------------------------------------------------------

def test_plot_signal_estimate_draws_the_estimates_own_chain(tmp_path, monkeypatch, capsys):
    """A 1200-grain record ending before its bottom echo: the shipped 1000-grain table's wall echo (t = 25.46)
    is not drawn, and every line marked is one of the estimate's own arrivals."""
    from minefinder.forward import simulate
    from minefinder.io import write_signal
    from minefinder.scene import Impurity, paper_scene

    scene = paper_scene(depth=None, velocity=0.1).with_(
        chain={"grains": 1200}, impurities=[Impurity(depth=300, count=5, mass=0.5)], sensor={"duration": 27.0})
    res = simulate(scene)
    path = write_signal(tmp_path / "r1200.csv", res.t, res.v)
    drawn = []
    monkeypatch.setattr(plotting, "save_figure", lambda fig, out, **kw: drawn.append(fig))
    assert run(["plot", "signal", str(path), "--estimate", "--json", "-o", str(tmp_path / "x.png")]) == 0
    est = json.loads(capsys.readouterr().out)["estimate"]
    assert est["bottom"] is None and len(est["echoes"]) == 1
    marks = {round(e["arrival_time"], 6) for e in est["echoes"]} | {
        round(m, 6) for e in est["echoes"] for m in e["multiples"]}
    top = drawn[0].axes[0]
    vertical = {round(float(line.get_xdata()[0]), 6) for line in top.lines
                if len(line.get_xdata()) == 2 and line.get_xdata()[0] == line.get_xdata()[1]}
    assert vertical == marks
    labels = top.get_legend_handles_labels()[1]
    assert not any("bottom" in lab for lab in labels) and not any("25.46" in lab for lab in labels)
    # the pristine response drawn is that of an unbounded chain: no wall echo of 1000 grains in it
    pristine = next(line for line in top.lines if line.get_label().startswith("pristine"))
    after = res.t > 25.0
    assert np.max(np.abs(np.asarray(pristine.get_ydata())[after])) < 1e-3


# -- nothing clipped, nothing off the edge -------------------------------------------------------------------

def test_estimate_figure_keeps_labels_legends_and_text_inside(capsys):
    t = np.arange(0, 16.0, 0.002)
    est = fake_estimate(t, echoes=8, warnings=[f"warning {k}: " + "a long explanation " * 9 for k in range(20)])
    # the labels of `minefinder estimate --plot` for a record of another medium in program units
    fig = plotting.estimate_record_figure(t, _record(t), est, time_label="time t (the record's program units)",
                                          velocity_label="velocity of grain 1, up > 0 (the record's program units)",
                                          time_scale=1.1, velocity_scale=0.9)
    assert _outside(fig) == []
    # each label fits beside its axes: no taller than the axes it names
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes[:2]:
        assert ax.yaxis.label.get_window_extent(renderer).height <= ax.get_window_extent(renderer).height


# -- the axis' units, "1 grain" -------------------------------------------------------------------------------

def test_estimate_figure_quotes_times_in_the_axis_units():
    t = np.arange(0, 16.0, 0.002)
    est = fake_estimate(t, warnings=["something at t = 3.2"])
    fig = plotting.estimate_record_figure(t, _record(t), est, time_scale=1.0102, time_label="time t (ms)",
                                          velocity_scale=9.9e-3, velocity_label="velocity (m/s)")
    labels = [lab for lab in fig.axes[0].get_legend_handles_labels()[1] if lab.startswith(("object", "bottom"))]
    quoted = [re.search(r"t = ([0-9.e+-]+) ms", lab) for lab in labels]
    assert all(quoted), labels
    truth = [e.arrival_time * 1.0102 for e in est.echoes] + [est.bottom.arrival_time * 1.0102]
    assert [float(q.group(1)) for q in quoted] == pytest.approx(truth, rel=1e-3)
    assert "m/s" in fig._suptitle.get_text()
    body = fig.axes[2].texts[0].get_text().replace("\n    ", " ")
    assert "1 time unit = 1.01 ms" in body      # the warnings' times are the table's: how they read here


def test_one_grain_is_singular():
    t = np.arange(0, 16.0, 0.002)
    fig = plotting.estimate_record_figure(t, _record(t), fake_estimate(t, echoes=2, count=1))
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert any(", 1 grain," in lab for lab in labels) and not any("1 grains" in lab for lab in labels)
    ax = plotting.plot_snapshots(np.arange(4) * 0.5, np.zeros((4, 50)), impurities=[(20, 20)])
    assert "impurity grain 20" in ax.get_legend_handles_labels()[1]


# -- snapshots: the frames drawn, said ------------------------------------------------------------------------

def test_snapshots_say_which_frames_were_drawn(tmp_path, capsys):
    step = 75 * 0.006624        # a snapshot interval of 0.5 rounded to whole steps
    t = np.arange(31) * step
    v = np.random.default_rng(0).normal(size=(t.size, 60))
    ax = plotting.plot_snapshots(t, v, times=[2, 6, 10, 14], title="chain")
    title = ax.get_title().replace("\n", " ")
    assert "no snapshot at t = 2, 6, 10, 14" in title and "1.987, 5.962, 9.936, 13.91" in title
    assert _outside(ax.figure) == []
    assert [lab.split()[2] for lab in ax.get_legend_handles_labels()[1]] == ["1.987", "5.962", "9.936", "13.91"]
    exact = plotting.plot_snapshots(t, v, times=[t[4], t[8]], title="chain")
    assert exact.get_title() == "chain"
    snap = tmp_path / "snap.npz"
    np.savez(snap, t=t, v=v)
    assert run(["plot", "snapshots", str(snap), "--times", "2,6", "--json", "-o", str(tmp_path / "s.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["times_asked"] == [2.0, 6.0] and out["times"] == pytest.approx([4 * step, 12 * step])


# -- the bench's figure and CSV -------------------------------------------------------------------------------

def _downstream_rows(errors):
    depths = np.geomspace(30, 940, 6)
    return [dict(section="downstream", calibration_seconds=2.0 / (k + 1), depth_error_median=float(np.median(e)),
                 depth_error_max=float(np.max(e)), good=True, table_setting=f"setting {k}",
                 case_errors=np.asarray(e), case_depths=depths) for k, e in enumerate(errors)]


def test_bench_downstream_panels_draw_small_errors_where_they_are():
    from minefinder.plotting.study import downstream_panels

    rng = np.random.default_rng(2)
    errors = [np.abs(rng.normal(1.3e-6, 5e-7, 6)) + 1e-7 for _ in range(3)]
    errors[0][0] = 0.0       # an exact estimate: drawn at the floor, which the axis label states
    fig, (a, b) = plt.subplots(1, 2)
    downstream_panels(a, b, _downstream_rows(errors), {"cheapest": {"table_setting": "setting 2"}}, tolerance=0.1)
    drawn = np.concatenate([np.asarray(line.get_ydata(), dtype=float) for line in b.lines if len(line.get_ydata())])
    floor = float(drawn.min())
    assert floor < 1e-7 and f"drawn at {floor:g}" in b.get_ylabel()
    assert np.sum(drawn == floor) == 1                       # only the exact zero sits on the floor
    medians = [float(line.get_ydata()[0]) for line in a.lines if line.get_marker() == "o"]
    assert medians == pytest.approx([float(np.median(e)) for e in errors])


def test_bench_csv_reads_with_genfromtxt(tmp_path):
    from minefinder.bench import write_csv
    from minefinder.bench.runs import COLUMNS

    rows = []
    for k in range(3):
        r = {c: "" for c in COLUMNS}
        r.update(section="downstream", label=f"case {k}", seconds=0.5 * (k + 1), grains=300,
                 note=f'{k + 3} cases, 0 without a depth; max |depth - "reference"| 0 # of grains\nnext')
        rows.append(r)
    path = tmp_path / "accuracy_cost.csv"
    write_csv(rows, path)
    data = np.genfromtxt(path, names=True, delimiter=",", dtype=None, encoding="utf-8")
    assert data.shape == (3,) and list(data.dtype.names) == list(COLUMNS)
    assert list(data["seconds"]) == [0.5, 1.0, 1.5] and list(data["grains"]) == [300] * 3
    assert str(data["note"][1]).startswith("4 cases; 0 without a depth")
