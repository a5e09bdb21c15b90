"""Measure how well a calibration table interpolates between its grid points (midpoint runs).

For a table (default: every shipped table), simulate fresh grid points half-way (geometrically) between the
table's depths, and between its vᵢ, with the table's own solver, step and feature code, and compare their
``peak_time`` and ``peak_velocity`` with the inversion's interpolant, :class:`minefinder.tables.model.TableModel`.
Time errors are converted to grains of depth with the local slope of the arrival time, ``d peak_time / d depth``;
``peak_velocity`` (v_r) errors are relative.

    python benchmarks/check_interpolation.py [TABLE.npz ...] [--n-jobs 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from minefinder.calibrate import CalibrationSpec, calibrate
from minefinder.tables.model import TableModel
from minefinder.tables import available_default_tables, load_table


def _features(model, V, D, k_tab):
    """Interpolated (peak_time, peak_velocity) at every (V, D) pair (arrays of one shape), mass index k_tab."""
    m = float(model.mass[k_tab])
    out = [model.features(float(v), np.asarray([d], dtype=float), np.asarray([m])) for v, d in zip(V.ravel(), D.ravel())]
    return (np.array([o[0][0] for o in out]).reshape(V.shape), np.array([o[1][0] for o in out]).reshape(V.shape))


def midpoints(grid, integer=False):
    g = np.asarray(grid, dtype=float)
    m = np.sqrt(g[:-1] * g[1:])
    if integer:
        m = np.unique(np.round(m).astype(int))
        m = m[~np.isin(m, np.asarray(grid))]
    return tuple(m.tolist())


def check(path: Path, n_jobs: int, masses=(0.25, 0.5, 4.0)) -> dict:
    table = load_table(path)
    spec = CalibrationSpec.from_toml_string(table.meta["spec"])
    imass = [int(np.argmin(np.abs(table.mass_ratio - m))) for m in masses]
    keep = dict(mass_ratios=tuple(float(table.mass_ratio[i]) for i in imass), dt=table.dt)
    d_mid = midpoints(table.depth, integer=True)
    v_mid = midpoints(table.vi)
    cases = {
        # depth midpoints at the grid's smallest, a middle and the largest vᵢ
        "depth": dataclasses.replace(spec, vi=(table.vi[0], table.vi[len(table.vi) // 2], table.vi[-1]),
                                     depths=d_mid, **keep),
        # vᵢ midpoints at a few grid depths
        "vi": dataclasses.replace(spec, vi=v_mid, depths=tuple(int(d) for d in table.depth[::4]), **keep),
    }
    report = {}
    model = TableModel(table)
    for name, sub in cases.items():
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            truth = calibrate(sub, Path(tmp) / "mid.npz", backend="loky" if n_jobs > 1 else "serial",
                              n_jobs=n_jobs, progress=False)
            seconds = time.perf_counter() - t0
        V, D = np.meshgrid(truth.vi, truth.depth, indexing="ij")
        worst = []
        for k_sub, k_tab in enumerate(imass):
            est = _features(model, V, D, k_tab)[0]
            # time units per grain of depth from the table's own (smooth) peak-time curve
            h = 0.5
            slope = (_features(model, V, np.minimum(D + h, table.depth[-1]), k_tab)[0]
                     - _features(model, V, np.maximum(D - h, table.depth[0]), k_tab)[0]) / (2 * h)
            err = (est - truth.peak_time[:, :, k_sub]) / slope
            worst.append(float(np.nanmax(np.abs(err))))
        report[f"{name}:peak_time"] = dict(zip([f"{table.mass_ratio[i]:g}" for i in imass], worst))
        rel = [float(np.nanmax(np.abs(_features(model, V, D, k_tab)[1]
                                      / truth.peak_velocity[:, :, k_sub] - 1))) for k_sub, k_tab in enumerate(imass)]
        report[f"{name}:peak_velocity"] = dict(zip([f"{table.mass_ratio[i]:g}" for i in imass], rel))
        report[f"{name}:runs"] = truth.grain_steps.size
        report[f"{name}:seconds"] = round(seconds, 1)
    return report


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tables", nargs="*", type=Path)
    ap.add_argument("--n-jobs", type=int, default=2)
    args = ap.parse_args()
    paths = args.tables or list(available_default_tables().values())
    for p in paths:
        print(p.name)
        for k, v in check(p, args.n_jobs).items():
            if isinstance(v, dict) and k.endswith("peak_velocity"):
                print(f"  {k:18s} max relative error by mass ratio:    "
                      + ", ".join(f"{m}: {e:.4f}" for m, e in v.items()))
            elif isinstance(v, dict):
                print(f"  {k:18s} max |error| in grains by mass ratio: "
                      + ", ".join(f"{m}: {e:.4f}" for m, e in v.items()))
            else:
                print(f"  {k:18s} {v}")


if __name__ == "__main__":
    main()
