"""Objects and bottoms below the calibration table's depths (its chain is 1000 grains, its depths 20–950).

The search covers every depth whose echo arrives within the record (:mod:`minefinder.inversion.reach`), the
bottom beyond the bottom data's longest chain too; records are made here with minefinder's own simulator.
The long sweep (chains of 1500–5000 grains, whole CLI processes, their CPU time printed) is ``slow``.
"""

from __future__ import annotations

import json
import os
import random
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from minefinder.forward import simulate
from minefinder.inversion import estimate_record
from minefinder.inversion.bottom import bottom_data
from minefinder.inversion.reach import DepthReach
from minefinder.physics.equilibrium import chain_travel_time
from minefinder.scene import Impurity, paper_scene
from minefinder.tables import load_default_table
from minefinder.tables.model import table_model

#: Warning codes that say a reported number may be off (a truth outside its interval is then allowed).
DOUBT = ("model_mismatch", "residual_near_object", "bottom_unresolved")


def _round_trip(grains):
    ch = paper_scene(depth=None).chain
    return 2.0 * chain_travel_time(np.full(grains, ch.mass), ch.contact_coefficient, ch.exponent, ch.gravity,
                                   ch.top_load)


def _record(objects, grains, vi=0.05):
    """A record of a ``grains``-grain paper chain holding ``objects``, ending 3 time units after its bottom's
    echo."""
    duration = float(_round_trip(grains)[-1]) + 3.0
    scene = paper_scene(depth=None, velocity=vi).with_(
        chain={"grains": int(grains)}, impurities=[Impurity(depth=d, count=5, mass=m) for d, m in objects],
        sensor={"duration": duration})
    res = simulate(scene)
    return np.asarray(res.t, float), np.asarray(res.v, float)


def _problems(d, objects, grains):
    """What is wrong with an estimate's dict ``d`` of a record of ``objects`` in a ``grains``-grain chain."""
    out = []
    # a warning that the answer may be wrong excuses the objects' reading (not the search's reach)
    doubt = any(c in DOUBT for c in d.get("warning_codes") or ())
    echoes = d["echoes"]
    if len(echoes) != len(objects) and not doubt:
        out.append(f"{len(echoes)} objects reported for {len(objects)}")
    for (depth, mass), e in zip(sorted(objects), echoes):
        lo, hi = e["depth_interval"]
        if abs(e["depth"] - depth) > 1.0 and not doubt:
            out.append(f"object at {depth} read at {e['depth']:.2f}")
        if not lo <= depth <= hi and not doubt:
            out.append(f"object at {depth} outside its interval [{lo:.2f}, {hi:.2f}]")
        if (e["reflector"] == "heavy") != (mass > 1) and not doubt:
            out.append(f"object at {depth} read as {e['reflector']}")
    b = d["bottom"]
    if b is None:
        out.append("no bottom")
    else:
        lo, hi = b["depth_interval"]
        if abs(b["depth"] - grains) > 3.0 or not lo <= grains <= hi:
            out.append(f"bottom {grains} read at {b['depth']:.2f} [{lo:.2f}, {hi:.2f}]")
    lo, hi = d["searched_depths"]
    if hi < grains - 30:
        out.append(f"searched only to {hi:.0f}")
    return out


def test_reach_extends_the_table_below_its_deepest_depth():
    model = table_model(load_default_table(2.5))
    reach = DepthReach(model, 102.0)
    vi = 0.05
    # the table's own features inside its depths, continuous across its deepest one
    for d, m in ((500.0, 0.5), (900.0, 2.0)):
        assert np.allclose(reach.features(vi, d, m), model.features(vi, d, m))
    T_in, A_in = reach.features(vi, 950.0, 2.0)
    T_out, A_out = reach.features(vi, 950.5, 2.0)
    assert 0 < T_out - T_in < 0.02 and abs(A_out / A_in - 1) < 0.01
    # arrivals follow the chain's own round trip far below the table (nonlinear lead of a few hundredths)
    T3000, _ = reach.features(vi, 3000.0, 2.0)
    assert 0.0 < T3000 - _round_trip(3000)[-1] < 0.15
    assert reach.deepest(vi) > 5000 and abs(reach.depth_at(vi, T3000, 2.0) - 3000.0) < 0.5


def test_first_guesses_over_the_table_are_the_same_from_a_kept_grid():
    """The guess's grid over the table's depths is kept per impulse: guesses for many echoes and more impulses
    than are kept match those of a fresh reach, and within the table they invert the table's own features."""
    model = table_model(load_default_table(2.5))
    reach = DepthReach(model, 40.0)
    cases = [(vi, d, m) for vi in (0.03, 0.05, 0.07, 0.09, 0.11, 0.05) for d, m in ((120.0, 0.5), (640.0, 2.0))]
    for vi, d, m in cases:
        T, A = model.features(vi, d, m)
        got = reach.guess(vi, float(T), float(A))
        assert got == DepthReach(model, 40.0).guess(vi, float(T), float(A))
        assert abs(got[0] - d) < 1.0 and abs(np.log(got[1] / m)) < 0.1


def test_bottom_data_continue_beyond_their_longest_chain():
    bd = bottom_data(load_default_table(2.5))
    assert bd.n_grid[-1] < 5000
    rt = _round_trip(10000)
    bd = bd.reaching(lambda n: float(np.interp(n, np.arange(1, rt.size + 1), rt)))
    T5000, A5000 = bd.features(0.05, 5000)
    T3500, A3500 = bd.features(0.05, 3500)
    assert T5000 - rt[4999] == pytest.approx(T3500 - rt[3499], abs=0.01)
    assert 0 < A5000 < A3500
    n, a = bd.wall_at(0.05, T5000)
    assert n == pytest.approx(5000, abs=1.0) and a == pytest.approx(A5000, rel=1e-3)


@pytest.fixture(scope="module")
def record_1500():
    return _record([(1200, 2.0)], 1500)


def test_heavy_object_below_the_table_and_the_bottom_of_a_1500_grain_chain(record_1500):
    """A heavy object at 1200 in a 1500-grain chain was never searched ("searched depths 20–950")."""
    rec = estimate_record(record_1500)
    d = rec.record
    assert _problems(d, [(1200, 2.0)], 1500) == []
    assert abs(d["echoes"][0]["depth"] - 1200) < 1.0
    assert d["echoes"][0]["depth_m"] > rec.mapping.depth_m(1100) > rec.mapping.depth_m(1000)    # metres beyond 1000 too
    assert d["searched_depths"][1] > 1450


@pytest.mark.slow
def test_fitted_medium_keeps_an_object_below_the_clutter_scan(record_1500):
    """The fitted medium's clutter scan stops at the table's depths: it has no verdict on a deeper echo."""
    rec = estimate_record(record_1500, medium_model="fit", refine_unexplained=False)
    d = rec.record
    assert _problems(d, [(1200, 2.0)], 1500) == []
    assert abs(d["echoes"][0]["depth"] - 1200) < 1.0
    assert d["echoes"][0]["depth_m"] > rec.mapping.depth_m(1100) > rec.mapping.depth_m(1000)    # metres beyond 1000 too
    assert d["searched_depths"][1] > 1450


def _cli_estimate(path):
    """``python -m minefinder estimate path --json`` in its own process: (its dict, its CPU seconds)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    out = subprocess.run([sys.executable, "-m", "minefinder", "estimate", str(path), "--json"], env=env,
                         capture_output=True, text=True, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return json.loads(out.stdout), cpu


def _cases(seed=19):
    """A light and a heavy object at seeded depths below the table in each chain, and objects whose last grain
    lies 20 grains above the bottom (their echoes inside the bottom's)."""
    rng = random.Random(seed)
    cases = []
    for grains in (1500, 3000, 5000):
        for mass in (0.5, 2.0):
            cases.append((grains, rng.randint(960, grains - 20 - 5), mass))
    return cases + [(1500, 1476, 2.0), (3000, 2976, 0.5)]


@pytest.mark.slow
@pytest.mark.parametrize("grains,depth,mass", _cases())
def test_long_chains_objects_anywhere_to_20_grains_above_the_bottom(tmp_path, grains, depth, mass):
    t, v = _record([(depth, mass)], grains)
    path = tmp_path / "rec.npz"
    np.savez(path, t=t, v=v)
    d, cpu = _cli_estimate(path)
    got = [(round(e["depth"], 2), round(e["mass_ratio"], 3)) for e in d["echoes"]]
    print(f"N = {grains}, object {mass} at {depth}: {got}, bottom {d['bottom'] and round(d['bottom']['depth'], 2)}"
          f", codes {d.get('warning_codes')}, estimate CPU {cpu:.1f} s")
    assert _problems(d, [(depth, mass)], grains) == []


@pytest.mark.slow
def test_pristine_3000_grain_chain_reports_no_object(tmp_path):
    t, v = _record([], 3000)
    path = tmp_path / "rec.npz"
    np.savez(path, t=t, v=v)
    d, cpu = _cli_estimate(path)
    print(f"N = 3000 pristine: estimate CPU {cpu:.1f} s")
    assert not d["detected"] and d["echoes"] == []
    assert _problems(d, [], 3000) == []
