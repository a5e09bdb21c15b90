"""A bench experiment in SI units, end to end: steel beads with a PTFE intruder.

A column of 1 mm steel beads on a steel plate (``examples/steel_ptfe.toml``), five PTFE beads buried inside,
tapped at the top at 0.2 mm/s; a laser vibrometer records the top bead's velocity at 2.5 MHz. We simulate the
record, add vibrometer noise, write it as an SI CSV, and estimate the intruder's depth with the shipped table of
the paper's medium, mapped onto steel by the exact scaling of the chain's dynamics (``--scene``).

The shipped tables model impurities that differ from the host in mass only; PTFE is also ~170× softer in
contact than steel, so the estimate's note reports the model mismatch (reduced χ² of the echo fit) and its mass
ratio is an effective one.

Run: ``python examples/steel_ptfe_si.py [--quick] [--out DIR]`` (the same steps as the shell commands
``minefinder simulate examples/steel_ptfe.toml --out steel.csv`` and
``minefinder estimate steel.csv --vi 2e-4 --units si --scene examples/steel_ptfe.toml --plot steel.png``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from minefinder.cli import run
from minefinder.scene import Scene
from minefinder.io import write_signal
from minefinder.forward import simulate

HERE = Path(__file__).resolve().parent


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a shallower intruder (shorter record)")
    ap.add_argument("--out", type=Path, default=Path("steel-ptfe"), help="output directory")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    scene = Scene.from_toml(HERE / "steel_ptfe.toml")
    if args.quick:
        scene = scene.with_(impurities=[scene.impurities[0].__class__(**{**scene.impurities[0].__dict__,
                                                                          "depth": 137})])
    truth = scene.impurities[0].depth
    ch = scene.chain
    print(f"steel beads: d = {ch.diameter * 1e3:g} mm, m = {ch.mass * 1e6:.3f} mg, a = {ch.contact_coefficient:.4g} "
          f"N/m^1.5; PTFE beads: m = {scene.impurities[0].mass * 1e6:.3f} mg (ratio "
          f"{scene.impurities[0].mass / ch.mass:.3f}), buried at bead {truth} "
          f"({scene.depth_in_metres(truth) * 1e3:.1f} mm below the top bead's centre)")
    scales = scene.scales()
    print(f"characteristic scales: overlap {scales.length * 1e9:.3g} nm, time {scales.time * 1e6:.3g} µs, "
          f"velocity {scales.velocity * 1e3:.3g} mm/s; tap vᵢ = {scene.impulse.velocity * 1e3:g} mm/s "
          f"= {scene.impulse.velocity / scales.velocity:.3g} √(gL) (the paper's 0.1 is 2.42)")

    res = simulate(scene)
    rng = np.random.default_rng(1)
    noise = 2e-7                                    # m/s, a vibrometer noise floor (0.1 % of the tap)
    v = res.v + rng.normal(0.0, noise, res.v.size)
    signal = args.out / "steel.csv"
    write_signal(signal, res.t, v, units="si", header_comment="steel column with PTFE intruder, simulated")
    print(f"simulated {res.t[-1] * 1e3:.3f} ms of the top bead ({res.t.size} samples, {res.wall_time:.3f} s)")

    scene_file = args.out / "scene.toml"
    scene_file.write_text(scene.to_toml(), encoding="utf-8")

    # 1. The shipped table of the paper's medium, mapped onto steel by the exact scaling: its impurities differ
    #    from the host in mass only, so it cannot describe PTFE's soft contacts.
    shipped = _estimate(signal, scene, scene_file, None, args.out / "steel-shipped-table.png")
    _report("shipped mass-only table", shipped, truth)

    # 2. A table of this medium: the steel column's dynamically similar twin in the paper's units, with PTFE's
    #    mass and contact ratios, calibrated in seconds.
    table_path = _calibrate(scene, args.out / "steel-ptfe-table.npz", quick=args.quick)
    est = _estimate(signal, scene, scene_file, table_path, args.out / "steel.png")
    _report("calibrated steel/PTFE table", est, truth)
    picture = args.out / "steel.png"
    print(f"picture: {picture}")
    return {"truth": truth, "estimate": est, "shipped": shipped, "picture": str(picture)}


def _calibrate(scene, out, *, quick):
    """Calibrate the medium of ``scene`` (its similar twin in program units) around its impurity."""
    from minefinder.calibrate import CalibrationSpec, calibrate

    imp = scene.impurities[0]
    a = scene.chain.contact_coefficient
    twin = scene.similar(mass=1.0, contact_coefficient=5657.0, gravity=1.0).pristine()
    vi = scene.impulse.velocity / scene.scales().velocity * twin.scales().velocity
    ratio = imp.mass / scene.chain.mass
    spec = CalibrationSpec(
        base_scene=twin, vi=(0.7 * vi, vi, 1.4 * vi),
        depths="20:950:10g" if quick else "20:950:24g", mass_ratios=(0.8 * ratio, ratio, 1.25 * ratio),
        contact_ratio=imp.contact_coefficient / a, host_contact_ratio=imp.host_contact_coefficient / a,
        fit_mass_ratio=ratio, reference_vi=vi)
    import time

    t0 = time.perf_counter()
    calibrate(spec, out, backend="serial", n_jobs=1, progress=False)
    print(f"calibrated {spec.n_runs} runs of the steel/PTFE medium in {time.perf_counter() - t0:.1f} s -> {out}")
    return out


def _estimate(signal, scene, scene_file, table, picture):
    import contextlib
    import io

    args = ["estimate", str(signal), "--vi", repr(scene.impulse.velocity), "--units", "si", "--scene",
            str(scene_file), "--json", "--plot", str(picture)]
    if table is not None:
        args += ["--table", str(table)]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = run(args)
    if rc != 0:
        raise SystemExit(rc)
    return json.loads(buf.getvalue())


def _report(label, est, truth):
    if not est["detected"] or est["depth"] is None:
        print(f"{label}: no depth ({est['message']})")
        return
    lo, hi = est["depth_interval"]
    print(f"{label}: bead {est['depth']:.2f} (90 % interval {lo:.2f} .. {hi:.2f}), truth {truth}, "
          f"{'inside' if lo <= truth <= hi else 'OUTSIDE'}; {est['depth_m'] * 1e3:.2f} mm below the top; "
          f"{est['reflector']} reflector, mass ratio {est['mass_ratio']:.3f}, SNR {est['snr']:.3g}")
    if est["message"]:
        print(f"  note: {est['message']}")


if __name__ == "__main__":
    main()
