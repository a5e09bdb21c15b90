#!/usr/bin/env python
"""One buried object seen through a kick and a striker, an ideal and a low-pass sensor: a figure from simulations.

    python examples/bench_effects_figure.py [--quick] [--out PICTURE.png]

The paper's chain (N = 1000 Hertz grains, a = 5657, g = 1) with five light grains (mass 0.5) at depth 300 is
simulated with :func:`minefinder.forward.simulate`, each run beside its pristine twin
(:func:`minefinder.forward.pristine_twin`: same chain without the object, same step and sensor), whose difference
is the echo. Row (a) changes the source: the paper's kick (grain 1 starts down at vᵢ = 0.1) against strikers of
mass 1 and 4 (``[impulse] striker_mass``, ``striker_speed``) carrying the kick's momentum m·vᵢ = 0.1 (speeds
0.1 and 0.025); the strikers feel their weight and stay on the chain. Row (b) keeps the kick and changes the
instrument (``[sensor] response``, ``delay``): an ideal velocity sensor, a 2nd-order Butterworth low-pass of
cutoff 2.5 cycles per time unit, and the same low-pass with a delay of 0.2 time units. The echo's onset (its
first crossing of 10 % of its largest excursion) and its leading peak (its first extremum) are those of
:func:`minefinder.echo.echo_features`; the script prints them and the numbers the README quotes.

Program units throughout (time 1.0102 ms, velocity ≈ 9.9 mm/s); velocity positive upward, shown divided by
vᵢ = 0.1. ``--quick`` writes a lower-resolution picture into a new temporary folder (the test suite's run; the
simulations and numbers are the same), so only a full run replaces ``docs/figures/bench_effects.png``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from minefinder import plotting  # noqa: E402
from minefinder.echo import echo_features  # noqa: E402
from minefinder.forward import pristine_twin, simulate  # noqa: E402
from minefinder.scene import paper_scene  # noqa: E402

VI = 0.1
DEPTH = 300
#: Recorded long enough for the object's echo and its ringing, well before the bottom's echo.
DURATION = 12.0
#: A grain below the surface, away from the striker's contact, where the pulses behind the front are seen.
TRAIN_GRAIN = 40
#: (label, [impulse] keys): each striker carries the kick's momentum (grain mass 1 times vᵢ).
SOURCES = (
    ("kick, grain 1 at vᵢ = 0.1", {}),
    ("striker, mass 1, speed 0.1", {"striker_mass": 1.0, "striker_speed": 0.1}),
    ("striker, mass 4, speed 0.025", {"striker_mass": 4.0, "striker_speed": 0.025}),
)
CUTOFF = 2.5
DELAY = 0.2
LOW_PASS = {"kind": "butterworth", "order": 2, "cutoff": CUTOFF}
#: (label, [sensor] keys) of the kick's record.
SENSORS = (
    ("ideal velocity sensor", {}),
    (f"Butterworth, order 2, cutoff {CUTOFF:g}", {"response": LOW_PASS}),
    (f"same, delay {DELAY:g}", {"response": LOW_PASS, "delay": DELAY}),
)
#: The echo is searched after the head wave has left the surface.
ECHO_SEARCH_FROM = 5.0
HEAD_WINDOW = (0.0, 0.8)
TRAIN_WINDOW = (0.6, 2.0)
ECHO_WINDOW = (9.0, 11.6)
#: A dip of the train grain's velocity counts when it stands this far (÷ vᵢ) below its neighbouring crests.
DIP_PROMINENCE = 0.02
COLORS = ("black", "tab:blue", "tab:orange")
STYLES = ("-", "-", "--")


def run(scene):
    """Surface record, the train grain's record, the echo and its features of ``scene`` (program units)."""
    res = simulate(scene)
    twin = pristine_twin(res)
    echo = res.v - twin.v
    return {"t": res.t, "surface": res.v, "train": res.traces[:, res.sensors.index(TRAIN_GRAIN)],
            "echo": echo, "features": echo_features(res.t, echo, t_min=ECHO_SEARCH_FROM)}


def simulations():
    """The records of row (a) (each source, ideal sensor) and of row (b) (the kick, each sensor)."""
    base = paper_scene(depth=DEPTH, velocity=VI).with_(sensor={"duration": DURATION, "grains": (1, TRAIN_GRAIN)})
    sources = [(label, run(base.with_(impulse=keys) if keys else base)) for label, keys in SOURCES]
    sensors = [(label, run(base.with_(sensor=keys) if keys else base)) for label, keys in SENSORS]
    return sources, sensors


def mark_echo(ax, rec, color):
    """The echo's onset (dotted line) and leading peak (open circle)."""
    f = rec["features"]
    ax.axvline(f.onset_time, color=color, ls=":", lw=0.9)
    ax.plot([f.peak_time], [f.peak_velocity / VI], "o", mfc="none", mec=color, ms=6)


def draw(sources, sensors):
    """The figure: row (a) the sources, row (b) the sensors; nothing is computed here but the drawing."""
    fig, ax = plt.subplot_mosaic([["a1", "a2", "a3"], ["b1", "b2", "b2"]], figsize=(13.0, 7.2),
                                 layout="constrained")
    ylabel = "velocity of grain 1 / vᵢ (up > 0)"
    echo_label = "echo at grain 1 / vᵢ\n(record − pristine twin)"
    for i, (label, rec) in enumerate(sources):
        kw = dict(color=COLORS[i], lw=0.9)
        ax["a1"].plot(rec["t"], rec["surface"] / VI, label=label, **kw)
        ax["a2"].plot(rec["t"], rec["train"] / VI, **kw)
        ax["a3"].plot(rec["t"], rec["echo"] / VI, **kw)
        mark_echo(ax["a3"], rec, COLORS[i])
    for i, (label, rec) in enumerate(sensors):
        kw = dict(color=COLORS[i], ls=STYLES[i], lw=0.9)
        ax["b1"].plot(rec["t"], rec["surface"] / VI, label=label, **kw)
        ax["b2"].plot(rec["t"], rec["echo"] / VI, **kw)
        mark_echo(ax["b2"], rec, COLORS[i])
    ax["b2"].plot([], [], "k:", lw=0.9, label="echo onset (10 % of its largest excursion)")
    ax["b2"].plot([], [], "ko", mfc="none", label="echo's leading peak (first extremum)")
    ax["a3"].plot([], [], "k:", lw=0.9, label="echo onset")
    ax["a3"].plot([], [], "ko", mfc="none", label="leading peak")

    titles = {
        "a1": f"(a1) source: surface record, object at {DEPTH}",
        "a2": f"(a2) grain {TRAIN_GRAIN}: one pulse or a train",
        "a3": "(a3) the echo of each source",
        "b1": "(b1) sensor (kick): the record's start",
        "b2": "(b2) the echo through each sensor",
    }
    for key, title in titles.items():
        ax[key].set_title(title, fontsize=9.5, loc="left")
        ax[key].set_xlabel(plotting.TIME_LABEL, fontsize=8.5)
        ax[key].axhline(0.0, color="0.8", lw=0.6, zorder=0)
    ax["a1"].set_ylabel(ylabel, fontsize=8.5)
    ax["a2"].set_ylabel(f"velocity of grain {TRAIN_GRAIN} / vᵢ", fontsize=8.5)
    ax["b1"].set_ylabel(ylabel, fontsize=8.5)
    for key in ("a3", "b2"):
        ax[key].set_ylabel(echo_label, fontsize=8.5)
        ax[key].set_xlim(*ECHO_WINDOW)
    ax["a1"].set_xlim(0.0, DURATION)
    ax["a2"].set_xlim(*TRAIN_WINDOW)
    ax["b1"].set_xlim(*HEAD_WINDOW)
    # one legend per row, beside the row's last panel, off the data
    handles, labels = ax["a1"].get_legend_handles_labels()
    extra = ax["a3"].get_legend_handles_labels()
    ax["a3"].legend(handles + extra[0], labels + extra[1], loc="upper left", bbox_to_anchor=(1.02, 1.0),
                    borderaxespad=0.0, fontsize=7.5)
    handles, labels = ax["b1"].get_legend_handles_labels()
    extra = ax["b2"].get_legend_handles_labels()
    ax["b2"].legend(handles + extra[0], labels + extra[1], loc="upper left", bbox_to_anchor=(1.02, 1.0),
                    borderaxespad=0.0, fontsize=7.5)
    return fig


def train_dips(rec):
    """The first two velocity minima (÷ vᵢ) of the train grain's record in the train window."""
    from scipy.signal import find_peaks

    inside = (rec["t"] >= TRAIN_WINDOW[0]) & (rec["t"] <= TRAIN_WINDOW[1])
    v = rec["train"][inside] / VI
    dips, _ = find_peaks(-v, prominence=DIP_PROMINENCE)
    return float(v[dips[0]]), float(v[dips[1]])


def summary(sources, sensors):
    """The numbers the README quotes, measured from the records (lines of text)."""
    kick = sources[0][1]["features"]
    lines = ["echo of five light grains (mass 0.5) at 300, onset / leading peak (time; velocity / vᵢ):"]
    for label, rec in sources + sensors[1:]:
        f = rec["features"]
        lines.append(f"  {label:<34} onset {f.onset_time:7.3f}   leading peak {f.peak_time:7.3f} "
                     f"{f.peak_velocity / VI:+.4f}   largest |echo| {f.max_abs / VI:.4f}")
    for label, rec in sources[1:]:
        f = rec["features"]
        lines.append(f"  {label}: onset {f.onset_time - kick.onset_time:+.3f}, leading peak "
                     f"{f.peak_time - kick.peak_time:+.3f} time units from the kick's; leading peak "
                     f"×{f.peak_velocity / kick.peak_velocity:.2f}")
    lp, lp_delay = sensors[1][1]["features"], sensors[2][1]["features"]
    lines.append(f"  low-pass: leading echo peak attenuated by {100 * (1 - lp.peak_velocity / kick.peak_velocity):.0f} %"
                 f" and {lp.peak_time - kick.peak_time:+.3f} time units later; largest excursion attenuated by "
                 f"{100 * (1 - lp.max_abs / kick.max_abs):.0f} %")
    lines.append(f"  low-pass with delay {DELAY:g}: onset {lp_delay.onset_time - kick.onset_time:+.3f}, leading peak "
                 f"{lp_delay.peak_time - kick.peak_time:+.3f} time units from the ideal sensor's")
    head = [rec["surface"][: rec["t"].searchsorted(HEAD_WINDOW[1])].min() / VI for _, rec in sensors]
    lines.append(f"  the kick's record starts at {head[0]:+.2f} vᵢ (ideal); through the low-pass its lowest value "
                 f"in t < {HEAD_WINDOW[1]:g} is {head[1]:+.2f} vᵢ")
    for label, rec in sources:
        first, second = train_dips(rec)
        lines.append(f"  {label}: at grain {TRAIN_GRAIN} the first two dips {first:+.3f}, {second:+.3f} vᵢ "
                     f"(second/first {second / first:.2f})")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a lower-resolution picture in a temporary folder")
    ap.add_argument("--out", type=Path, default=None,
                    help="picture to write (default: docs/figures/bench_effects.png for a full run, a new "
                         "temporary folder with --quick, so a quick run never overwrites the committed figure)")
    args = ap.parse_args(argv)
    if args.out is None:
        args.out = (Path(tempfile.mkdtemp(prefix="bench_effects-")) / "bench_effects.png" if args.quick
                    else Path(__file__).resolve().parents[1] / "docs" / "figures" / "bench_effects.png")
    t0 = time.perf_counter()
    sources, sensors = simulations()
    print("\n".join(summary(sources, sensors)))
    path = plotting.save_figure(draw(sources, sensors), args.out, dpi=60 if args.quick else 90)
    print(f"wrote {path} in {time.perf_counter() - t0:.1f} s ({path.stat().st_size / 1024:.0f} kB)")


if __name__ == "__main__":
    main()
