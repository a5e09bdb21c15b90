"""The estimate figure: every echo and the bottom marked, warnings printed, legends beside the data, the
record's own units on the axes, and a status line that never contradicts the statistic."""

import dataclasses

import matplotlib
import pytest

matplotlib.use("Agg")

from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.plotting import estimate_record_figure
from minefinder.plotting.record import status_line
from minefinder.scene import Impurity, paper_scene


@pytest.fixture(scope="module")
def case():
    sc = paper_scene(depth=None, velocity=0.05).with_(
        impurities=[Impurity(depth=250, count=5, mass=0.5), Impurity(depth=520, count=5, mass=2.0)],
        sensor={"duration": 30.0})
    res = simulate(sc)
    est = estimate(res, 0.05 * 1.05, exponent=2.5)     # a contradicted vi: the figure must print a warning
    assert len(est.echoes) == 2 and est.bottom is not None and est.warnings
    return res, est


def _overlap(a, b):
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_figure_marks_echoes_and_keeps_legends_off_the_data(case):
    res, est = case
    fig = estimate_record_figure(res.t, res.v, est, time_scale=1.0102, time_label="time t (ms)",
                                 velocity_scale=2.0, velocity_label="velocity (m/s)")
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    data_axes = [ax for ax in fig.axes if ax.axison]
    assert len(data_axes) == 2
    legends = [ax.get_legend() for ax in data_axes if ax.get_legend() is not None]
    texts = [t for ax in fig.axes for t in ax.texts] + [fig._suptitle]
    for ax in data_axes:
        assert ax.get_xlabel() == "time t (ms)" and ax.get_ylabel() == "velocity (m/s)"
        assert ax.get_xlim()[1] == pytest.approx(res.t[-1] * 1.0102)
        for lg in legends:
            assert not _overlap(lg.get_window_extent(r), ax.get_window_extent(r))
    for lg in legends:
        for t in texts:
            assert not _overlap(lg.get_window_extent(r), t.get_window_extent(r)), t.get_text()
    labels = data_axes[0].get_legend_handles_labels()[1]
    assert sum(lab.startswith("object ") for lab in labels) == 2
    assert any(lab.startswith("bottom") for lab in labels)
    x = sorted(round(float(line.get_xdata()[0]), 6) for line in data_axes[0].lines if len(line.get_xdata()) == 2)
    for e in est.echoes:
        assert round(e.arrival_time * 1.0102, 6) in x
    body = "\n".join(t.get_text() for t in fig.axes[2].texts).replace("\n    ", " ")
    for w in est.warnings:
        assert w[:60] in body
    # the shallow object's first surface multiple (near twice its arrival) lies within the record: marked
    first = est.echoes[0]
    assert first.multiples and abs(first.multiples[0] - 2 * first.arrival_time) < 0.1 * first.arrival_time
    assert any(lab == "surface multiple(s) of object 1" for lab in labels)
    for tm in (m for e in est.echoes for m in e.multiples):
        assert round(tm * 1.0102, 6) in x
    assert all(m <= res.t[-1] for e in est.echoes for m in e.multiples)
    assert "surface multiple(s) within the record" in body


def test_every_warning_is_printed(case):
    res, est = case
    many = dataclasses.replace(est, warnings=tuple(f"warning number {k} of many" for k in range(25)))
    fig = estimate_record_figure(res.t, res.v, many)
    body = "\n".join(t.get_text() for t in fig.axes[2].texts)
    assert all(f"warning number {k} of many" in body for k in range(25))


def test_status_line_never_contradicts_the_statistic(case):
    _, est = case
    none = dataclasses.replace(est, detected=False, echoes=(), detection_statistic=6.0, detection_threshold=5.0)
    assert "no echo detected" not in status_line(none) and "6.00 exceeds 5.00" in status_line(none)
    quiet = dataclasses.replace(none, detection_statistic=3.0)
    assert status_line(quiet) == "no echo detected (statistic 3.00 < 5.00)"
    unconverged = dataclasses.replace(est, converged=False)
    assert "2 objects detected" in status_line(unconverged) and "not fully converged" in status_line(unconverged)
    assert "no echo" not in status_line(unconverged)
