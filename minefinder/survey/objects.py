"""From probes to objects: the survey's geometry (a line or a grid) and detections joined across neighbours.

Two detections at neighbouring probes are the same object when they are of the same reflector type and their
90 % depth intervals, each widened by ``depth_tolerance`` grains on either side, overlap. The widening is the
resolution at which probes are compared: an object's top is not flat, and a 0.01-grain interval at one probe
says nothing about the grain under the next. Two detections of one probe are never joined (two objects under
one probe are two objects). Probes are neighbours when they are at most :data:`NEIGHBOUR_FACTOR` times the
survey's typical spacing (the median distance of a probe to its nearest other probe) apart, which takes in the
next probe on a line and the eight around a probe on a square grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
# imported with the module, not on the first join, which would stall a running survey for their load time
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

#: Probes closer than this many typical spacings are neighbours (a grid's diagonal is 1.41).
NEIGHBOUR_FACTOR = 1.5
#: Default widening (grains) of each interval when detections of neighbouring probes are compared.
DEPTH_TOLERANCE = 0.5
#: Relative size of the second principal axis below which probes are taken to lie on one line.
LINE_TOLERANCE = 1e-9

OBJECT_COLUMNS = ("object", "reflector", "depth", "depth_low", "depth_high", "mass_ratio", "x", "y", "x_min",
                  "x_max", "y_min", "y_max", "probes", "records")


@dataclass(frozen=True)
class Layout:
    """Where the probes are: ``kind`` "point" (one position), "line" (collinear) or "grid" (a plane).

    ``along`` (shape (P,)) is each probe's position along the line (x when only x varies, y when only y varies,
    else the distance along the line from its first end); None for a grid.
    """

    kind: str
    along: np.ndarray | None = None
    label: str = "x"


def layout(x, y) -> Layout:
    """The survey's geometry from its probes' positions (shape (P,) each)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    xy = np.column_stack([x, y])
    if len(xy) == 0 or np.ptp(xy, axis=0).max() == 0.0:
        return Layout("point", np.zeros(len(xy)), "x")
    if np.ptp(y) == 0.0:
        return Layout("line", x.copy(), "x")
    if np.ptp(x) == 0.0:
        return Layout("line", y.copy(), "y")
    centred = xy - xy.mean(axis=0)
    _, s, vt = np.linalg.svd(centred, full_matrices=False)
    if s[1] <= LINE_TOLERANCE * s[0]:
        along = centred @ vt[0]
        return Layout("line", along - along.min(), "distance along the line")
    return Layout("grid", None, "x")


def neighbour_pairs(x, y) -> np.ndarray:
    """Index pairs (i < j), shape (K, 2), of neighbouring probes (see the module's notes)."""
    xy = np.column_stack([np.asarray(x, float), np.asarray(y, float)])
    if len(xy) < 2:
        return np.zeros((0, 2), int)
    tree = cKDTree(xy)
    dist, _ = tree.query(xy, k=min(len(xy), 8))
    nearest = np.where(dist[:, 1:] > 0, dist[:, 1:], np.inf).min(axis=1)
    nearest = nearest[np.isfinite(nearest)]
    spacing = float(np.median(nearest)) if nearest.size else 0.0
    return tree.query_pairs(NEIGHBOUR_FACTOR * spacing, output_type="ndarray")


def join_objects(detections: list[dict], x, y, depth_tolerance: float = DEPTH_TOLERANCE) -> list[dict]:
    """Join detections of neighbouring probes into objects.

    Parameters
    ----------
    detections : list of dict
        ``probe`` (index into ``x``/``y``), ``record``, ``depth``, ``depth_low``, ``depth_high``, ``reflector`` and
        ``mass_ratio`` of every echo with a depth.
    x, y : array_like, shape (P,)
        Probe positions.
    depth_tolerance : float
        Grains by which each interval is widened on either side before the comparison.

    Returns
    -------
    list of dict
        One per object (keys :data:`OBJECT_COLUMNS`), ordered by position then depth.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(detections)
    if n == 0:
        return []
    by_probe: dict[int, list[int]] = {}
    for k, d in enumerate(detections):
        by_probe.setdefault(d["probe"], []).append(k)
    rows, cols = [], []
    for i, j in neighbour_pairs(x, y):
        for a in by_probe.get(int(i), ()):
            for b in by_probe.get(int(j), ()):
                da, db = detections[a], detections[b]
                if da["reflector"] == db["reflector"] and \
                        da["depth_low"] - depth_tolerance <= db["depth_high"] + depth_tolerance and \
                        db["depth_low"] - depth_tolerance <= da["depth_high"] + depth_tolerance:
                    rows.append(a)
                    cols.append(b)
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    objects = []
    for label in np.unique(labels):
        members = [detections[k] for k in np.flatnonzero(labels == label)]
        px = x[[m["probe"] for m in members]]
        py = y[[m["probe"] for m in members]]
        masses = [m["mass_ratio"] for m in members if m.get("mass_ratio") is not None]
        objects.append({
            "reflector": members[0]["reflector"],
            "depth": float(np.median([m["depth"] for m in members])),
            "depth_low": float(min(m["depth_low"] for m in members)),
            "depth_high": float(max(m["depth_high"] for m in members)),
            "mass_ratio": float(np.median(masses)) if masses else None,
            "x": float(px.mean()), "y": float(py.mean()), "x_min": float(px.min()), "x_max": float(px.max()),
            "y_min": float(py.min()), "y_max": float(py.max()), "probes": len(members),
            "records": ";".join(m["record"] for m in members),
        })
    objects.sort(key=lambda o: (o["x_min"], o["y_min"], o["depth"]))
    return [{"object": i + 1, **o} for i, o in enumerate(objects)]
