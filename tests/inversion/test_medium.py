"""The medium fit (head wave), the clutter detector and the estimate in a fitted medium."""

import math
from dataclasses import replace

import pytest

from minefinder.forward.simulate import simulate
from minefinder.inversion.medium_estimate import clutter_of, estimate_in_medium
from minefinder.inversion.medium_fit import fit_medium
from minefinder.inversion.result import warning_code
from minefinder.scene import paper_scene
from minefinder.tables import load_default_table

VI = 0.1
GAMMA_5, GAMMA_20 = 0.19723, 0.94048     # 5 % and 20 % leading-peak loss over 500 grains at vᵢ = 0.1


@pytest.fixture(scope="module")
def tab():
    return load_default_table(2.5)


def _head(**chain):
    sc = paper_scene(depth=None, velocity=VI, **chain).with_(sensor={"duration": 1.2})
    if chain.get("damping"):
        sc = sc.with_(solver={"method": "srkn4", "dt": 5e-4})
    r = simulate(sc)
    return r.t, r.v


@pytest.mark.parametrize("factor", [0.8, 2.0])
def test_stiffness_scale_is_fitted_inside_its_interval(tab, factor):
    fit = fit_medium(_head(contact_coefficient=5657 * factor), VI, 2.5, table_scene=tab.base_scene)
    lo, hi = fit.stiffness_scale_interval
    assert lo <= factor <= hi and abs(fit.stiffness_scale / factor - 1) < 2e-4
    assert fit.damping_interval[0] == 0.0 and not fit.disordered
    assert set(fit.to_dict()) == {"stiffness_scale", "stiffness_scale_interval", "damping", "damping_interval",
                                  "exponent", "vi", "clutter_level", "fitted_window", "stiffness_basis"}
    assert fit.stiffness_basis == "fitted"


@pytest.mark.parametrize("grains, factor, vi", [(600, 1.0, VI), (600, 1.5, 0.2)])
def test_a_record_made_at_the_automatic_step_is_covered(tab, grains, factor, vi):
    """A simulated record carries its automatic step's coherent head-wave error (its step is larger than the
    fit's on a short chain): it shifts ln s by ~6e-5 at any noise level, which the interval must carry (white
    noise alone gave z = -1.7 and -2.2 here)."""
    r = simulate(paper_scene(depth=None, velocity=vi, grains=grains, contact_coefficient=5657 * factor)
                 .with_(sensor={"duration": 1.3}))
    fit = fit_medium((r.t, r.v), vi, 2.5, table_scene=tab.base_scene)
    lo, hi = fit.stiffness_scale_interval
    assert lo <= factor <= hi
    assert abs(math.log(fit.stiffness_scale / factor)) / fit.sigma_log_s < 1.2


def test_the_noisy_n600_record_at_400_is_not_silently_wrong():
    """The record that read 399.94 [399.90, 399.97] with no medium warning (N = 600, object at 400, σ = 2e-5,
    noise ``default_rng(7)``): its head wave's noise pulls ln s by -2.1σ and the automatic step's error by a
    further -0.4σ (white-noise-only covariance); the depth interval must cover the truth."""
    import numpy as np

    r = simulate(paper_scene(depth=400, velocity=VI, grains=600))
    v = r.v + 2e-5 * np.random.default_rng(7).standard_normal(r.v.size)
    res = estimate_in_medium((r.t, v), VI, exponent=2.5, noise=2e-5)
    lo, hi = res.estimate.depth_interval
    assert res.estimate.detected and lo <= 400 <= hi and abs(res.estimate.depth - 400) < 0.5


def test_damping_and_a_wrong_vi_are_fitted(tab):
    fit = fit_medium(_head(damping=GAMMA_20), 1.05 * VI, 2.5, table_scene=tab.base_scene)
    assert fit.damping_interval[0] <= GAMMA_20 <= fit.damping_interval[1]
    assert abs(fit.stiffness_scale - 1) < 1e-3 and fit.vi_interval[0] <= VI <= fit.vi_interval[1]


def test_a_fit_started_from_a_nearby_medium_lands_where_the_scan_does(tab):
    """The disorder ensemble starts each member's fit from the fitted medium instead of the coarse scan: from
    a start 1 % off in s (a member's typical pull) the fit must return the scan-started values to well within
    their σ, with fewer simulations."""
    rec = _head(contact_coefficient=5657 * 1.25, damping=GAMMA_5)
    cold = fit_medium(rec, VI, 2.5, table_scene=tab.base_scene)
    near = replace(cold, stiffness_scale=cold.stiffness_scale * 1.01, damping=0.0, vi=1.02 * cold.vi)
    warm = fit_medium(rec, VI, 2.5, table_scene=tab.base_scene, start=near, parallel=False)
    assert abs(math.log(warm.stiffness_scale / cold.stiffness_scale)) < 0.01 * cold.sigma_log_s
    assert abs(warm.damping - cold.damping) < 0.01 * cold.sigma_damping
    assert abs(warm.vi - cold.vi) < 0.01 * cold.sigma_vi
    assert warm.n_evaluations < cold.n_evaluations


def test_map_pairwise_keeps_order_and_values():
    from minefinder.inversion.simmodel import map_pairwise

    assert map_pairwise(lambda x: x * x, range(7)) == [x * x for x in range(7)]
    assert map_pairwise(lambda x: -x, [3], parallel=False) == [-3]


def test_depth_uncertainty_follows_s_to_the_0_4(tab):
    fit = fit_medium(_head(), VI, 2.5, table_scene=tab.base_scene)
    ratio = fit.depth_sigma(500.0) / (500.0 * fit.sigma_log_s)
    assert 0.38 < ratio < 0.42


def test_disorder_ensemble_reads_a_stiffness_pull_as_the_rule_does(tab):
    """An ensemble member with no travel-time scatter whose head wave pulled s by δ reads depth d as
    ∂d/∂ln s·δ off (d ∝ s^0.4), the rule's derivative; no pull and no scatter reads no error."""
    import numpy as np

    from minefinder.inversion.medium_estimate import DisorderEnsemble, mean_travel_time

    sc = paper_scene(depth=None, velocity=VI)
    T = mean_travel_time(sc)
    ens = DisorderEnsemble(0.0, np.array([0.0, 0.01, -0.01]), np.stack([T, T, T]), T, 2.5)
    e = ens.errors(500.0)
    assert abs(e[0]) < 1e-9
    fit = fit_medium(_head(), VI, 2.5, table_scene=tab.base_scene)
    rule = fit.depth_sigma(500.0) / fit.sigma_log_s * 0.01
    assert e[1] == pytest.approx(rule, rel=0.05) and e[2] == pytest.approx(-rule, rel=0.05)
    assert ens.sigma(500.0) == pytest.approx(rule * math.sqrt(2 / 3), rel=0.05)


def test_pristine_disordered_chain_is_not_detected_and_warned(tab):
    r = simulate(paper_scene(depth=None, velocity=VI, mass_spread=0.03, seed=104).with_(sensor={"duration": 25.0}))
    fit = fit_medium((r.t, r.v), VI, 2.5, table_scene=tab.base_scene)
    assert fit.disordered and fit.message
    cl = clutter_of(fit, r.t, r.v, tab)
    assert not cl.detected and cl.z < cl.threshold
    assert "hidden by the medium's own scattering" in cl.warning


def test_a_disordered_record_is_read_with_the_table_stiffness_it_cannot_rule_out():
    """3 % mass spread: the head wave's s is pulled ~1σ off by the top grains; the Bayes factor keeps the
    table's stiffness and the depth comes out within a grain, its interval still carrying σ_ln s."""
    r = simulate(paper_scene(depth=463, velocity=VI, mass_spread=0.03, seed=11))
    res = estimate_in_medium((r.t, r.v), VI, exponent=2.5)
    est, fit = res.estimate, res.medium
    assert fit.disordered and fit.stiffness_basis == "table" and fit.stiffness_scale == 1.0
    lo, hi = est.depth_interval
    assert est.detected and abs(est.depth - 463) < 1.0 and lo <= 463 <= hi
    assert hi - lo > 2 * 1.645 * 0.8 * fit.depth_sigma(463), "the stiffness's spread stays in the interval"
    assert "table_stiffness" in est.warning_codes


def test_the_stiffness_choice_weighs_the_head_wave_against_the_table(tab):
    """Unit test of the Bayes factor and the conditional shift, on constructed fits."""
    from minefinder.inversion.medium_select import choose_stiffness, table_stiffness_odds

    base = fit_medium(_head(), VI, 2.5, table_scene=tab.base_scene)
    assert choose_stiffness(base) is base                      # ordered: the head wave fixes s
    rho = 0.6                                                   # corr(ln s, vᵢ)
    sl, sv = 0.03, 0.002
    cov = ((sl * sl, 0.0, rho * sl * sv), (0.0, 1e-6, 0.0), (rho * sl * sv, 0.0, sv * sv))
    dis = replace(base, residual_rms=0.01 * VI, sigma_log_s=sl, sigma_vi=sv, covariance=cov)
    near = replace(dis, stiffness_scale=math.exp(sl), vi=VI + rho * sv)
    far = replace(dis, stiffness_scale=math.exp(4 * sl))
    # B01 = sqrt(1 + τ²/σ²)·exp(-x²τ²/(2σ²(σ²+τ²))) at x = σ, τ = 0.5
    t2, s2 = 0.25, sl * sl
    assert table_stiffness_odds(near) == pytest.approx(math.sqrt(1 + t2 / s2) * math.exp(-0.5 * t2 / (s2 + t2)))
    chosen = choose_stiffness(near)
    assert chosen.stiffness_basis == "table" and chosen.stiffness_scale == 1.0
    assert chosen.vi == pytest.approx(VI, abs=1e-12), "vᵢ moves with ln s along their covariance"
    lo, hi = chosen.stiffness_scale_interval
    assert lo <= 1.0 <= hi and lo <= near.stiffness_scale <= hi
    assert table_stiffness_odds(far) < 1 and choose_stiffness(far) is far


@pytest.mark.parametrize("sigma, dt", [(1e-4, 0.002), (3e-5, 0.002), (1e-4, 0.01)])
def test_white_noise_is_not_called_scattering(tab, sigma, dt):
    """An ordered medium under white noise: the residual decorrelates within a sample, so no scattering warning
    (the same check on a 1 %-spread chain, whose residual stays correlated for ~0.03, warns: test above)."""
    import numpy as np

    r = simulate(paper_scene(depth=None, velocity=VI).with_(sensor={"duration": 25.0, "sample_interval": dt}))
    v = r.v + np.random.default_rng(3).normal(0.0, sigma, r.v.size)
    fit = fit_medium((r.t, v), VI, 2.5, table_scene=tab.base_scene)
    cl = clutter_of(fit, r.t, v, tab)
    assert not cl.detected and cl.warning == "", cl.warning
    assert cl.corr_time < 2 * dt


FAMILIES = [("stiffness", dict(contact_coefficient=5657 * f), VI, 1.0) for f in (0.8, 0.9, 1.1, 1.25, 2.0)] + \
    [("damping", dict(damping=g), VI, 0.5) for g in (GAMMA_5, GAMMA_20)] + \
    [("vi", {}, told, 0.5) for told in (0.95 * VI, 1.05 * VI)] + \
    [("disorder", dict(mass_spread=sp, seed=11), VI, 1.0) for sp in (0.01, 0.03, 0.10)] + \
    [("disorder", dict(diameter_spread=0.03, seed=11), VI, 1.0)]


@pytest.mark.slow
@pytest.mark.parametrize("kind, chain, told, tol", FAMILIES)
@pytest.mark.parametrize("depth", [157, 463, 788, None])
def test_family(tab, kind, chain, told, tol, depth):
    sc = paper_scene(depth=depth, velocity=VI, **chain)
    if depth is None:
        sc = sc.with_(sensor={"duration": 25.0})
    if chain.get("damping"):
        sc = sc.with_(solver={"method": "srkn4", "dt": 5e-4})
    r = simulate(sc)
    res = estimate_in_medium((r.t, r.v), told, exponent=2.5)
    est, fit = res.estimate, res.medium
    s_true = chain.get("contact_coefficient", 5657.0) / 5657.0
    assert fit.stiffness_scale_interval[0] <= s_true <= fit.stiffness_scale_interval[1]
    if kind != "disorder":          # a disordered medium's dashpot and vᵢ stand for its top grains
        assert fit.damping_interval[0] <= chain.get("damping", 0.0) <= fit.damping_interval[1] + 1e-12
        assert fit.vi_interval[0] <= VI <= fit.vi_interval[1]
    else:
        assert res.clutter.warning, "a disordered medium says what its scattering hides"
    if depth is None:
        assert not est.detected
        return
    assert est.detected
    lo, hi = est.depth_interval
    assert lo <= depth <= hi, "no case silently wrong: the interval covers"
    assert abs(est.depth - depth) <= tol


def _cli_json(args, capsys):
    import json

    from minefinder.cli import run

    assert run(["estimate", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_fits_the_medium_by_default(tmp_path, capsys):
    """``minefinder estimate`` on an a × 0.9 record and on a pristine a × 2 record (``--medium fit`` is the default)."""
    from minefinder.io import write_signal

    soft = simulate(paper_scene(depth=300, velocity=VI, contact_coefficient=5657 * 0.9))
    write_signal(tmp_path / "soft.csv", soft.t, soft.v)
    out = _cli_json([str(tmp_path / "soft.csv"), "--vi", str(VI), "--exponent", "2.5"], capsys)
    lo, hi = out["depth_interval"]
    assert out["detected"] and abs(out["depth"] - 300) <= 1 and lo <= 300 <= hi
    med = out["medium"]
    assert set(med) == {"stiffness_scale", "stiffness_scale_interval", "damping", "damping_interval", "exponent",
                        "vi", "clutter_level", "fitted_window", "stiffness_basis"}
    assert med["stiffness_basis"] == "fitted"
    assert med["stiffness_scale_interval"][0] <= 0.9 <= med["stiffness_scale_interval"][1]
    assert med["exponent"] == 2.5 and med["vi"] == pytest.approx(VI, rel=1e-4)

    stiff = simulate(paper_scene(depth=None, velocity=VI, contact_coefficient=5657 * 2.0)
                     .with_(sensor={"duration": 8.0}))
    write_signal(tmp_path / "stiff.csv", stiff.t, stiff.v)
    out = _cli_json([str(tmp_path / "stiff.csv"), "--vi", str(VI), "--exponent", "2.5"], capsys)
    assert not out["detected"] and out["depth"] is None
    assert out["medium"]["stiffness_scale_interval"][0] <= 2.0 <= out["medium"]["stiffness_scale_interval"][1]


def test_cli_medium_table_and_its_conflicts(tmp_path, capsys):
    """``--medium table`` gives no medium block; a fit with ``--scene`` or without a SIGNAL is refused."""
    from minefinder.cli import run
    from minefinder.io import write_signal

    r = simulate(paper_scene(depth=150, velocity=VI).with_(sensor={"duration": 6.0}))
    write_signal(tmp_path / "s.csv", r.t, r.v)
    out = _cli_json([str(tmp_path / "s.csv"), "--vi", str(VI), "--exponent", "2.5", "--medium", "table"], capsys)
    assert "medium" not in out and abs(out["depth"] - 150) < 0.5
    scene = tmp_path / "m.toml"
    scene.write_text(paper_scene(depth=None).to_toml())
    for args in ([str(tmp_path / "s.csv"), "--medium", "fit", "--scene", str(scene)],
                 ["--vr", "-0.004", "--tr", "14", "--vi", "0.1", "--medium", "fit"]):
        assert run(["estimate", *args]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("error:") and "\n" not in err and "--medium" in err, err


def test_a_dashpot_consistent_with_none_is_modelled_as_none(tab):
    """Noise fits a little dashpot; only one whose 90 % interval clears 0 is simulated (at the damped model's
    fine step, ~12× the cost)."""
    fit = fit_medium(_head(), VI, 2.5, table_scene=tab.base_scene)
    noisy = replace(fit, damping=0.0008, sigma_damping=0.0026)
    assert not noisy.damped and noisy.scene().chain.damping == 0.0 and noisy.scene().solver.dt == "auto"
    real = replace(fit, damping=GAMMA_5, sigma_damping=0.01)
    assert real.damped and real.scene().chain.damping == GAMMA_5


@pytest.mark.slow   # 8 s idle: a fine-step 1000-grain simulation, then a fitted-medium estimate
def test_a_weak_fit_on_a_strong_echos_shoulder_is_not_an_object():
    """1 % mass spread and an unmodelled dashpot: the echo's shape differs from the ordered model's and the
    inversion fitted two near-host "objects" (0.969, 0.978) 18 and 12 grains above the real one (0.67)."""
    sc = paper_scene(depth=500, velocity=VI, mass_spread=0.01, seed=46, damping=0.5)
    r = simulate(sc.with_(solver={"method": "srkn4", "dt": 5e-4}))
    est = estimate_in_medium((r.t, r.v), VI, exponent=2.5).estimate
    lo, hi = est.depth_interval
    assert len(est.echoes) == 1 and lo <= 500 <= hi and abs(est.depth - 500) < 1.0
    assert sum(warning_code(w) == "echo_on_shoulder" for w in est.warnings) == 2


def test_two_objects_under_white_noise_are_not_called_scattering():
    """With two objects the clutter scan's one masked candidate leaves the other echo in its level estimate:
    the level and the warning come from the record minus the estimate's whole model."""
    import numpy as np

    from minefinder.scene import Impurity

    sc = paper_scene(depth=300, velocity=VI, contact_coefficient=5657 * 1.25)
    sc = sc.with_(impurities=sc.impurities + (Impurity(depth=520, count=5, mass=0.5),))
    r = simulate(sc)
    v = r.v + np.random.default_rng(3).normal(0.0, 2e-5, r.v.size)
    res = estimate_in_medium((r.t, v), VI, exponent=2.5, noise=2e-5)
    est = res.estimate
    assert [round(e.depth) for e in est.echoes] == [300, 520]
    assert all(e.depth_interval[0] <= d <= e.depth_interval[1] for e, d in zip(est.echoes, (300, 520)))
    assert not res.medium.damped and not res.clutter.warning
    assert not {"clutter_floor", "echo_below_floor"} & set(est.warning_codes)


@pytest.mark.parametrize("factor, spread, depth", [pytest.param(1.05, 0.03, 463, marks=pytest.mark.slow),
                                                   pytest.param(1.03, 0.01, 788, marks=pytest.mark.slow)])
def test_a_stiffer_disordered_medium_read_with_the_table_stays_covered(factor, spread, depth):
    """A bulk a few % stiffer under disorder: the head wave cannot tell it from the table's (Bayes factor > 1),
    so the interval spans the head wave's own reading too; the echo's shape then differs from the model's and
    a weak fit on its shoulder (a × 1.03, 1 %, 788: "heavy" 1.019 twelve grains above it) is not an object."""
    r = simulate(paper_scene(depth=depth, velocity=VI, seed=31, mass_spread=spread,
                             contact_coefficient=5657 * factor))
    res = estimate_in_medium((r.t, r.v), VI, exponent=2.5)
    est, fit = res.estimate, res.medium
    assert fit.stiffness_basis == "table" and len(est.echoes) == 1
    lo, hi = est.depth_interval
    assert est.detected and lo <= depth <= hi
