"""Records mixing several bench effects at once, read by the default ``estimate`` with no scene: a striker's
source, a layer of other grain mass and stiffness below a drawn grain, and white noise on the echo.

Each record of the family is drawn at random (seeded): a striker of mass 0.25–8 grain masses (log-uniform) at
0.03–0.1, a layer from grain 200–900 with a mass ×0.7–2 and a stiffness ×0.5–2, white noise of σ = the echo's
peak / SNR with SNR 10–40 (the echo measured on a chain too long for the wall's echo to return within the
record), and one 5-grain object at 50–970 (30 grains or more from the interface), light or
heavy against the grains around it (mass ×0.5 or ×2 of the host's or the layer's); the pristine records carry
no object, their SNR taken on the interface's echo. Every record is recorded until the wall's echo has
returned, so the interface is always in it.

A record is read right when each object is within 1 grain of its depth and its 90 % interval covers it, the
interface lies within 2 grains of its grain, and a pristine record reports no object. Otherwise the estimate
must carry a severity-"warning" whose code names the effect it could not resolve (:data:`EFFECT_CODES`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pytest

from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.inversion.codes import WARNING_CODES
from minefinder.scene import Impulse, Impurity, Layer, paper_scene

SEED = 2112
GRAINS = 1000
OBJECT_RECORDS, PRISTINE_RECORDS = 8, 2
#: Objects stay this far from the interface (grains): nearer, their echoes and the interface's overlap.
APART = 30
#: Grains of the chain on which the echo whose peak sets the noise is measured: its wall's echo returns after
#: the record's end (the layers' slowest, ×2 mass and ×0.5 stiffness, is 2× slower than the host).
LONG_GRAINS = 2200
#: Warning codes that name the effect a record could not resolve, and that effect.
EFFECT_CODES = {"source_unresolved": "striker", "interface_suspected": "layer", "head_wave_misfit": "medium",
                "noise_floor": "noise"}
assert all(WARNING_CODES[code].severity == "warning" for code in EFFECT_CODES)


def _draw(k):
    """The parameters of record ``k`` (a dict); records ``OBJECT_RECORDS`` and later are pristine."""
    rng = np.random.default_rng([SEED, k])
    p = dict(striker_mass=float(math.exp(rng.uniform(math.log(0.25), math.log(8.0)))),
             speed=float(rng.uniform(0.03, 0.1)), start=int(rng.integers(200, 901)),
             layer_mass=float(rng.uniform(0.7, 2.0)), layer_stiffness=float(rng.uniform(0.5, 2.0)),
             snr=float(rng.uniform(10.0, 40.0)), noise_seed=int(rng.integers(2**31)), depth=None, mass=None)
    if k < OBJECT_RECORDS:
        while True:
            depth = int(rng.integers(50, GRAINS - 29))
            if abs(depth - p["start"]) >= APART and abs(depth + 4 - p["start"]) >= APART:
                break
        host = p["layer_mass"] if depth >= p["start"] else 1.0
        p.update(depth=depth, mass=(0.5 if k % 2 == 0 else 2.0) * host)
    return p


def _scene(p, *, layer=True, objects=True):
    base = paper_scene(depth=None, velocity=p["speed"])
    sc = replace(base, impulse=Impulse(striker_mass=p["striker_mass"], striker_speed=p["speed"]))
    if layer:
        sc = replace(sc, layers=(Layer(start=p["start"], mass=p["layer_mass"],
                                       contact_coefficient=base.chain.contact_coefficient * p["layer_stiffness"]),))
    if objects and p["depth"] is not None:
        sc = sc.with_(impurities=[Impurity(depth=p["depth"], count=5, mass=p["mass"])])
    return sc


@functools.lru_cache(maxsize=None)
def _record(k):
    """``(t, v, parameters)`` of record ``k``: noiseless record plus white noise of σ = echo peak / SNR."""
    p = _draw(k)
    # the record runs until the wall's echo of the object-free chain has returned
    clean = simulate(_scene(p, objects=False))
    sensor = {"duration": float(clean.t[-1])}
    r = simulate(_scene(p).with_(sensor=sensor)) if p["depth"] is not None else clean
    # the echo (the object's; a pristine record's: the interface's) on a chain too long for the wall's echo to
    # return within the record: the wall's echo, shifted by the object or the layer, is no part of it
    long = {"grains": LONG_GRAINS}
    if p["depth"] is not None:
        echo = simulate(_scene(p).with_(chain=long, sensor=sensor)).v - \
            simulate(_scene(p, objects=False).with_(chain=long, sensor=sensor)).v
    else:
        echo = simulate(_scene(p).with_(chain=long, sensor=sensor)).v - \
            simulate(_scene(p, layer=False).with_(chain=long, sensor=sensor)).v
    sigma = float(np.max(np.abs(echo))) / p["snr"]
    v = r.v + np.random.default_rng(p["noise_seed"]).normal(0.0, sigma, r.v.size)
    return r.t, v, dict(p, sigma=sigma)


def _reading(est, p):
    """``(outcome, what was read)``: outcome "right", "warned" (an effect-naming warning) or "wrong"."""
    found = sorted(est.echoes, key=lambda e: e.depth)
    def shown(items):
        return [(round(x.depth, 2), tuple(round(y, 2) for y in x.depth_interval)) for x in items]

    words = [f"objects {shown(found)}", f"interfaces {shown(est.interfaces)}",
             f"source {est.source and round(est.source['mass_ratio'], 3)}",
             f"codes {sorted({w.code for w in est.warnings if hasattr(w, 'code')})}"]
    if p["depth"] is None:
        objects_right = not est.detected
    else:
        objects_right = len(found) == 1 and abs(found[0].depth - p["depth"]) <= 1.0 and \
            found[0].depth_interval[0] <= p["depth"] <= found[0].depth_interval[1]
    interface_right = len(est.interfaces) == 1 and abs(est.interfaces[0].depth - p["start"]) <= 2.0
    if objects_right and interface_right:
        return "right", "; ".join(words)
    named = [c for c in (getattr(w, "code", None) for w in est.warnings) if c in EFFECT_CODES]
    return ("warned" if named else "wrong"), "; ".join(words)


#: Records read wrongly with no warning naming an effect, each with what was read (strict: a fix turns them
#: into failures to be moved back into the family). Record 2 with a kick in place of its striker, under the same
#: noise, fits its interface's echo as an object of reduced χ² 11.6, below the level at which an interface is
#: tried (interface.SCREEN_RCHI2 = 100); noiseless, with its striker, the interface is tried (χ² 3516) and
#: rejected: both ways the interface is read as a train of objects.
KNOWN_WRONG: dict[int, str] = {
    0: "striker 0.33, layer at 722 (mass x1.57, stiffness x0.63), light object at 247: the object read right, the "
       "interface read as an object at 721.8 and phantoms at 1091-1139 (below the 1000-grain chain), no interface; "
       "no warning names the layer (depth_unexplained, fit_unconverged, residual_near_object)",
    1: "striker 5.2, layer at 832 (x0.74, x1.71), heavy object at 188: the object read right, the interface read as "
       "objects at 836, 850, 856, 877 and 886, no interface; no warning names the layer (bottom_unresolved, "
       "fit_unconverged, residual_near_object)",
    2: "striker 0.88, layer at 745 (x1.88, x0.90), light object at 664: the object read right, the interface read "
       "as objects at 745.7, 756.6, ..., 795.0 (objects_limit), no interface; no warning names the layer",
    3: "striker 0.26, layer at 283 (x0.79, x1.77), heavy object at 641 below it: the interface read as objects at "
       "282.9 and 288.9, the object missed (phantoms at 542.8, 559.7, 790.9, 808.0), no interface; no warning names "
       "the layer (depth_unexplained, fit_unconverged, residual_near_object)",
    4: "striker 6.2, layer at 449 (x1.73, x0.59), light object at 267: the object read right, the interface read as "
       "objects at 417.4, 440.1, 449.3, 469.2, 487.4, 517.8, no interface; no warning names the layer "
       "(fit_unconverged, residual_near_object)",
    5: "striker 0.86, layer at 373 (x1.06, x1.54), heavy object at 716 below it: the interface read as objects at "
       "373.4, 379.4, ..., 420.7 (objects_limit), the object missed, no interface; no warning names the layer",
    6: "striker 5.1, layer at 591 (x1.87, x1.89), light object at 419: the object and the interface (589.7) read "
       "right, but phantom objects at 571.5 and 588.9 beside the interface and at 1110-1166 (below the chain) are "
       "reported too; no warning names the layer (bottom_unresolved, depth_unexplained, residual_near_object)",
    7: "striker 2.1, layer at 228 (x0.70, x0.59), heavy object at 294 below it: the interface read right (228.1), "
       "the object at 289.2 [281.4, 296.9] (covered, 4.8 grains off) with phantoms at 565, 634, 650, 919 and 933; "
       "no warning names the layer (bottom_unresolved, fit_unconverged, residual_near_object)",
    8: "pristine, striker 4.6, layer at 767 (x0.81, x1.93): no object reported, but no interface either; no warning "
       "names the layer (depth_unexplained, fit_unconverged, residual_near_object)",
}


def _cases():
    return [pytest.param(k, marks=[pytest.mark.xfail(strict=True, reason=KNOWN_WRONG[k])] if k in KNOWN_WRONG else [],
                         id=f"record{k}") for k in range(OBJECT_RECORDS + PRISTINE_RECORDS)]


def test_the_family_mixes_the_ranges_it_names():
    ps = [_draw(k) for k in range(OBJECT_RECORDS + PRISTINE_RECORDS)]
    objects = [p for p in ps if p["depth"] is not None]
    assert len(objects) == OBJECT_RECORDS and len(ps) - len(objects) == PRISTINE_RECORDS >= 2
    assert {p["mass"] < (p["layer_mass"] if p["depth"] >= p["start"] else 1.0) for p in objects} == {True, False}
    for p in ps:
        assert 0.25 <= p["striker_mass"] <= 8 and 200 <= p["start"] <= 900 and 10 <= p["snr"] <= 40
        assert 0.7 <= p["layer_mass"] <= 2 and 0.5 <= p["layer_stiffness"] <= 2
    for p in objects:
        assert 50 <= p["depth"] <= GRAINS - 30 and abs(p["depth"] - p["start"]) >= APART


@pytest.mark.slow
@pytest.mark.parametrize("k", _cases())
def test_a_record_mixing_a_striker_a_layer_and_noise(k):
    t, v, p = _record(k)
    est = estimate((t, v), None)
    outcome, read = _reading(est, p)
    shown = {key: (round(x, 4) if isinstance(x, float) else x) for key, x in p.items() if key != "noise_seed"}
    print(f"\nrecord {k}: {outcome}: {shown}: {read}")
    assert outcome in ("right", "warned"), f"{shown}: {read}"
