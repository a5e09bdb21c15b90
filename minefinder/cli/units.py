"""``minefinder units SCENE.toml``: a scene in both unit systems, and its characteristic scales."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._output import emit_json


def units(
    scene_path: Annotated[Path, typer.Argument(help="Scene file (TOML).", show_default=False)],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON on stdout.")] = False,
):
    """Print a scene in program units and in SI, with its characteristic scales."""
    from ..scene.schema import Scene

    scene = Scene.from_toml(scene_path)
    views = {u: scene.converted(u) for u in ("program", "si")}
    out = {u: sc.to_dict() for u, sc in views.items()}
    scales = {}
    if scene.chain.gravity > 0:
        for u, sc in views.items():
            s = sc.scales()
            scales[u] = {"overlap_length": s.length, "time": s.time, "velocity": s.velocity, "force": s.force,
                         "impulse_over_velocity_scale": sc.impulse.velocity / s.velocity}
    out["scales"] = scales
    if as_json:
        emit_json(out)
        return
    for u, sc in views.items():
        print(f"# --- {u} units ---")
        print(sc.to_toml())
    for u, s in scales.items():
        print(f"# characteristic scales ({u}): overlap L = {s['overlap_length']:.6g}, time τ = {s['time']:.6g}, "
              f"velocity √(gL) = {s['velocity']:.6g}, force m·g = {s['force']:.6g}, "
              f"vᵢ/√(gL) = {s['impulse_over_velocity_scale']:.6g}")
