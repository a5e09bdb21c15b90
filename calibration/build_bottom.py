"""Build the bottom-echo data of a shipped table's medium: ``bottom-n<exponent>.npz``.

A record's chain may have any length N (the tables are built on N = 1000). Its signal equals an unbounded
chain's up to the arrival of its own bottom echo (causality), and that echo is the difference
``v_N − v_∞``. For a geometric grid of chain lengths N (rigid wall under grain N) and every vᵢ of the table,
this script stores the echo's onset, leading-peak time and signed leading-peak velocity
(:func:`minefinder.echo.echo_features`, the tables' definition) and a template sampled like the tables'
(every 0.01 from 0.25 before the leading peak, 2 time units long). The inversion uses them to recognise a
bottom echo (:mod:`minefinder.inversion.bottom`); the chain length itself is then fitted with the simulator.

Usage (about 40 s per exponent on one core)::

    python calibration/build_bottom.py [EXPONENT ...]      # default: every shipped table
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
#: Longest record time covered (time units): the bottom echo of N = 3500 plus 3.
T_MAX = 76.0
#: Chain long enough that no wall echo reaches the top before T_MAX.
N_INF = 4600
#: Chain lengths of the bottom grid: geometric from 30 to 3500.
N_GRID = np.unique(np.round(np.geomspace(30, 3500, 34)).astype(int))
TEMPLATE_DT, TEMPLATE_PRE, TEMPLATE_LEN = 0.01, 0.25, 2.0
SAMPLE = 0.002


def _scene(table, vi, grains, duration):
    base = table.base_scene
    return base.with_(chain={"grains": int(grains)}, impulse={"velocity": float(vi)}, impurities=(),
                      sensor={"sample_interval": SAMPLE, "duration": float(duration), "grains": (1,)},
                      solver={"method": table.method, "dt": table.dt})


def _round_trip(table, grains):
    from minefinder.physics import equilibrium as eq

    ch = table.base_scene.chain
    masses = np.full(int(grains), ch.mass)
    loads = eq.contact_loads(masses, ch.gravity, ch.top_load)
    k = eq.contact_stiffness(loads, ch.exponent * ch.contact_coefficient, ch.exponent - 1.0)
    return 2.0 * float(eq.travel_time(k, masses)[-1])


def build(exponent: float) -> Path:
    from minefinder.echo import echo_features
    from minefinder.forward import simulate
    from minefinder.tables import load_default_table

    table = load_default_table(exponent)
    vis = np.asarray(table.vi, dtype=float)
    L = int(round(TEMPLATE_LEN / TEMPLATE_DT))
    shape = (vis.size, N_GRID.size)
    onset, peak_t, peak_v = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    tmpl = np.zeros(shape + (L,), dtype=np.float32)
    rt = np.array([_round_trip(table, n) for n in N_GRID])
    for a, vi in enumerate(vis):
        ref = simulate(_scene(table, vi, N_INF, T_MAX)).v
        for k, n in enumerate(N_GRID):
            dur = min(rt[k] * 1.05 + TEMPLATE_LEN + 1.0, T_MAX)
            run = simulate(_scene(table, vi, n, dur))
            echo = run.v - ref[: run.t.size]
            f = echo_features(run.t, echo, t_min=0.9 * rt[k])
            onset[a, k], peak_t[a, k], peak_v[a, k] = f.onset_time, f.peak_time, f.peak_velocity
            tq = f.peak_time - TEMPLATE_PRE + TEMPLATE_DT * np.arange(L)
            tmpl[a, k] = np.interp(tq, run.t, echo, right=0.0)
    path = HERE / f"bottom-n{exponent:g}.npz"
    np.savez_compressed(path, vi=vis, n_grid=N_GRID, round_trip=rt, onset=onset, peak_time=peak_t,
                        peak_velocity=peak_v, template=tmpl, template_dt=TEMPLATE_DT, template_pre=TEMPLATE_PRE,
                        exponent=float(exponent))
    return path


if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parent))
    from minefinder.tables import available_default_tables

    for x in [float(a) for a in sys.argv[1:]] or sorted(available_default_tables()):
        print(build(x), flush=True)
