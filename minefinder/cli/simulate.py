"""``minefinder simulate``: integrate a scene and write its surface signal (a public contract)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Optional

import typer

from ._output import emit_json, err, gib
from .options import Units
from .progress import simulation_bar

SceneArg = Annotated[Path, typer.Argument(help="Scene file (TOML).", show_default=False)]


def simulate(
    scene_path: SceneArg,
    out: Annotated[str, typer.Option("--out", "-o", metavar="<path>",
                                     help="Signal CSV to write (t,v[,v<grain>...][,striker]).")],
    snapshots: Annotated[Optional[str], typer.Option(metavar="<path>",
                                                     help="Also write snapshots of all grains (.npz).")] = None,
    snapshot_interval: Annotated[float, typer.Option(help="Time between snapshots.")] = 0.5,
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON summary on stdout.")] = False,
    echo: Annotated[bool, typer.Option("--echo", help="Also find the first echo (onset, leading peak, "
                                                      "polarity) against a pristine twin run: a second, "
                                                      "shorter simulation.")] = False,
    shortcuts: Annotated[bool, typer.Option("--shortcuts/--no-shortcuts",
                                            help="Integrate only the active window inside the light cone "
                                                 "(--no-shortcuts: the full chain).")] = True,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
    units: Annotated[Optional[Units], typer.Option(help="Units of the written signal (default: the scene's).",
                                                   show_default=False)] = None,
    max_memory: Annotated[Optional[float], typer.Option(help="Memory limit of the run in GiB (refused above it "
                                                        "before anything is allocated).  [default: 8, or a third "
                                                        "of the RAM if less]", show_default=False)] = None,
):
    """Simulate a scene and write the surface signal (velocity of grain 1, positive upward, as the scene's sensor
    reports it; with sensor.record_striker also the striker's velocity, column "striker")."""
    summary = run_simulate(scene_path, out, snapshots=snapshots, snapshot_interval=snapshot_interval,
                           shortcuts=shortcuts, progress=not quiet, units=units.value if units else None,
                           max_memory=gib(max_memory), echo=echo,
                           on_compile=lambda: err("compiling kernels (once, about 10 s)"))
    for w in summary["warnings"]:
        err(f"warning: {w}")
    if as_json:
        emit_json(summary)
    else:
        first = summary["first_echo"]
        compiled = (f" + {summary['compile_seconds']:.2g} s compiling the kernels"
                    if summary["kernels_compiled"] else "")
        err(f"wrote {summary['samples']} samples to {out} ({summary['method']}, dt = {summary['dt']:.4g}, "
            f"{summary['grain_steps']:.3g} grain-steps, {summary['wall_time']:.3g} s{compiled})")
        if first:
            err(f"first echo: onset t = {first['onset_time']:.4f}, leading peak {first['peak_velocity']:+.4e} "
                f"at t = {first['peak_time']:.4f} ({first['polarity_name']})")
        elif echo:
            err("first echo: none found" if summary["echo_searched"] else
                "first echo: the scene has no impurity to echo")


def run_simulate(scene_path, out, *, snapshots=None, snapshot_interval=0.5, shortcuts=True,
                 progress=True, units=None, max_memory=None, echo=False, on_compile=None) -> dict:
    """Simulate a scene file, write its signal CSV (and snapshots), return the JSON summary.

    ``units`` ("program" or "si") converts the written signal; default: the scene's own units. Every output
    is checked before the scene is read (never an input, another output, a link or a directory; its
    directory exists); ``max_memory`` (bytes) bounds the run. ``echo``: also run the pristine twin (only as
    far as the echo search window, grain 1 only) and report the first echo; otherwise the kernel runs once
    and ``first_echo`` is null. ``on_compile()`` is called before a run that will compile the kernels (a cold
    numba cache). The outputs are written together at the end, all or none: a failure anywhere (the echo
    search included), ``SIGINT`` or ``SIGTERM`` leaves no output changed and no temporary file (a signal
    that arrives while the kernel runs is served when it returns: after the next progress report, or at the
    end of the run without a bar).
    """
    from ..base.atomic import check_outputs, terminate_as_interrupt

    with terminate_as_interrupt():
        check_outputs({"out": out, "snapshots": snapshots}, {"scene_path": scene_path})
        return _run_simulate(scene_path, out, snapshots, snapshot_interval, shortcuts, progress, units, max_memory,
                             echo, on_compile)


def _run_simulate(scene_path, out, snapshots, snapshot_interval, shortcuts, progress, units, max_memory, echo,
                  on_compile) -> dict:
    from ..base.atomic import atomic_paths
    from ..base.validate import positive
    from ..forward import budget

    if snapshots:
        positive(snapshot_interval, "snapshot interval", parameter="snapshot_interval")
    from ..forward import kernels_ready, simulate as run
    from ..scene.schema import Scene
    from ..io.signal import Signal, write_signal
    from ..io.snapshots import write_snapshots

    scene = Scene.from_toml(scene_path)
    if units and units != scene.units and scene.sensor.quantity != "velocity":
        from ..base.errors import SceneError

        raise SceneError(f"sensor.quantity = \"{scene.sensor.quantity}\" is written in the scene's own units only "
                         f"(--units {units} converts velocities)", parameter="units")
    if 1 not in scene.sensor.grains:   # grain 1 is always the `v` column
        scene = scene.with_(sensor={"grains": (1,) + tuple(scene.sensor.grains)})
    t0 = time.perf_counter()
    with budget.limits(max_memory=max_memory):
        need = budget.check(scene, snapshots=snapshot_interval if snapshots else None)
    if need.seconds > 600:
        err(f"warning: this run needs up to {need.grain_steps:.3g} grain-steps, about {need.seconds / 60:.0f} min")
    cold = kernels_ready() is False
    if cold and on_compile is not None:
        on_compile()
    with simulation_bar(progress) as bar, budget.limits(max_memory=max_memory):
        result = run(scene, snapshots=snapshot_interval if snapshots else None, active_window=shortcuts,
                     light_cone=shortcuts, progress=bar)
    extra = {f"v{g}": result.trace(g) for g in result.sensors if g != 1}
    if result.striker_v is not None:
        extra["striker"] = result.striker_v
    signal = Signal(result.t, result.v, units=scene.units, extra=extra or None)
    pristine_seconds = 0.0
    found = None
    searched = bool(echo and scene.impurities)
    if searched:
        t1 = time.perf_counter()
        found = _first_echo(scene, result)
        pristine_seconds = time.perf_counter() - t1
    with atomic_paths(out, snapshots) as (signal_tmp, snapshots_tmp):    # all outputs or none
        write_signal(signal_tmp, signal.converted(units or scene.units))
        if snapshots:
            write_snapshots(snapshots_tmp, result.snapshot_times, result.snapshot_u, result.snapshot_v,
                            result.scene.to_toml())
    return {
        "out": str(out),
        "samples": int(result.t.size),
        "sample_interval": scene.sensor.sample_interval,
        "duration": float(result.t[-1]),
        "method": result.method,
        "dt": result.dt,
        # the step as a fraction of the method's stability limit, and the echo tolerance it was chosen for
        "dt_fraction": result.dt / result.dt_limit,
        "echo_tolerance": scene.solver.echo_tolerance,
        "n_steps": result.n_steps,
        "grain_steps": result.grain_steps,
        "grain_force_evaluations": result.force_evaluations,
        "max_window": result.max_window,
        "grains": scene.chain.grains,
        "wall_time": result.wall_time,
        "compile_seconds": result.compile_seconds,
        "kernels_compiled": cold,
        "total_seconds": time.perf_counter() - t0,
        "pristine_seconds": pristine_seconds,
        "first_echo": found,
        "echo_searched": searched,
        "warnings": list(result.warnings),
        "snapshots": str(snapshots) if snapshots else None,
    }


def _first_echo(scene, result) -> dict | None:
    """The first echo of ``result`` against its pristine twin, times in the scene's units.

    The search window's guard before the bottom echo is defined in program time units, so the search runs on
    the record's times in program units (an exact change of unit; the identity for a program-unit scene).
    """
    from ..echo.features import first_echo, predicted_bottom_onset, search_end
    from ..forward import pristine_twin
    from ..physics.units import PROGRAM

    to_program = 1.0 if scene.units == "program" else PROGRAM.from_si(scene.unit_system().to_si(1.0, "time"), "time")
    t = result.t * to_program
    bottom = (predicted_bottom_onset(result.model.round_trip_time() * to_program) if scene.chain.bottom == "wall"
              else None)
    # the twin only as far as the search window, only the surface: its light cone is the echo's
    twin = pristine_twin(result, until=search_end(float(t[-1]), bottom) / to_program, surface_only=True)
    m = twin.t.size
    found = first_echo(t[:m], result.v[:m], twin.v, bottom_onset=bottom)
    if found is not None:
        found["onset_time"] /= to_program
        found["peak_time"] /= to_program
    return found
