"""Cross-check against LAMMPS (slow; needs the ``lammps`` extra): the exported deck runs unchanged, and its surface
record agrees with minefinder's within 1 % of the echo's amplitude over the echo window, at a converged step.

Run: ``pip install '.[lammps]'`` then ``pytest -m slow tests/io/test_lammps_crosscheck.py``.
"""

from __future__ import annotations

import ctypes
import glob
import os
import sys

import numpy as np
import pytest

from minefinder.base.errors import SceneError
from minefinder.forward.model import ChainModel
from minefinder.forward.simulate import pristine_twin, simulate
from minefinder.io import read_signal
from minefinder.io.lammps_deck import DECK_NAME, lammps_deck
from minefinder.scene.schema import Scene
from tests.hostile.harness import run_inproc

pytestmark = pytest.mark.slow

DEPTH = 150
SCENE = {"chain": {"grains": 300}, "impurity": [{"depth": DEPTH, "count": 5, "mass": 0.5}],
         "impulse": {"velocity": 0.1}, "sensor": {"sample_interval": 0.002, "duration": "auto"}}
#: The agreement asked for: the largest difference over the echo window, relative to the echo's amplitude.
TOLERANCE = 0.01
#: The echo window opens this fraction of the linear round trip to the object before it (the onset is later).
WINDOW_LEAD = 0.9


def _lammps():
    """A LAMMPS instance of the ``lammps`` module, or a skip that says why there is none."""
    try:
        import lammps
    except ImportError:
        pytest.skip("the lammps Python module is absent: pip install '.[lammps]'")
    args = ["-nocite", "-log", "none", "-screen", "none"]
    try:
        return lammps.lammps(cmdargs=args)
    except OSError as first:
        # The wheel's library links the MPI runtime of the mpich wheel, which lands outside the loader's path.
        found = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmpi.so.[0-9]*")))
        if not found:
            pytest.skip(f"the lammps module cannot load its library ({first}); install its MPI runtime: "
                        "pip install 'lammps[mpi]'")
        ctypes.CDLL(found[0], mode=ctypes.RTLD_GLOBAL)
        return lammps.lammps(cmdargs=args)


def _scene(law: str) -> Scene:
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in SCENE.items()}
    if law == "dashpot":
        data["chain"]["damping"] = 0.5
    elif law == "viscoelastic":
        data["chain"].update(damping=5.0, damping_law="viscoelastic")
    elif law == "striker":
        data["impulse"] = {"striker_mass": 2.0, "striker_speed": 0.1}
    elif law == "layer":
        data["layer"] = [{"from": 100, "mass": 1.5, "contact_coefficient": 9000.0}]
    try:
        scene = Scene.from_dict(data)
    except SceneError as exc:
        what = {"striker": "striker", "layer": "[[layer]]"}.get(law, "chain.damping_law")
        pytest.skip(f"this scene schema has no {what} yet ({exc})")
    return scene.converted("si") if law == "elastic-si" else scene


def _run_deck(deck_path, record_path):
    lmp = _lammps()
    lmp.command(f"variable record index {record_path}")     # the deck's own line then keeps this value
    lmp.file(str(deck_path))
    lmp.close()
    return read_signal(record_path)


@pytest.fixture(scope="module")
def lammps_available():
    _lammps().close()


@pytest.mark.parametrize("law", ["elastic", "elastic-si", "dashpot", "viscoelastic", "striker", "layer"])
def test_lammps_record_agrees_with_minefinder(tmp_path, law, lammps_available):
    scene = _scene(law)
    (tmp_path / "scene.toml").write_text(scene.to_toml())
    r = run_inproc(["export", "lammps", "scene.toml", "-o", "deck"], tmp_path)
    assert r.rc == 0, r.describe()
    lmp_record = _run_deck(tmp_path / "deck" / DECK_NAME, tmp_path / "record.txt")

    fine = simulate(scene)
    reference = simulate(scene.with_(solver={"dt": fine.dt / 4}))   # converged: 4x below the automatic step
    echo = reference.v - pristine_twin(reference).v
    assert lmp_record.units == scene.units and len(lmp_record) == len(reference.t)
    np.testing.assert_allclose(lmp_record.t, reference.t, rtol=1e-12, atol=0)
    window = reference.t >= WINDOW_LEAD * 2.0 * ChainModel.from_scene(scene).travel_time()[DEPTH - 1]
    amplitude = float(np.max(np.abs(echo[window])))
    mismatch = float(np.max(np.abs(lmp_record.v - reference.v)[window])) / amplitude

    # the step is converged: halving it changes the LAMMPS record by less than the tolerance too
    half = lammps_deck(scene, dt=lammps_deck(scene).dt / 2)
    half.write(tmp_path / "half")
    lmp_half = _run_deck(tmp_path / "half" / DECK_NAME, tmp_path / "record-half.txt")
    mismatch_half = float(np.max(np.abs(lmp_half.v - reference.v)[window])) / amplitude
    print(f"\n{law}: echo amplitude {amplitude:.4g}, LAMMPS - minefinder over the echo window: "
          f"{100 * mismatch:.3g} % (dt = {lammps_deck(scene).dt:g}), {100 * mismatch_half:.3g} % at dt / 2")
    assert mismatch < TOLERANCE
    assert mismatch_half < TOLERANCE
    if law == "elastic":      # estimate reads the LAMMPS record as it reads minefinder's: the object is found
        from minefinder.inversion import estimate_record

        est = estimate_record(read_signal(tmp_path / "record.txt"), 0.1).estimate
        assert est.detected and est.depth_interval[0] - 1 <= DEPTH <= est.depth_interval[1] + 1
        assert abs(est.depth - DEPTH) <= 1


def _independent_record(scene, law, striker, t):
    """Grain 1's velocity by scipy's DOP853 on minefinder's contact law written out here: ``n·a·δ^(3/2)`` plus
    the damping (viscoelastic ``η·δ^½·dδ/dt`` with the total clipped at 0), gravity, the wall; displacements ``u``
    from the static overlaps (positive up); a striker is one more body above grain 1 at zero overlap."""
    from scipy.integrate import solve_ivp

    model = ChainModel.from_scene(scene)
    ch = scene.chain
    m, a, d0 = model.masses, model.contact_coefficients, model.overlaps
    w0 = np.zeros(m.size)
    if striker is not None:
        m, a, d0 = np.append(striker[0], m), np.append(striker[2], a), np.append(0.0, d0)
        w0 = np.append(-striker[1], w0)
    else:
        w0[0] = -scene.impulse.velocity
    n, eta = ch.exponent, ch.damping
    weight = np.zeros(m.size)
    if striker is not None:
        weight[0] = striker[0] * ch.gravity      # the chain's weight is carried by its static overlaps

    def rhs(_, y):
        u, w = y[: m.size], y[m.size:]
        below_u, below_w = np.append(u[1:], 0.0), np.append(w[1:], 0.0)
        delta = d0 + below_u - u
        rate = below_w - w
        closed = delta > 0
        dc = np.where(closed, delta, 0.0)
        f = n * a * dc ** (n - 1.0)
        if law == "viscoelastic":
            f = np.maximum(f + eta * np.sqrt(dc) * rate, 0.0)
        f = np.where(closed, f, 0.0)
        static = n * a * d0 ** (n - 1.0)
        change = f - static                       # the static forces balance gravity exactly
        acc = (change - np.append(0.0, change[:-1])) / m - weight / m
        return np.concatenate((w, acc))

    sol = solve_ivp(rhs, (0.0, float(t[-1])), np.concatenate((np.zeros(m.size), w0)), method="DOP853",
                    t_eval=t, rtol=1e-11, atol=1e-14)
    assert sol.success, sol.message
    return sol.y[m.size + (striker is not None)]


@pytest.mark.parametrize("case", ["viscoelastic", "striker", "viscoelastic-striker"])
def test_deck_damping_and_striker_agree_with_an_independent_integration(tmp_path, case, lammps_available):
    """The viscoelastic law and the striker are set on the scene by hand (their schema fields come separately):
    the deck's LAMMPS record matches an independent integration of the same law within 0.1 % of the source speed."""
    scene = Scene.from_dict({"chain": {"grains": 40, "damping": 20.0 if "viscoelastic" in case else 0.0},
                             "impurity": [{"depth": 20, "count": 3, "mass": 0.5}], "impulse": {"velocity": 0.1},
                             "sensor": {"sample_interval": 0.002, "duration": 2.0}})
    law = "viscoelastic" if "viscoelastic" in case else "dashpot"
    object.__setattr__(scene.chain, "damping_law", law)
    striker = None
    if "striker" in case:
        striker = (3.0, 0.1, 4000.0)
        for key, value in zip(("striker_mass", "striker_speed", "striker_contact_coefficient"), striker):
            object.__setattr__(scene.impulse, key, value)
    deck = lammps_deck(scene)
    deck.write(tmp_path / "deck")
    record = _run_deck(tmp_path / "deck" / DECK_NAME, tmp_path / "record.txt")
    expected = _independent_record(scene, law, striker, record.t)
    speed = 0.1
    mismatch = float(np.max(np.abs(record.v - expected))) / speed
    elastic = None
    if law == "viscoelastic":      # the damping matters: the record differs from the elastic chain's
        object.__setattr__(scene.chain, "damping_law", "dashpot")
        elastic = _independent_record(scene.with_(chain={"damping": 0.0}), "dashpot", striker, record.t)
        loss = float(np.max(np.abs(elastic - expected))) / speed
        assert loss > 20 * mismatch
    print(f"\n{case}: LAMMPS - independent integration: {100 * mismatch:.3g} % of the source speed"
          + ("" if elastic is None else f" (the damping itself changes the record by {100 * loss:.3g} %)"))
    assert mismatch < 1e-3
