"""A survey's map, drawn from its results (it estimates nothing itself).

For a line of probes: depth (downward) against position, each detection with its 90 % interval and reflector
type, the bottom, the depths each probe searched, and the joined objects. For a grid: a plan view, each probe
coloured by the depth of its shallowest detection; probes without a detection are drawn as searched (hollow),
probes whose record failed as crosses.
"""

from __future__ import annotations

import numpy as np

_MARKERS = {"light": ("v", "tab:blue"), "heavy": ("s", "tab:red")}


def _echoes(entry: dict) -> list[dict]:
    est = entry.get("estimate") or {}
    return [e for e in (est.get("echoes") or []) if e.get("depth") is not None] if est.get("detected") else []


def survey_map_figure(records: list[dict], objects: list[dict], *, kind: str, along=None,
                      along_label: str = "position x", title: str = ""):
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

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.0, 4.8), constrained_layout=True)
    if kind == "grid":
        _plan_view(ax, fig, records)
    else:
        _section(ax, records, objects, np.zeros(len(records)) if along is None else np.asarray(along, float),
                 along_label)
    n_found = sum(bool(_echoes(r)) for r in records)
    ax.set_title(title or f"survey: {len(records)} probes, {n_found} with a detection, {len(objects)} objects",
                 fontsize=10)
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
