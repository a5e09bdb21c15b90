"""``minefinder demo``: bury an object at a random depth, simulate, estimate, compare with the truth."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Optional

import typer

from ._output import emit_json, err


def demo(
    seed: Annotated[Optional[int], typer.Option(min=0, help="Random seed of the buried depth (>= 0).")] = None,
    out: Annotated[Path, typer.Option(help="Directory for the signal and picture.")] = Path("minefinder-demo"),
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON summary on stdout.")] = False,
):
    """Bury an impurity at a random depth of the paper's chain, simulate, estimate its depth, compare."""
    summary = run_demo(seed=seed, out_dir=out)
    if as_json:
        emit_json(summary)
    else:
        for line in summary["report"]:
            print(line)


def run_demo(*, seed=None, out_dir=Path("minefinder-demo"), picture=True) -> dict:
    """End to end on the shipped defaults: bury five light grains at a random off-grid depth of the paper's
    chain, simulate the surface signal, estimate the depth from it with the shipped table, and compare.

    The outputs (``signal.csv``, ``estimate.png`` in ``out_dir``, made if missing) are checked before any work
    and written together at the end, all or none.
    """
    from ..base.atomic import check_output_folder, terminate_as_interrupt

    out_dir = Path(out_dir)
    signal_path = out_dir / "signal.csv"
    picture_path = out_dir / "estimate.png" if picture else None
    check_output_folder(out_dir, ["signal.csv"] + (["estimate.png"] if picture else []))
    with terminate_as_interrupt():
        return _run_demo(seed, out_dir, signal_path, picture_path)


def _run_demo(seed, out_dir: Path, signal_path: Path, picture_path: Path | None) -> dict:
    import numpy as np

    from ..base.atomic import atomic_paths
    from ..forward import kernels_ready, simulate
    from ..inversion import estimate
    from ..scene.schema import paper_scene
    from ..io.signal import write_signal
    from ..tables.format import load_default_table

    rng = np.random.default_rng(seed)
    table = load_default_table(2.5)
    grid = set(int(d) for d in table.depth)
    depth = int(rng.integers(30, 930))
    while depth in grid:
        depth += 1
    vi = float(np.exp(rng.uniform(np.log(0.02), np.log(0.15))))
    scene = paper_scene(depth=depth, velocity=vi)
    if kernels_ready() is False:
        err("compiling kernels (once, about 10 s)")
    result = simulate(scene)
    t0 = time.perf_counter()
    est = estimate(result, vi, table=table)
    est_seconds = time.perf_counter() - t0
    fig = None
    if picture_path is not None:
        import matplotlib

        matplotlib.use("Agg")
        from ..plotting import estimate_record_figure, save_figure
        from .estimate import fitted_curve

        fig = estimate_record_figure(result.t, result.v, est, truth=[depth], fitted=fitted_curve(est),
                                     title=f"minefinder demo: five grains of mass 0.5 buried at grain {depth}")
    out_dir.mkdir(parents=True, exist_ok=True)
    with atomic_paths(signal_path, picture_path) as (signal_tmp, picture_tmp):     # both or neither
        write_signal(signal_tmp, result.t, result.v)
        if fig is not None:
            save_figure(fig, picture_tmp)
    report = [
        f"buried: 5 grains of mass 0.5 at grain {depth} of the paper's Hertz chain (N = {scene.chain.grains}), "
        f"impulse vi = {vi:.4g}",
        f"simulated {result.t[-1]:.2f} time units ({result.method}, dt = {result.dt:.4g}) in "
        f"{result.wall_time:.3f} s" + (f" (+ {result.compile_seconds:.1f} s loading or compiling the kernel)"
                                       if result.compile_seconds > 0.5 else "") + f"; surface signal in {signal_path}",
    ]
    if est.detected and est.depth is not None:
        lo, hi = est.depth_interval
        report += [
            f"estimated: depth {est.depth:.2f} (90 % interval {lo:.2f} .. {hi:.2f}), truth {depth}: "
            f"error {est.depth - depth:+.2f} grains; {'inside' if lo <= depth <= hi else 'OUTSIDE'} the interval",
            f"reflector: {est.reflector} (mass ratio {est.mass_ratio:.2f}, truth 0.5), SNR {est.snr:.3g}, "
            f"estimated in {est_seconds * 1e3:.0f} ms",
        ]
        if est.depth_powerlaw is not None:
            report.append(f"the paper's amplitude-only power law would say {est.depth_powerlaw:.1f} "
                          f"(error {est.depth_powerlaw - depth:+.1f} grains)")
    else:
        report.append("estimated: " + est.summary())
    if picture_path:
        report.append(f"picture: {picture_path}")
    return {"depth_true": depth, "vi": vi, "signal": str(signal_path), "estimate": est.to_dict(),
            "picture": str(picture_path) if picture_path else None, "report": report}
