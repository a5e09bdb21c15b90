"""Full-waveform refinement: objects and medium fitted jointly with the simulator in the loop."""

from dataclasses import replace

import numpy as np
import pytest

from minefinder.base.errors import EstimateError, MinefinderError
from minefinder.forward.simulate import simulate
from minefinder.inversion.medium_estimate import estimate_in_medium
from minefinder.inversion.refine import Refinement, refine
from minefinder.scene import Impurity, paper_scene

VI = 0.1
GAMMA_20 = 0.94048       # 20 % leading-peak loss over 500 grains at vᵢ = 0.1


def _record(depth, told=VI, extra=None, noise=0.0, seed=0, **chain):
    sc = paper_scene(depth=depth, velocity=VI, **chain)
    if extra is not None:
        sc = sc.with_(impurities=sc.impurities + (Impurity(depth=extra, count=5, mass=0.5),))
    if chain.get("damping"):
        sc = sc.with_(solver={"method": "srkn4", "dt": 5e-4})
    r = simulate(sc)
    v = r.v + (np.random.default_rng(seed).normal(0.0, noise, r.v.size) if noise else 0.0)
    return r.t, v


@pytest.fixture(scope="module")
def stiff157():
    """A medium 25 % stiffer than the table's, object at 157 (mass 0.5): record, estimate, medium fit."""
    t, v = _record(157, contact_coefficient=5657 * 1.25)
    res = estimate_in_medium((t, v), VI, exponent=2.5)
    assert res.estimate.echoes
    return (t, v), res


def _covers(interval, x):
    return interval[0] <= x <= interval[1]


def _check_truth(ref, depths, s=1.0, gamma=0.0, vi=VI, tol=0.5):
    assert ref.converged, ref.message
    assert len(ref.depths) == len(depths)
    for d, iv, truth in zip(ref.depths, ref.depth_intervals, depths):
        assert abs(d - truth) <= tol and _covers(iv, truth), (d, iv, truth)
    for iv, m in zip(ref.mass_ratio_intervals, ref.mass_ratios):
        assert _covers(iv, 0.5), (m, iv)
    assert _covers(ref.stiffness_scale_interval, s), (ref.stiffness_scale, ref.stiffness_scale_interval)
    assert _covers(ref.damping_interval, gamma), (ref.damping, ref.damping_interval)
    assert _covers(ref.vi_interval, vi), (ref.vi, ref.vi_interval)


def test_stiffer_medium_from_a_wrong_start(stiff157):
    """From a start 0.7 grain deep, a 20 % heavy mass and the medium's s off by 0.3 %, the refinement returns to
    the truth (157, 0.5, s = 1.25, no damping, vᵢ = 0.1), every interval covering it, the misfit small."""
    rec, res = stiff157
    est = res.estimate
    e0 = est.echoes[0]
    bad = replace(est, echoes=(replace(e0, depth=e0.depth + 0.7, mass_ratio=e0.mass_ratio * 1.2),))
    fit = replace(res.medium, stiffness_scale=res.medium.stiffness_scale * 1.003)
    ref = refine(rec, bad, fit)
    assert isinstance(ref, Refinement)
    _check_truth(ref, [157], s=1.25)
    assert abs(ref.depths[0] - 157) < 0.05
    assert ref.rchi2 < 1.0 and ref.rchi2_echoes < 1.0 and ref.rms_residual < 1e-5
    assert ref.n_forward > 0 and ref.cpu_time > 0
    d = ref.to_dict()
    assert d["converged"] is True and d["misfit"]["rchi2"] == pytest.approx(ref.rchi2)
    assert set(d) >= {"depths", "depth_intervals", "mass_ratios", "stiffness_scale", "damping", "vi", "misfit",
                      "n_forward", "converged", "message"}
    assert "depth" in ref.summary()


def test_unmodelled_object_gives_a_large_misfit(stiff157):
    """A second object 18 grains under the first, inside the fitted window, that the estimate does not list:
    the same refinement that explains the clean record to its floor cannot explain this one."""
    _, res = stiff157
    rec = _record(157, extra=175, contact_coefficient=5657 * 1.25)
    ref = refine(rec, res.estimate, res.medium, max_evaluations=12)
    assert ref.rchi2_echoes > 100.0
    assert "does not explain" in ref.message
    assert ref.interval_scale > 10.0


def test_bad_inputs_are_typed_errors(stiff157):
    rec, res = stiff157
    est, fit = res.estimate, res.medium
    cases = [
        (dict(signal=rec, estimate="not an estimate", medium_fit=fit), "estimate"),
        (dict(signal=rec, estimate=replace(est, echoes=()), medium_fit=fit), "estimate"),
        (dict(signal=rec, estimate=est, medium_fit={"s": 1}), "medium_fit"),
        (dict(signal=rec, estimate=est, medium_fit=None), "medium_fit"),
        (dict(signal=rec, estimate=est, medium_fit=fit, noise=-1.0), "noise"),
        (dict(signal=rec, estimate=est, medium_fit=fit, noise=float("nan")), "noise"),
        (dict(signal=rec, estimate=est, medium_fit=fit, max_evaluations=0), "max_evaluations"),
        (dict(signal=rec, estimate=est, medium_fit=fit, dt=-1e-3), "dt"),
        (dict(signal=(rec[0] + 1.0, rec[1]), estimate=est, medium_fit=fit), "signal"),
    ]
    for kw, parameter in cases:
        with pytest.raises(EstimateError) as info:
            refine(kw.pop("signal"), kw.pop("estimate"), kw.pop("medium_fit"), **kw)
        assert info.value.parameter == parameter, (parameter, str(info.value))
    with pytest.raises(MinefinderError):
        refine("no record", est, fit)


def test_unconverged_is_not_reported_as_converged(stiff157):
    """Stopped after 2 evaluations from a wrong start: flagged, no intervals, and said so."""
    rec, res = stiff157
    e0 = res.estimate.echoes[0]
    bad = replace(res.estimate, echoes=(replace(e0, depth=e0.depth + 1.6),))
    ref = refine(rec, bad, res.medium, max_evaluations=2)
    assert not ref.converged and ref.depth_intervals is None and ref.stiffness_scale_interval is None
    assert "last iterate" in ref.message and ref.to_dict()["converged"] is False
    assert "NOT converged" in ref.summary()


@pytest.mark.slow
@pytest.mark.parametrize("kind, depth", [("stiff", 463), ("stiff", 788), ("damped", 463), ("damped", 157),
                                         ("vi", 463), ("vi", 788)])
def test_media_the_table_does_not_serve(kind, depth):
    """a × 1.25, a dashpot of 20 % loss and a vᵢ told 5 % high: depth within 0.5 grain, every truth covered."""
    chain = {"stiff": dict(contact_coefficient=5657 * 1.25), "damped": dict(damping=GAMMA_20), "vi": {}}[kind]
    told = 1.05 * VI if kind == "vi" else VI
    rec = _record(depth, **chain)
    res = estimate_in_medium(rec, told, exponent=2.5)
    ref = refine(rec, res.estimate, res.medium)
    _check_truth(ref, [depth], s=1.25 if kind == "stiff" else 1.0, gamma=chain.get("damping", 0.0))
    assert ref.rchi2 < 3.0


@pytest.mark.slow
def test_noisy_record_two_objects():
    """White noise σ = 2e-5 (SNR ≈ 40 on the first echo), two objects, a stiffer medium: truth covered, χ² ≈ 1."""
    rec = _record(300, extra=520, noise=2e-5, seed=3, contact_coefficient=5657 * 1.25)
    res = estimate_in_medium(rec, VI, exponent=2.5, noise=2e-5)
    assert len(res.estimate.echoes) == 2
    ref = refine(rec, res.estimate, res.medium, noise=2e-5)
    _check_truth(ref, [300, 520], s=1.25)
    assert 0.7 < ref.rchi2 < 1.5


def _cli(args, capsys):
    from minefinder.cli import run

    code = run(["estimate", *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_refine_on_a_pristine_record_and_bad_use(tmp_path, capsys):
    """``--refine`` adds only the ``refinement`` key (null with nothing to refine); features cannot be refined."""
    import json

    from minefinder.io import write_signal

    r = simulate(paper_scene(depth=None, velocity=VI).with_(sensor={"duration": 6.0}))
    write_signal(tmp_path / "p.csv", r.t, r.v)
    code, out, _ = _cli([str(tmp_path / "p.csv"), "--vi", str(VI), "--exponent", "2.5", "--json", "--refine"],
                        capsys)
    refined = json.loads(out)
    contract = {"detected", "depth", "depth_interval", "depth_m", "arrival_time", "peak_velocity", "polarity",
                "reflector", "mass_ratio", "mass_ratio_interval", "snr", "noise_sigma", "depth_powerlaw", "medium"}
    assert code == 0 and contract <= set(refined) and refined["refinement"] is None and not refined["detected"]
    code, out, err = _cli(["--vr", "-1e-3", "--tr", "5", "--vi", "0.1", "--refine"], capsys)
    assert code == 2 and err.startswith("error:") and "--refine" in err and "Traceback" not in err


@pytest.mark.slow
def test_cli_refine_json_and_text(tmp_path, capsys):
    import json

    from minefinder.io import write_signal

    t, v = _record(157, contact_coefficient=5657 * 1.25)
    write_signal(tmp_path / "s.csv", t, v)
    args = [str(tmp_path / "s.csv"), "--vi", str(VI), "--exponent", "2.5", "--refine"]
    code, out, _ = _cli(args + ["--json"], capsys)
    ref = json.loads(out)["refinement"]
    assert code == 0 and ref["converged"] and ref["depth_intervals"][0][0] <= 157 <= ref["depth_intervals"][0][1]
    assert ref["stiffness_scale_interval"][0] <= 1.25 <= ref["stiffness_scale_interval"][1]
    assert ref["vi_interval"][0] <= VI <= ref["vi_interval"][1] and ref["misfit"]["rchi2"] < 3
    code, out, _ = _cli(args, capsys)
    assert code == 0 and "full-waveform refinement (converged" in out and "misfit: reduced chi2" in out
