"""From a bench recording (WAV) to a depth with its interval.

A lab setup records the top grain's velocity with a sensor (a vibrometer or a geophone) into a sound card or a
digitiser: a WAV file of PCM samples, in volts up to a gain, with a DC offset, and started some time before the
tap. ``minefinder estimate`` reads such a record directly:

    minefinder estimate bench.wav --scale 0.25 --trigger auto --vi 0.1 --json

``--scale`` is the sensor's velocity per full scale (per volt for a CSV export), ``--trigger auto`` finds the
tap (the first sample at the impulse's level, against the pre-trigger noise), removes the offset measured
before it and puts t = 0 there.

With ``--quick`` (and by default) this example first *makes* such a recording from a simulation: the paper's
chain with five light grains buried at a random-looking depth, white noise, 1000 samples before the tap, an
offset of 30 mV and a gain of 4 V per unit velocity, written as 16-bit PCM at 500 samples per program time
unit. Give ``--wav FILE --scale S`` to read your own recording instead (program units; the sample rate of the
file is then samples per program time unit).

Run: ``python examples/lab_record.py [--quick] [--out DIR] [--wav FILE --scale S --vi V]``
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
from pathlib import Path

import numpy as np
from scipy.io import wavfile

from minefinder.cli import run

VI = 0.1             # the tap: grain 1 starts down at this speed (program units)
SIGMA = 1e-4         # the sensor's white noise, velocity units
VOLTS_PER_UNIT = 4.0  # the sensor's gain: 0.1 velocity units read 0.4 V (full scale 1 V)
OFFSET_V = 0.03      # its DC offset
PRE = 1000           # samples recorded before the tap


def make_recording(path: Path, depth: int, seed: int) -> None:
    """Simulate the paper's chain and write the top grain's velocity the way a sound card would."""
    from minefinder.scene import paper_scene
    from minefinder.forward import simulate

    res = simulate(paper_scene(depth=depth, velocity=VI))
    rng = np.random.default_rng(seed)
    v = np.concatenate([np.zeros(PRE), res.v]) + rng.normal(0.0, SIGMA, PRE + res.v.size)
    volts = v * VOLTS_PER_UNIT + OFFSET_V
    rate = round(1.0 / float(res.t[1] - res.t[0]))          # 500 samples per program time unit
    pcm = np.clip(np.rint(volts * 32768), -32768, 32767).astype(np.int16)
    wavfile.write(path, rate, pcm)
    print(f"made {path}: {pcm.size} samples of 16-bit PCM at {rate} per time unit, {PRE} before the tap, "
          f"offset {OFFSET_V * 1e3:g} mV, {VOLTS_PER_UNIT:g} V per unit velocity, noise σ {SIGMA:g}")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a shallower object (shorter record)")
    ap.add_argument("--out", type=Path, default=Path("lab_record_output"), help="output directory")
    ap.add_argument("--wav", type=Path, default=None, help="your own recording instead of a simulated one")
    ap.add_argument("--scale", type=float, default=1.0 / VOLTS_PER_UNIT,
                    help="velocity per full scale of the WAV (default: the simulated sensor's)")
    ap.add_argument("--vi", type=float, default=VI, help="the tap's impulse velocity (program units)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    truth = None
    wav = args.wav
    if wav is None:
        truth = 283 if args.quick else 611
        wav = args.out / "bench.wav"
        make_recording(wav, truth, seed=5)

    argv = ["estimate", str(wav), "--vi", str(args.vi), "--scale", str(args.scale), "--trigger", "auto", "--json",
            "--plot", str(args.out / "estimate.png")]
    print("$ minefinder " + " ".join(argv))
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = run(argv)            # the trigger line goes to stderr, as on the command line
    if code != 0:
        raise SystemExit(code)
    rec = json.loads(stdout.getvalue())
    lo, hi = rec["depth_interval"]
    line = f"depth {rec['depth']:.2f} grains (90 % interval {lo:.2f} .. {hi:.2f}), {rec['reflector']} reflector"
    if truth is not None:
        inside = "inside" if lo <= truth <= hi else "OUTSIDE"
        line += f"; truth {truth}: error {rec['depth'] - truth:+.2f} grains, {inside} the interval"
    print(line)
    print(f"picture: {args.out / 'estimate.png'}")
    return rec


if __name__ == "__main__":
    main()
