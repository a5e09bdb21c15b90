"""One Monte-Carlo trial of a detection study: a simulated record (seeded noise) and its full estimate.

A trial is named by its cell (depth and mass ratio of the buried object, or none: a pristine record) and its
index; its noise is drawn from a generator seeded by the study's seed, the cell and the index, so every trial is
the same on every backend and in every rerun, and adding trials keeps the earlier ones.
"""

from __future__ import annotations

import functools
import hashlib
import json
import time

import numpy as np

from ..base.errors import MinefinderError

#: A detection is a hit when one of its echoes lies within this many grains of the true depth.
HIT_TOLERANCE = 10.0


def trial_key(study: str, depth: int | None, mass: float | None, trial: int) -> str:
    """Key of one trial's result within a study (``study``: the digest of scene, noise, seed and options)."""
    text = json.dumps({"study": study, "depth": depth, "mass": None if mass is None else repr(float(mass)),
                       "trial": trial})
    return hashlib.sha256(text.encode()).hexdigest()


def trial_seed(seed: int, depth: int | None, mass: float | None, trial: int) -> np.random.SeedSequence:
    """The noise generator's seed of one trial (independent across cells and trials)."""
    cell = hashlib.sha256(json.dumps([depth, None if mass is None else repr(float(mass))]).encode()).digest()
    return np.random.SeedSequence([int(seed), int.from_bytes(cell[:8], "little"), int(trial)])


@functools.lru_cache(maxsize=8)
def _clean(scene_toml: str, depth: int | None, mass: float | None, count: int):
    """The noiseless record of a cell (cached in each worker: every trial of a cell shares it)."""
    from ..forward import simulate
    from ..scene.schema import Impurity, Scene

    scene = Scene.from_toml_string(scene_toml)
    impurities = [] if depth is None else [Impurity(depth=int(depth), count=count, mass=float(mass))]
    res = simulate(scene.with_(impurities=impurities))
    return res.t.copy(), res.v.copy()


def run_trial(scene_toml: str, depth: int | None, mass: float | None, trial: int, *, seed: int, noise: float,
              count: int, options: dict) -> dict:
    """Simulate one record of the cell, add seeded white noise of σ ``noise``, estimate it.

    Returns
    -------
    dict
        ``detected``, ``hit`` (an echo within :data:`HIT_TOLERANCE` grains of ``depth``), ``statistic`` (the
        scan's largest ``|z|``), ``threshold``, ``depth_estimate`` and ``depth_error`` of the echo nearest the
        truth (None without one), ``error`` (None or its one line) and ``seconds``.
    """
    from ..inversion import estimate_record
    from ..scene.schema import Scene

    start = time.perf_counter()
    out = {"depth": depth, "mass_ratio": mass, "trial": trial, "detected": False, "hit": False, "statistic": None,
           "threshold": None, "depth_estimate": None, "depth_error": None, "error": None}
    try:
        t, v = _clean(scene_toml, depth, mass, count)
        rng = np.random.default_rng(trial_seed(seed, depth, mass, trial))
        record = v + rng.normal(0.0, noise, v.size)
        medium = Scene.from_toml_string(scene_toml).with_(impurities=[])
        est = estimate_record((t, record), options.get("vi"), units=medium.units, medium=medium,
                              medium_model="table", noise=options.get("noise"), table=options.get("table"),
                              false_alarm=options["false_alarm"]).record
        depths = [e["depth"] for e in est.get("echoes") or [] if e.get("depth") is not None]
        out.update(detected=bool(est.get("detected")), statistic=est.get("detection_statistic"),
                   threshold=est.get("detection_threshold"))
        if depth is not None and depths:
            nearest = min(depths, key=lambda d: abs(d - depth))
            out.update(depth_estimate=nearest, depth_error=nearest - depth,
                       hit=out["detected"] and abs(nearest - depth) <= HIT_TOLERANCE)
    except MinefinderError as exc:
        out["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())[:400]}"
    out["seconds"] = time.perf_counter() - start
    return out
