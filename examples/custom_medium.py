#!/usr/bin/env python
"""Calibrate a medium of your own, then find an object buried in it.

    python examples/custom_medium.py [--quick] [--out custom_medium_output]

The shipped tables describe the founding paper's chain. A different column — here 400 grains with softer contacts
(a = 2000) pressed by a lid weighing 20 grains — echoes differently, so it needs its own table:

1. describe the medium as a base scene and the grid as a :class:`~minefinder.calibrate.CalibrationSpec`
   (the same fields as a ``minefinder calibrate --spec`` TOML file; the script writes that file too);
2. :func:`~minefinder.calibrate.calibrate` runs the sweep (all cores, checkpointed) and writes the table;
3. a synthetic field record at an off-grid depth and impulse is estimated with the new table — and, for
   contrast, with the paper's table, which knows nothing of this medium.

The equivalent command line::

    minefinder calibrate --spec custom_medium_output/spec.toml --out custom_medium_output/custom.npz
    minefinder estimate custom_medium_output/record.csv --vi 0.07 --table custom_medium_output/custom.npz

``--quick`` calibrates a coarser grid (6 depths, one mass ratio: 21 runs); the full grid (14 depths, light and
heavy reflectors: 129 runs) takes a few seconds more on 2 cores, the chain being short.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

from minefinder import plotting
from minefinder.calibrate import CalibrationSpec, calibrate
from minefinder.base.errors import MinefinderError
from minefinder.inversion import estimate
from minefinder.scene import Chain, Impurity, Scene, Sensor
from minefinder.io import write_signal
from minefinder.forward import simulate
from minefinder.tables import load_default_table


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="coarse grid, one mass ratio")
    ap.add_argument("--out", type=Path, default=Path("custom_medium_output"))
    ap.add_argument("--jobs", type=int, default=-1, help="calibration workers (-1: all cores)")
    args = ap.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    # 1. The medium: a shorter column of softer grains under a lid (program units).
    medium = Scene(chain=Chain(grains=400, contact_coefficient=2000.0, exponent=2.5, gravity=1.0, top_load=20.0))
    spec = CalibrationSpec(
        base_scene=medium,
        vi=(0.02, 0.05, 0.1),
        depths="20:390:6g" if args.quick else "20:390:14g",     # geometric: each octave weighs the same
        mass_ratios=(0.5,) if args.quick else (0.25, 0.5, 2.0),
        fit_depth_min=30, fit_depth_max=390,
    )
    (out / "spec.toml").write_text(spec.to_toml(), encoding="utf-8")
    print(f"calibrating {spec.n_runs} runs: vᵢ {spec.vi}, depths {spec.depths}, mass ratios {spec.mass_ratios}")

    # 2. The sweep. Every run shares one integrator step, so echoes (differences of two runs) are exact to far
    # below either run's error; checkpoints go to custom.npz.parts/ and `resume=True` finishes a killed sweep.
    table = calibrate(spec, out / "custom.npz", n_jobs=args.jobs, progress=False)
    f = table.fits
    print(f"table written in {time.perf_counter() - t0:.1f} s: α = {f['alpha']:.3f}, β = {f['beta']:.3f}, "
          f"α+β = {f['alpha_plus_beta']:.3f} [{f['alpha_plus_beta_ci'][0]:.3f}, {f['alpha_plus_beta_ci'][1]:.3f}]")
    plotting.save_figure(plotting.table_report(table), out / "table.png", dpi=70 if args.quick else 100)

    # 3. A field record: five light grains at an off-grid depth, an off-grid impulse, instrument noise.
    truth, vi, sigma = 213, 0.07, 1e-4
    scene = medium.with_(impurities=[Impurity(depth=truth, count=5, mass=0.5)], impulse={"velocity": vi},
                         sensor=Sensor(duration="auto"))
    res = simulate(scene)
    rng = np.random.default_rng(11)
    v = res.v + rng.normal(0.0, sigma, res.v.size)
    write_signal(out / "record.csv", res.t, v)

    est = estimate((res.t, v), vi, table=table)
    print(f"\ntruth: depth {truth}, mass ratio 0.5\nwith the medium's own table:\n  "
          + est.summary().replace("\n", "\n  "))
    fitted = est.curves["model"]() if est.echoes or est.bottom is not None else None
    plotting.save_figure(plotting.estimate_record_figure(res.t, v, est, fitted=fitted, truth=[truth]),
                         out / "estimate.png", dpi=70 if args.quick else 100)

    # The paper's table models a different chain (1000 grains, stiffer, no lid): its pristine response and
    # echo shapes do not fit this record, and its answer — if it gives one — is wrong.
    try:
        wrong = estimate((res.t, v), vi, table=load_default_table(2.5))
        print("with the paper's table (wrong medium):\n  " + wrong.summary().replace("\n", "\n  "))
    except MinefinderError as exc:
        print(f"with the paper's table (wrong medium): refused: {exc}")
    print(f"\nwrote {out}/spec.toml, custom.npz, table.png, record.csv, estimate.png in "
          f"{time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
