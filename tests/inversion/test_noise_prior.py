"""One white-noise σ, measured from the record: a given σ is a prior the record can contradict, the head wave's
misfit is judged against that σ (white noise is not disorder), and coarse sampling is fitted on its own grid."""

from __future__ import annotations

import numpy as np
import pytest

from minefinder.base.errors import EstimateError
from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.inversion.medium_estimate import estimate_in_medium
from minefinder.inversion.medium_fit import fit_medium
from minefinder.inversion.noise_prior import judge_noise, measure_noise, record_noise
from minefinder.scene import Impurity, paper_scene
from minefinder.tables import load_default_table

VI = 0.1


@pytest.fixture(scope="module")
def tab():
    return load_default_table(2.5)


def _record(depth, mass=0.5, duration="auto", **chain):
    sc = paper_scene(depth=None, velocity=VI, **chain).with_(
        impurities=[Impurity(depth=depth, count=5, mass=mass)] if depth else [], sensor={"duration": duration})
    r = simulate(sc)
    return r.t, r.v


def _covered(est, depth, tol=1.0):
    lo, hi = est.depth_interval
    return est.detected and abs(est.depth - depth) <= tol and lo <= depth <= hi


# --- a given σ is a prior -------------------------------------------------------------------------------------

@pytest.mark.parametrize("factor, source", [(0.3, "replaced"), (0.5, "replaced"), (0.95, "given"), (1.0, "given"),
                                            (1.05, "given"), (2.0, "replaced"), (3.0, "replaced")])
def test_a_given_noise_is_checked_against_the_measured_one(factor, source):
    r = 1e-3 * np.random.default_rng(5).standard_normal(15001)
    choice = judge_noise(factor * 1e-3, measure_noise(r))
    assert choice.source == source
    assert (choice.warning is not None) == (source == "replaced")
    if source == "replaced":
        assert choice.warning.code == "noise_contradicted" and choice.sigma is None
    else:
        assert choice.sigma == factor * 1e-3
    lo, hi = choice.measured.interval()
    assert lo < 1e-3 < hi and hi / lo < 1.5


def test_noise_is_measured_from_enough_samples_only():
    assert measure_noise(np.zeros(20)) is None and record_noise(np.arange(40) * 0.05, np.zeros(40)) is None
    assert judge_noise(1e-3, None).source == "given" and judge_noise(None, None).source == "measured"


# too small a σ first fits the noise as echoes (~20 s before the estimate is made again): slow
NOISE_CASES = [pytest.param(0.3, "replaced", marks=pytest.mark.slow), (1.0, "given"), (3.0, "replaced")]


@pytest.mark.parametrize("factor, source", NOISE_CASES)
def test_a_contradicted_noise_is_replaced_and_the_object_still_read(factor, source):
    """A heavy object at 300 under σ = 8.1e-4: a given σ 0.3× or 3× the record's is replaced (with the warning),
    the true one is used silently; the object is read within a grain and covered each time."""
    t, v = _record(300, mass=2.0)
    v = v + 8.1e-4 * np.random.default_rng(1).standard_normal(v.size)
    est = estimate((t, v), VI, noise=factor * 8.1e-4, medium="table")
    assert est.noise_source == source and est.to_dict()["noise_source"] == source
    assert ("noise_contradicted" in est.warning_codes) == (source == "replaced")
    assert est.noise_sigma == pytest.approx(8.1e-4, rel=0.1)
    assert _covered(est, 300)


@pytest.mark.slow
@pytest.mark.parametrize("medium", ["table", "fit"])
@pytest.mark.parametrize("factor", [0.3, 0.5, 1.0, 2.0, 3.0])
def test_noise_prior_family(medium, factor):
    """The issue's record (a heavy object of mass 2 at 900, σ = 8.1e-4) told σ 0.3–3× the true one."""
    t, v = _record(900, mass=2.0)
    v = v + 8.1e-4 * np.random.default_rng(1).standard_normal(v.size)
    est = estimate((t, v), VI, noise=factor * 8.1e-4, medium=medium)
    assert est.noise_source == ("given" if factor == 1.0 else "replaced")
    assert ("noise_contradicted" in est.warning_codes) == (factor != 1.0)
    # the fitted medium's stiffness from a head wave under 0.8 % noise moves the reading by ~1 grain (σ ≈ 1.9)
    assert _covered(est, 900, tol=1.0 if medium == "table" else 1.5)


# --- white noise is not disorder ------------------------------------------------------------------------------

@pytest.mark.parametrize("fraction", [0.01, 0.03])
def test_white_noise_on_an_ordered_head_wave_is_not_disorder(tab, fraction):
    t, v = _record(None, duration=3.0)
    v = v + fraction * VI * np.random.default_rng(2).standard_normal(v.size)
    fit = fit_medium((t, v), VI, 2.5, table_scene=tab.base_scene)
    assert not fit.disordered and not fit.message
    assert fit.white_noise == pytest.approx(fraction * VI, rel=0.1)
    lo, hi = fit.stiffness_scale_interval
    assert lo <= 1.0 <= hi


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("fraction", [0.001, 0.01, 0.03])
@pytest.mark.parametrize("stiffness", [1.0, 1.1])
def test_white_noise_family_in_a_fitted_medium(stiffness, fraction, seed):
    """White noise 0.1–3 % of vᵢ on ordered media (the paper's chain and one 10 % stiffer): never read as
    disorder; the object at 500 covered, within a grain up to 1 % (at 3 % the noisy head wave's stiffness alone
    spreads the reading by σ ≈ 4 grains, and the interval says so)."""
    t, v = _record(500, contact_coefficient=5657 * stiffness)
    v = v + fraction * VI * np.random.default_rng(seed).standard_normal(v.size)
    res = estimate_in_medium((t, v), VI, exponent=2.5)
    assert not res.medium.disordered and not res.clutter.warning and not res.medium.message
    assert _covered(res.estimate, 500, tol=1.0 if fraction <= 0.01 else 4.0)


# --- coarse sampling ------------------------------------------------------------------------------------------

COARSE = [(0.05, 2.5), (0.1, 2.5), pytest.param(0.1, None, marks=pytest.mark.slow)]


@pytest.mark.parametrize("interval, exponent", COARSE)
def test_a_coarse_head_wave_is_fitted_on_its_own_grid(tab, interval, exponent):
    """Sampled every 0.1 the head wave's first 0.95 time units hold 9 samples: enough for s, γ and vᵢ (the
    model is simulated on the record's grid); a wrong exponent's stiffer fit does not shrink its window below."""
    t, v = _record(None, duration=3.0)
    k = int(round(interval / (t[1] - t[0])))
    fit = fit_medium((t[::k], v[::k]), VI, exponent, table_scene=tab.base_scene)
    assert fit.exponent == 2.5 and abs(fit.stiffness_scale - 1.0) < 1e-3 and abs(fit.vi - VI) < 1e-3 * VI


def test_a_head_wave_with_too_few_samples_is_refused_for_that_reason(tab):
    t, v = _record(None, duration=3.0)
    with pytest.raises(EstimateError, match=r"sampled every 0\.2 .*at most 0\.167") as err:
        fit_medium((t[::100], v[::100]), VI, 2.5, table_scene=tab.base_scene)
    assert err.value.parameter == "signal"


# Sampled every 0.05 the fitted medium's head wave fits (s within 2e-5 of 1), but the clutter scan's first
# pass, each candidate's level normalised by its own running RMS, picks the echo's surface multiple at 18.9
# and never masks the echo at 9.4 out of the clutter level: the object is vetoed as clutter.
COARSE_FAMILY = [(d, m) for d in (0.002, 0.01, 0.1) for m in ("table", "fit")] + [
    (0.05, "table"), pytest.param(0.05, "fit", marks=pytest.mark.xfail(strict=True, reason="clutter veto"))]


@pytest.mark.slow
@pytest.mark.parametrize("interval, medium", COARSE_FAMILY)
def test_coarse_sampling_family(interval, medium):
    """The paper's record (30 time units, an object at 300) taken every k-th sample."""
    t, v = _record(300, duration=30.0)
    k = int(round(interval / (t[1] - t[0])))
    est = estimate((t[::k], v[::k]), VI, medium=medium)
    assert _covered(est, 300)
