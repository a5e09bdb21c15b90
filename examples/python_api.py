#!/usr/bin/env python
"""A notebook-style tour of minefinder's Python API: scene → simulate → echo → record → estimate → plot.

    python examples/python_api.py [--quick] [--out python_api_output]

Each ``# %%`` cell runs on its own in Jupyter or VS Code; as a script it writes its pictures and the record into
``--out``. Program units throughout (length 1e-5 m, mass 2.36e-5 kg, time 1.0102 ms: g = 1). ``--quick`` skips
the per-grain leading peaks and the snapshots (the tour is a few seconds either way).
"""

# %% Setup: a headless backend, so the script runs anywhere (in a notebook, leave it out)
from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from minefinder import plotting
from minefinder.inversion import estimate
from minefinder.tables.model import table_model
from minefinder.scene import Impurity, paper_scene
from minefinder.io import read_signal, write_signal
from minefinder.echo import echo_features
from minefinder.forward import pristine_twin, simulate
from minefinder.tables import load_default_table

ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
ap.add_argument("--quick", action="store_true")
ap.add_argument("--out", type=Path, default=Path("python_api_output"))
args, _ = ap.parse_known_args()      # parse_known_args: Jupyter passes its own arguments
OUT = args.out
OUT.mkdir(parents=True, exist_ok=True)

# %% 1. A scene: the paper's chain (N = 1000 Hertz grains, a = 5657, g = 1) with a buried light object
# paper_scene puts five grains of mass 0.5 at `depth`; with_ replaces sections or fields of a frozen scene.
TRUE_DEPTH, VI = 437, 0.07             # off the calibration grid on purpose (its vᵢ include 0.05 and 0.1)
scene = paper_scene(depth=TRUE_DEPTH, velocity=VI).with_(
    sensor={"grains": (1, 2), "duration": "auto"},           # "auto": stop once the impurity's echo is in
    impurities=[Impurity(depth=TRUE_DEPTH, count=5, mass=0.5)],
)
print(scene.to_toml())                 # the same scene as a TOML file for `minefinder simulate`

# %% 2. Simulate
res = simulate(scene, leading_peaks=not args.quick, snapshots=None if args.quick else 0.5)
print(f"{res.t.size} samples to t = {res.t[-1]:.2f} with {res.method}, dt = {res.dt:.4g}, "
      f"{res.grain_steps:.3g} grain-steps in {res.wall_time:.2f} s")
# res.v is grain 1 (positive upward; it starts at -vᵢ), res.trace(2) is grain 2
assert res.v[0] == -VI

# %% 3. The echo: subtract the pristine chain's signal (same method and step, so integrator errors cancel)
twin = pristine_twin(res)
echo = res.v - twin.v
feats = echo_features(res.t, echo)
print(f"echo onset t = {feats.onset_time:.3f}; leading peak v_r = {feats.peak_velocity:+.4e} at "
      f"t = {feats.peak_time:.4f} ({'light' if feats.polarity < 0 else 'heavy'} reflector)")
if res.leading_peak is not None:
    d = np.arange(1, res.leading_peak.size + 1)
    print(f"down-going leading peak v(d)/vᵢ: {res.leading_peak[99] / VI:.3f} at d = 100, "
          f"{res.leading_peak[TRUE_DEPTH - 1] / VI:.3f} at the impurity")

# %% 4. A noisy record, written and read back like a measurement
rng = np.random.default_rng(7)
sigma = 2e-4
noisy = res.v + rng.normal(0.0, sigma, res.v.size)
record = OUT / "record.csv"
write_signal(record, res.t, noisy)     # atomic; header t,v
sig = read_signal(record)              # validated: uniform times, finite numbers
print(sig)

# %% 5. Estimate depth, mass ratio and reflector type against the shipped Hertz table
table = load_default_table(2.5)
est = estimate(sig, VI, table=table)   # noise σ estimated from the record; pass noise=sigma if known
print(est.summary())
print(json.dumps({k: est.to_dict()[k] for k in ("detected", "depth", "depth_interval", "mass_ratio", "snr")},
                 indent=1))
lo, hi = est.depth_interval
print(f"truth {TRUE_DEPTH}: {'inside' if lo <= TRUE_DEPTH <= hi else 'OUTSIDE'} the 90 % interval "
      f"[{lo:.2f}, {hi:.2f}]")

# %% 6. Pictures: the estimate's figure, or single panels on your own axes. Plotting draws what it is handed:
# the estimate carries its own pristine response; its fitted model is simulated here, on request.
fig = plotting.estimate_record_figure(sig.t, sig.v, est, fitted=est.curves["model"](), truth=[TRUE_DEPTH])
plotting.save_figure(fig, OUT / "report.png")

model = table_model(table)            # the table's interpolants: pristine response, echo shapes, features
p, p_err = model.pristine(VI, sig.t)
fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
plotting.plot_echo(sig.t, sig.v - p, estimate=est, model=model, truth=TRUE_DEPTH, ax=a)
plotting.plot_posterior(est, truth=TRUE_DEPTH, ax=b)
plotting.save_figure(fig, OUT / "echo_and_posterior.png")

if res.snapshot_v is not None:
    ax = plotting.plot_snapshots(res.snapshot_times, res.snapshot_v, times=[2, 6, 10, 14], downward=True,
                                 impurities=[(TRUE_DEPTH, TRUE_DEPTH + 4)])
    plotting.save_figure(ax.figure, OUT / "snapshots.png")

# %% 7. The table behind the estimate: the paper's power laws, and why minefinder does not invert with them
f = table.fits
print(f"table n = {table.exponent:g}: α = {f['alpha']:.3f}, β = {f['beta']:.3f}, α+β = {f['alpha_plus_beta']:.3f} "
      f"(paper 0.250, 0.167, 0.417); the amplitude-only power law puts this record at depth "
      f"{est.depth_powerlaw:.0f}, the full inversion at {est.depth:.1f}")
if not args.quick:
    plotting.save_figure(plotting.table_report(table), OUT / "table.png")
print(f"pictures and record in {OUT}/")
