"""A survey's map, drawn from its results (it estimates nothing itself).

For a line of probes: depth (downward) against position, each detection with its 90 % interval and reflector
type, the bottom, the depths each probe searched, and the joined objects. For a grid: a plan view, each probe
coloured by the depth of its shallowest detection, and beside it one plan panel per depth slice (the depths the
probes searched cut into :data:`DEPTH_SLICES` equal slices), showing the detections within that slice; probes
without a detection (in the slice) are drawn as searched (hollow), probes that did not search the slice as dots,
probes whose record failed as crosses.
"""

from __future__ import annotations

import numpy as np

_MARKERS = {"light": ("v", "tab:blue"), "heavy": ("s", "tab:red")}
#: Depth slices of a grid's map (each its own plan panel).
DEPTH_SLICES = 4


def _echoes(entry: dict) -> list[dict]:
    est = entry.get("estimate") or {}
    return [e for e in (est.get("echoes") or []) if e.get("depth") is not None] if est.get("detected") else []


def survey_map_figure(records: list[dict], objects: list[dict], *, kind: str, along=None,
                      along_label: str = "position x", title: str = "", depth_slices: int = DEPTH_SLICES):
    """The map of a survey.

    Parameters
    ----------
    records : list of dict
        Per probe: ``record``, ``x``, ``y``, ``estimate`` (the ``estimate --json`` object or None) and ``error``.
    objects : list of dict
        The joined objects (``objects.csv`` rows: ``object``, ``depth``, ``depth_low``, ``depth_high``,
        ``x_min``, ``x_max``, ``x``, ``y``, ``reflector``).
    kind : {"line", "point", "grid"}
        The probes' geometry; "line" and "point" draw depth against ``along``.
    along : array_like, shape (P,), optional
        Each probe's position along the line (required for a line).
    along_label : str
        Axis label of ``along``.
    title : str
    depth_slices : int
        For a grid: panels of depth slices beside the plan view (0: the plan view alone).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_found = sum(bool(_echoes(r)) for r in records)
    title = title or f"survey: {len(records)} probes, {n_found} with a detection, {len(objects)} objects"
    edges = _slice_edges(records, depth_slices) if kind == "grid" else None
    if edges is None:
        fig, ax = plt.subplots(figsize=(8.0, 4.8), constrained_layout=True)
        if kind == "grid":
            _plan_view(ax, fig, records)
        else:
            _section(ax, records, objects, np.zeros(len(records)) if along is None else np.asarray(along, float),
                     along_label)
        ax.set_title(title, fontsize=10)
        return fig
    panels = len(edges)                  # the plan view and one per slice
    cols = min(3, panels)
    rows = -(-panels // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.9 * rows), constrained_layout=True, squeeze=False)
    axes = axes.ravel()
    _plan_view(axes[0], fig, records)
    axes[0].set_title("plan: shallowest detection", fontsize=9)
    for k in range(panels - 1):
        _depth_slice(axes[k + 1], records, edges[k], edges[k + 1], last=k == panels - 2)
    for ax in axes[panels:]:
        ax.set_axis_off()
    fig.suptitle(title, fontsize=10)
    return fig


def _section(ax, records, objects, along, along_label):
    """Depth (down) against position along the line."""
    seen = set()

    def once(label):
        if label in seen:
            return None
        seen.add(label)
        return label

    for s, entry in zip(along, records):
        est = entry.get("estimate")
        if est is None:
            ax.plot([s], [0], "x", color="black", ms=8, label=once("record failed"))
            continue
        lo, hi = est.get("searched_depths") or (None, None)
        if lo is not None:
            found = bool(_echoes(entry))
            ax.plot([s, s], [lo, hi], "-", color="0.75" if found else "0.55", lw=4 if found else 6,
                    solid_capstyle="butt", zorder=1,
                    label=once("searched, nothing found" if not found else "searched"))
        for e in _echoes(entry):
            marker, colour = _MARKERS.get(e.get("reflector"), ("o", "black"))
            lo_e, hi_e = e.get("depth_interval") or (e["depth"], e["depth"])
            ax.errorbar([s], [e["depth"]], yerr=[[e["depth"] - lo_e], [hi_e - e["depth"]]], fmt=marker,
                        color=colour, ms=6, capsize=3, zorder=3, label=once(f"{e.get('reflector')} reflector "
                                                                             "(90 % interval)"))
        bottom = est.get("bottom")
        if bottom:
            ax.plot([s], [bottom["depth"]], "_", color="black", ms=14, mew=2, zorder=2, label=once("bottom"))
    if len(along):
        x_of = {r["record"]: s for s, r in zip(along, records)}
        for o in objects:
            members = [x_of[n] for n in o["records"].split(";") if n in x_of]
            if members:
                ax.plot([min(members), max(members)], [o["depth"], o["depth"]], "-", color="0.2", lw=1, zorder=2)
                ax.annotate(f"object {o['object']}: depth {o['depth']:.1f}", (min(members), o["depth"]),
                            textcoords="offset points", xytext=(0, -12), fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel(along_label)
    ax.set_ylabel("depth (grain index of the object's top), down")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def _plan_view(ax, fig, records):
    """Plan view: probes coloured by their shallowest detection's depth."""
    x = np.array([r["x"] for r in records], float)
    y = np.array([r["y"] for r in records], float)
    shallowest = np.array([min((e["depth"] for e in _echoes(r)), default=np.nan) for r in records])
    failed = np.array([r.get("estimate") is None for r in records])
    found = np.isfinite(shallowest)
    empty = ~found & ~failed
    if found.any():
        sc = ax.scatter(x[found], y[found], c=shallowest[found], cmap="viridis_r", s=90, marker="s",
                        edgecolors="black", linewidths=0.5, label="detection (colour: depth)")
        fig.colorbar(sc, ax=ax, label="depth of the shallowest detection (grains)")
    if empty.any():
        ax.scatter(x[empty], y[empty], facecolors="none", edgecolors="0.4", s=90, marker="s",
                   label="searched, nothing found")
    if failed.any():
        ax.scatter(x[failed], y[failed], marker="x", color="black", s=60, label="record failed")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8, frameon=False)


def _slice_edges(records, slices: int):
    """``slices + 1`` depth edges (grains) spanning what the probes searched (or, without that, what they
    found); None when there is nothing to cut."""
    if slices < 1:
        return None
    spans = [(r.get("estimate") or {}).get("searched_depths") or (None, None) for r in records]
    lows = [lo for lo, hi in spans if lo is not None and hi is not None]
    highs = [hi for lo, hi in spans if lo is not None and hi is not None]
    depths = [e["depth"] for r in records for e in _echoes(r)]
    lo, hi = min(lows + depths, default=None), max(highs + depths, default=None)
    if lo is None or not hi > lo:
        return None
    return np.linspace(float(lo), float(hi), int(slices) + 1)


def _depth_slice(ax, records, lo: float, hi: float, last: bool):
    """Plan panel of the depth slice [lo, hi) (``last``: [lo, hi]): its detections, and which probes searched it."""
    x = np.array([r["x"] for r in records], float)
    y = np.array([r["y"] for r in records], float)
    found = np.zeros(len(records), bool)
    for i, r in enumerate(records):
        for e in _echoes(r):
            if lo <= e["depth"] < hi or (last and e["depth"] == hi):
                found[i] = True
                marker, colour = _MARKERS.get(e.get("reflector"), ("o", "black"))
                ax.scatter([x[i]], [y[i]], marker=marker, color=colour, s=90, edgecolors="black", linewidths=0.5,
                           zorder=3, label=f"{e.get('reflector')} reflector")
    failed = np.array([r.get("estimate") is None for r in records])
    spans = [(r.get("estimate") or {}).get("searched_depths") or (None, None) for r in records]
    covered = np.array([s_lo is not None and s_hi is not None and s_lo <= hi and s_hi >= lo for s_lo, s_hi in spans])
    empty = ~found & ~failed & covered
    unsearched = ~found & ~failed & ~covered
    if empty.any():
        ax.scatter(x[empty], y[empty], facecolors="none", edgecolors="0.4", s=90, marker="s",
                   label="searched, nothing found")
    if unsearched.any():
        ax.scatter(x[unsearched], y[unsearched], color="0.6", s=12, marker="o", label="not searched at these depths")
    if failed.any():
        ax.scatter(x[failed], y[failed], marker="x", color="black", s=60, label="record failed")
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=7,
              frameon=False)
    ax.set_title(f"depth {lo:.0f}–{hi:.0f} grains", fontsize=9)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_aspect("equal", adjustable="datalim")
