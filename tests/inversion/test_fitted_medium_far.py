"""The stated false-alarm rate in a fitted medium (the CLI's default ``medium="fit"``): noisy pristine records of
media a × 0.9–1.1, a third of them damped, report no more objects than the rate allows; and one chain with one
object reads that object, and only it, under every noise draw."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from minefinder.forward.simulate import simulate
from minefinder.inversion import estimate
from minefinder.inversion.detection import FALSE_ALARM
from minefinder.scene import paper_scene

A = 5657.0                         # the paper's contact coefficient
VI_RANGE = (0.005, 0.2)            # the shipped tables' calibrated impulse velocities
GAMMA_5, GAMMA_20 = 0.19723, 0.94048     # 5 % and 20 % leading-peak loss over 500 grains at vᵢ = 0.1
#: Records of the false-alarm family, the seed of the first and their chain length: 300 grains keep the whole
#: chain, its bottom's echo included, in a record a third as long as the paper's 1000 (the same failure, objects
#: fitted to an integer-length bottom's residual, read 4 of 6 such pristine records at σ = 8e-5 before).
PRISTINE_RECORDS, PRISTINE_SEED, PRISTINE_GRAINS = 100, 1900, 300


def pristine_record(k: int):
    """Record ``k`` of the false-alarm family and its medium: ``(t, v, vi, medium)``.

    The whole :data:`PRISTINE_GRAINS`-grain chain (the automatic duration holds the bottom's echo) of stiffness a × U(0.9, 1.1),
    ``vi`` log-uniform over the tables' range, every third record damped (γ uniform between a 5 % and a 20 %
    leading-peak loss over 500 grains at vᵢ = 0.1: a dashpot the head-wave fit resolves), and white noise of
    σ = vᵢ × log-uniform(1e-4, 1e-3) (1e-5–1e-4 at vᵢ = 0.1). Everything is drawn from ``default_rng(1900 + k)``.
    """
    rng = np.random.default_rng(PRISTINE_SEED + k)
    vi = math.exp(rng.uniform(*np.log(VI_RANGE)))
    factor = rng.uniform(0.9, 1.1)
    damping = rng.uniform(GAMMA_5, GAMMA_20) if k % 3 == 0 else 0.0
    sigma = vi * math.exp(rng.uniform(math.log(1e-4), math.log(1e-3)))
    sc = paper_scene(depth=None, velocity=vi, grains=PRISTINE_GRAINS, contact_coefficient=A * factor,
                     damping=damping)
    if damping:
        sc = sc.with_(solver={"method": "srkn4", "dt": 5e-4})
    r = simulate(sc)
    v = r.v + sigma * rng.standard_normal(r.v.size)
    return r.t, v, vi, dict(vi=vi, factor=factor, damping=damping, sigma=sigma)


def reading(record) -> dict:
    """The fitted-medium estimate of ``(t, v, vi, medium)`` as plain data (picklable across processes): the
    reported objects ``(depth, reflector, mass ratio, depth interval)``, the bottom's depth interval, the warning
    codes, or the error it exited with."""
    from minefinder.base.errors import MinefinderError
    from minefinder.inversion.runcache import limited_threads

    t, v, vi, medium = record
    start = time.perf_counter()
    out = dict(medium)
    try:
        with limited_threads(1):        # two such workers already fill the two cores
            est = estimate((t, v), vi, medium="fit")
    except MinefinderError as e:
        out.update(error=f"{type(e).__name__}: {e}", objects=[], codes=[])
    else:
        bottom = None if est.bottom is None else tuple(round(x, 2) for x in est.bottom.depth_interval)
        out.update(error=None, codes=list(est.warning_codes), bottom=bottom,
                   objects=[(round(e.depth, 2), e.reflector, round(e.mass_ratio, 3),
                             tuple(round(x, 2) for x in e.depth_interval)) for e in est.echoes]
                   if est.detected else [])
    out["seconds"] = time.perf_counter() - start
    return out


def _read_pristine(k: int) -> dict:
    return dict(k=k, **reading(pristine_record(k)))


def _in_parallel(fn, items) -> list:
    """``[fn(x) for x in items]`` on two loky workers, numba's kernels compiled (and cached) here first."""
    import joblib

    reading(pristine_record(0))         # warms the simulator and the inversion's kernels in the parent
    return joblib.Parallel(n_jobs=2, backend="loky")(joblib.delayed(fn)(x) for x in items)


def clopper_pearson(hits: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact two-sided binomial interval of a share ``hits / n``."""
    from scipy.stats import beta

    tail = (1 - level) / 2
    lo = beta.ppf(tail, hits, n - hits + 1) if hits else 0.0
    hi = beta.ppf(1 - tail, hits + 1, n - hits) if hits < n else 1.0
    return float(lo), float(hi)


@pytest.mark.slow
def test_pristine_fitted_media_keep_the_false_alarm_rate(capsys):
    """≥ 100 noisy pristine records of media a × 0.9–1.1 (a third damped), each read with ``medium="fit"``: the
    share with any reported object within the binomial interval of the stated rate (1 % one-sided), and none
    exits with an error."""
    from scipy.stats import binom

    start = time.perf_counter()
    rows = _in_parallel(_read_pristine, range(PRISTINE_RECORDS))
    wall = time.perf_counter() - start
    hits = [r for r in rows if r["objects"]]
    errors = [r for r in rows if r["error"]]
    lo, hi = clopper_pearson(len(hits), len(rows))
    with capsys.disabled():
        print(f"\nfitted-medium pristine records: {len(hits)} of {len(rows)} with an object "
              f"(95 % interval [{lo:.3g}, {hi:.3g}]; stated rate {FALSE_ALARM:g}), {len(errors)} errors, "
              f"{wall:.0f} s wall")
        for r in hits + errors:
            print(f"  {r}")
    assert not errors, errors
    assert len(hits) <= binom.isf(0.01, len(rows), FALSE_ALARM), hits


REPEAT_DEPTH, REPEAT_FACTOR, REPEAT_SIGMA, REPEAT_DRAWS = 300, 1.05, 8e-5, 20


def _read_repeat(seed: int) -> dict:
    r = simulate(paper_scene(depth=REPEAT_DEPTH, velocity=0.1, contact_coefficient=A * REPEAT_FACTOR))
    v = r.v + REPEAT_SIGMA * np.random.default_rng(seed).standard_normal(r.v.size)
    return dict(seed=seed, **reading((r.t, v, 0.1, dict(sigma=REPEAT_SIGMA))))


@pytest.mark.slow
def test_one_object_reads_the_same_under_every_noise_draw(capsys):
    """A light object at 300 in a chain 5 % stiffer, σ = 8e-5 (vᵢ = 0.1), under 20 noise draws: every draw
    reports that one object (light, within a grain), none an error or a phantom; its 90 % interval covers the
    truth as often as such an interval should (binomial, 1 % one-sided: at least 15 of 20)."""
    from scipy.stats import binom

    start = time.perf_counter()
    rows = _in_parallel(_read_repeat, range(REPEAT_DRAWS))
    wall = time.perf_counter() - start
    wrong = [r for r in rows if r["error"] or len(r["objects"]) != 1 or r["objects"][0][1] != "light"
             or abs(r["objects"][0][0] - REPEAT_DEPTH) > 1.0]
    covered = [r for r in rows if r not in wrong and r["objects"][0][3][0] <= REPEAT_DEPTH <= r["objects"][0][3][1]]
    with capsys.disabled():
        print(f"\none object under {len(rows)} noise draws: {len(rows) - len(wrong)} read it alone, "
              f"{len(covered)} covered, {wall:.0f} s wall")
        for r in rows:
            if r in wrong or r not in covered:
                print(f"  {r}")
    assert not wrong, wrong
    assert len(covered) > binom.ppf(0.01, len(rows), 0.9), rows
