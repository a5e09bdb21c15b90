"""``minefinder simulate``: integrate a scene and write its surface signal (a public contract)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Optional

import typer

from ._output import emit_json, err
from .options import Units
from .progress import simulation_bar

SceneArg = Annotated[Path, typer.Argument(help="Scene file (TOML).", show_default=False)]


def simulate(
    scene_path: SceneArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Signal CSV to write (t,v[,v<grain>...]).")],
    snapshots: Annotated[Optional[Path], typer.Option(help="Also write snapshots of all grains (.npz).")] = None,
    snapshot_interval: Annotated[float, typer.Option(help="Time between snapshots.")] = 0.5,
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON summary on stdout.")] = False,
    shortcuts: Annotated[bool, typer.Option("--shortcuts/--no-shortcuts",
                                            help="Integrate only the active window inside the light cone "
                                                 "(--no-shortcuts: the full chain).")] = True,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
    units: Annotated[Optional[Units], typer.Option(help="Units of the written signal (default: the scene's).",
                                                   show_default=False)] = None,
):
    """Simulate a scene and write the surface signal (velocity of grain 1, positive upward)."""
    summary = run_simulate(scene_path, out, snapshots=snapshots, snapshot_interval=snapshot_interval,
                           shortcuts=shortcuts, progress=not quiet, units=units.value if units else None)
    if as_json:
        emit_json(summary)
    else:
        echo = summary["first_echo"]
        err(f"wrote {summary['samples']} samples to {out} ({summary['method']}, dt = {summary['dt']:.4g}, "
            f"{summary['grain_steps']:.3g} grain-steps, {summary['wall_time']:.3g} s)")
        if echo:
            err(f"first echo: onset t = {echo['onset_time']:.4f}, leading peak {echo['peak_velocity']:+.4e} "
                f"at t = {echo['peak_time']:.4f} ({echo['polarity_name']})")


def run_simulate(scene_path, out, *, snapshots=None, snapshot_interval=0.5, shortcuts=True,
                 progress=True, units=None) -> dict:
    """Simulate a scene file, write its signal CSV (and snapshots), return the JSON summary.

    ``units`` ("program" or "si") converts the written signal; default: the scene's own units.
    """
    from ..echo import first_echo, predicted_bottom_onset
    from ..forward import pristine_twin, simulate as run
    from ..scene import Scene
    from ..signal_io import Signal, write_signal
    from ..snapshots import write_snapshots

    scene = Scene.from_toml(scene_path)
    if 1 not in scene.sensor.grains:   # grain 1 is always the `v` column
        scene = scene.with_(sensor={"grains": (1,) + tuple(scene.sensor.grains)})
    t0 = time.perf_counter()
    with simulation_bar(progress) as bar:
        result = run(scene, snapshots=snapshot_interval if snapshots else None, active_window=shortcuts,
                     light_cone=shortcuts, progress=bar)
    extra = {f"v{g}": result.trace(g) for g in result.sensors if g != 1}
    signal = Signal(result.t, result.v, units=scene.units, extra=extra or None)
    write_signal(out, signal.converted(units or scene.units))
    if snapshots:
        write_snapshots(Path(snapshots), result.snapshot_times, result.snapshot_u, result.snapshot_v,
                        result.scene.to_toml())
    pristine_seconds = 0.0
    echo = None
    if scene.impurities:
        t1 = time.perf_counter()
        bottom = predicted_bottom_onset(result.model.round_trip_time()) if scene.chain.bottom == "wall" else None
        echo = first_echo(result.t, result.v, pristine_twin(result).v, bottom_onset=bottom)
        pristine_seconds = time.perf_counter() - t1
    return {
        "out": str(out),
        "samples": int(result.t.size),
        "sample_interval": scene.sensor.sample_interval,
        "duration": float(result.t[-1]),
        "method": result.method,
        "dt": result.dt,
        "n_steps": result.n_steps,
        "grain_steps": result.grain_steps,
        "grain_force_evaluations": result.force_evaluations,
        "max_window": result.max_window,
        "grains": scene.chain.grains,
        "wall_time": result.wall_time,
        "total_seconds": time.perf_counter() - t0,
        "pristine_seconds": pristine_seconds,
        "first_echo": echo,
        "snapshots": str(snapshots) if snapshots else None,
    }
