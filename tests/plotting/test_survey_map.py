"""The map of a grid survey: a plan view and one plan panel per depth slice, every probe on every panel (made-up
results: no estimates run)."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from minefinder.plotting.survey import survey_map_figure  # noqa: E402


def _estimate(*echoes, searched=(20.0, 660.0)):
    return {"detected": bool(echoes), "searched_depths": list(searched), "bottom": {"depth": 700.0},
            "echoes": [{"depth": d, "depth_interval": [d - 0.3, d + 0.3], "reflector": r} for d, r in echoes]}


def _grid_records():
    """3 × 3 probes, 2 m apart: a heavy object at depth 150 under the left column, a light one at 500 under the
    two right probes of the top row, one probe that searched only down to 300, one whose record failed."""
    records = []
    for gy in range(3):
        for gx in range(3):
            name = f"p{gx}{gy}.csv"
            echoes = []
            if gx == 0:
                echoes.append((150.0, "heavy"))
            if gy == 2 and gx > 0:
                echoes.append((500.0, "light"))
            est = _estimate(*echoes, searched=(20.0, 300.0) if (gx, gy) == (1, 1) else (20.0, 660.0))
            records.append({"record": name, "x": 2.0 * gx, "y": 2.0 * gy, "estimate": est, "error": None})
    records[7] = {**records[7], "estimate": None, "error": {"type": "SignalError", "message": "x", "final": True}}
    return records          # records[7] is (1, 2): its detection at 500 is lost with it


def _points(ax):
    """Label → (x, y) points of the scatter collections of ``ax``."""
    out = {}
    for c in ax.collections:
        out.setdefault(c.get_label(), []).extend(map(tuple, np.asarray(c.get_offsets())))
    return out


def test_grid_map_has_a_plan_view_and_a_panel_per_depth_slice():
    records = _grid_records()
    fig = survey_map_figure(records, [], kind="grid", depth_slices=4)
    try:
        titles = [ax.get_title() for ax in fig.axes]
        slices = [ax for ax in fig.axes if ax.get_title().startswith("depth ")]
        assert "plan: shallowest detection" in titles
        # the searched depths 20..660 in four slices of 160 grains
        assert [ax.get_title() for ax in slices] == ["depth 20–180 grains", "depth 180–340 grains",
                                                     "depth 340–500 grains", "depth 500–660 grains"]
        for ax in slices:                                    # every probe is on every slice
            assert sum(len(v) for v in _points(ax).values()) == 9
            assert _points(ax)["record failed"] == [(2.0, 4.0)]
        first, second, third, fourth = (_points(ax) for ax in slices)
        assert sorted(first["heavy reflector"]) == [(0.0, 0.0), (0.0, 2.0), (0.0, 4.0)]
        assert len(first["searched, nothing found"]) == 5    # the probes without a detection there: searched
        assert "not searched at these depths" not in first
        assert len(second["searched, nothing found"]) == 8   # (1, 1) searched part of it
        assert third["not searched at these depths"] == [(2.0, 2.0)] and len(third["searched, nothing found"]) == 7
        assert fourth["light reflector"] == [(4.0, 4.0)]     # 500 is the last slice's lower edge
        assert fourth["not searched at these depths"] == [(2.0, 2.0)] and len(fourth["searched, nothing found"]) == 6
        plan = _points(fig.axes[titles.index("plan: shallowest detection")])
        assert len(plan["detection (colour: depth)"]) == 4 and len(plan["searched, nothing found"]) == 4
    finally:
        plt.close(fig)


def test_grid_map_without_slices_or_depths_is_the_plan_view_alone():
    records = _grid_records()
    for recs, slices in ((records, 0), ([{**r, "estimate": None} for r in records], 4)):
        fig = survey_map_figure(recs, [], kind="grid", depth_slices=slices)
        try:
            assert not [ax for ax in fig.axes if ax.get_title().startswith("depth ")]
        finally:
            plt.close(fig)
