"""Records of a line survey over two buried objects (depth 300 under the first probes, 620 under the last, one
pristine probe between), simulated once per session on a short chain (N = 700) with seeded noise."""

from pathlib import Path

import numpy as np
import pytest

from minefinder.forward import simulate
from minefinder.io import write_signal
from minefinder.scene import Impurity, paper_scene

GRAINS = 700
VI = 0.05
NOISE = 1e-5
#: Truth under each of the 12 probes of the line (None: pristine).
LINE = (300, 300, 300, 300, 300, None, 620, 620, 620, 620, 620, 620)
OPTIONS = {"vi": VI, "exponent": 2.5, "medium": "table"}


def _signals():
    out = {}
    for depth in sorted(set(LINE), key=lambda d: -1 if d is None else d):
        impurities = [] if depth is None else [Impurity(depth=depth, count=5, mass=0.5)]
        sc = paper_scene(depth=None, velocity=VI).with_(chain={"grains": GRAINS}, impurities=impurities,
                                                        sensor={"duration": 20.5})
        out[depth] = simulate(sc)
    return out


def write_line(folder: Path, indices) -> tuple[list[Path], Path]:
    """Record files and a positions CSV for the probes ``indices`` of :data:`LINE` (x = 0.5 m per probe)."""
    folder.mkdir(parents=True, exist_ok=True)
    sims = _signals()
    paths, lines = [], ["record,x,y"]
    for i in indices:
        r = sims[LINE[i]]
        v = r.v + np.random.default_rng(1000 + i).normal(0.0, NOISE, r.v.size)
        p = folder / f"probe{i:02d}.csv"
        write_signal(p, r.t, v)
        paths.append(p)
        lines.append(f"{p.name},{0.5 * i},0")
    positions = folder / "positions.csv"
    positions.write_text("\n".join(lines) + "\n")
    return paths, positions


@pytest.fixture(scope="session")
def line3(tmp_path_factory):
    """Three probes: over the object at 300, the pristine one, over the object at 620."""
    return write_line(tmp_path_factory.mktemp("line3"), (4, 5, 6))


@pytest.fixture(scope="session")
def line12(tmp_path_factory):
    return write_line(tmp_path_factory.mktemp("line12"), range(12))
