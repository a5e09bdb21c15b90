"""Joining detections into objects, the geometry of the probes, and the plan-view map of a grid (no estimates:
the results are made up here)."""

import numpy as np

from minefinder import survey
from minefinder.survey.objects import join_objects, layout


def _estimate(*echoes, bottom=700.0):
    return {"detected": bool(echoes), "echoes": [{"depth": d, "depth_interval": [d - w, d + w], "reflector": r,
                                                   "mass_ratio": 0.5, "mass_ratio_interval": [0.4, 0.6], "snr": 9.0}
                                                  for d, w, r in echoes],
            "bottom": {"depth": bottom, "depth_interval": [bottom - 0.5, bottom + 0.5]},
            "searched_depths": [20.0, 680.0], "warnings": [], "notes": [], "snr": 9.0}


def test_layout_tells_a_line_from_a_grid():
    assert layout([0, 1, 2], [0, 0, 0]).kind == "line"
    assert layout([0, 0, 0], [0, 1, 2]).label == "y"
    diagonal = layout([0, 1, 2], [0, 1, 2])
    assert diagonal.kind == "line" and np.allclose(diagonal.along, [0, 2**0.5, 2 * 2**0.5])
    assert layout([0, 1, 0], [0, 0, 1]).kind == "grid"
    assert layout([3, 3], [1, 1]).kind == "point"


def test_neighbours_join_only_when_type_and_widened_intervals_agree():
    def det(probe, depth, width=0.01, reflector="light"):
        return {"probe": probe, "record": f"r{probe}", "depth": depth, "depth_low": depth - width,
                "depth_high": depth + width, "reflector": reflector, "mass_ratio": 0.5}

    x, y = [0, 1, 2, 3, 10], [0] * 5
    objs = join_objects([det(0, 300.0), det(1, 300.4), det(2, 300.8), det(3, 300.0, reflector="heavy"),
                         det(4, 300.0)], x, y)
    # 0-1-2 chain within 0.5 grain per side; 3 is heavy; 4 is no neighbour (spacing 1, 10 away)
    assert [(o["probes"], o["reflector"]) for o in objs] == [(3, "light"), (1, "heavy"), (1, "light")]
    assert len(join_objects([det(0, 300.0), det(1, 302.0)], [0, 1], [0, 0])) == 2      # intervals apart
    assert len(join_objects([det(0, 300.0), det(0, 300.0)], [0, 1], [0, 0])) == 2      # one probe, two objects


def test_grid_map_is_a_plan_view_and_objects_span_the_grid(tmp_path):
    records = []
    for i, (gx, gy) in enumerate([(gx, gy) for gy in range(3) for gx in range(3)]):
        est = _estimate((250.0, 0.2, "light")) if gx < 2 and gy < 2 else _estimate()
        records.append({"record": f"p{i}.csv", "x": 2.0 * gx, "y": 2.0 * gy, "estimate": est, "error": None})
    records.append({"record": "bad.csv", "x": 6.0, "y": 6.0, "estimate": None,
                    "error": {"type": "SignalError", "message": "unreadable", "final": True}})
    res = survey.build_result(tmp_path, records, depth_tolerance=0.5)
    assert res.layout.kind == "grid"
    assert len(res.objects) == 1 and res.objects[0]["probes"] == 4
    assert (res.objects[0]["x_min"], res.objects[0]["x_max"], res.objects[0]["y_max"]) == (0.0, 2.0, 2.0)
    assert [r["severity"] for r in res.rows][-1] == "error"
    path = survey.write_map(res)
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_a_rows_severity_comes_from_its_warnings_severity_fields():
    """results.csv's severity is the highest ``severity`` of the record's warnings (never their words): notes
    alone make "note"; a warning in the older form (a bare string) counts as a warning."""
    from minefinder.survey.result import record_rows, severity

    def item(code, sev, echo=None):
        return {"code": code, "severity": sev, "message": "words only for people", "echo": echo}

    note = dict(_estimate(), warnings=[item("search_limited", "note"), item("clutter_floor", "note")])
    assert severity(note, None) == "note"
    assert severity(dict(note, warnings=[*note["warnings"], item("vi_replaced", "warning")]), None) == "warning"
    assert severity(dict(_estimate(), warnings=["a warning written before codes"]), None) == "warning"
    assert severity(_estimate(), None) == "none" and severity(dict(_estimate(), notes=["n"]), None) == "note"
    rows = record_rows("r.csv", 0.0, 0.0, note, None)
    assert [(r["severity"], r["warnings"]) for r in rows] == [("note", 2)]
