"""Simulation-based calibration of the medium fit: do its 90 % intervals cover at about their nominal level?

Random media (stiffness scale s log-uniform in 0.8–2, dashpot none or up to 20 % leading-peak loss over 500
grains, vᵢ in 0.05–0.2 told 0–5 % off, white noise σ log-uniform in 1e-6–3e-4·vᵢ, chains of 600 or 1000
grains) are simulated at the automatic step, as a user's ``minefinder simulate`` makes them (damped ones at
srkn4, dt = 5e-4: the automatic step's dashpot is first order in dt); the fit's z-scores
``(fitted − true)/σ`` and its intervals' coverage of s, γ and vᵢ are collected, and (slowly) of the depth of
``estimate_in_medium`` for an object buried at 150–900.

Run ``python tests/inversion/test_medium_sbc.py [n_fit] [n_depth]`` for the table of z-scores and coverage.
"""

import math

import numpy as np
import pytest

from minefinder.forward.simulate import simulate
from minefinder.inversion.medium_estimate import estimate_in_medium
from minefinder.inversion.medium_fit import Z90, fit_medium
from minefinder.scene import paper_scene
from minefinder.tables import load_default_table

#: 20 % leading-peak loss over 500 grains at vᵢ = 0.1.
GAMMA_MAX = 0.94048


def draw_case(seed, noise_range=(1e-6, 3e-4)):
    """One random medium and record setting (a dict) from ``seed``; white noise σ log-uniform in
    ``noise_range``·vᵢ."""
    rng = np.random.default_rng(1000 + seed)
    vi = float(np.exp(rng.uniform(math.log(0.05), math.log(0.2))))
    return dict(seed=seed, s=float(np.exp(rng.uniform(math.log(0.8), math.log(2.0)))),
                gamma=0.0 if rng.random() < 1 / 3 else float(rng.uniform(0.0, GAMMA_MAX)), vi=vi,
                told=vi * float(1.0 + rng.uniform(-0.05, 0.05)),
                noise=vi * float(10.0 ** rng.uniform(*np.log10(noise_range))), grains=int(rng.choice([600, 1000])),
                depth=int(rng.integers(150, 901)), noise_seed=int(rng.integers(2**31)))


def _record(case, depth, duration):
    sc = paper_scene(depth=depth, velocity=case["vi"], grains=case["grains"],
                     contact_coefficient=5657.0 * case["s"], damping=case["gamma"])
    if duration is not None:
        sc = sc.with_(sensor={"duration": duration})
    if case["gamma"]:           # the automatic step's dashpot is first order in dt (the simulator warns)
        sc = sc.with_(solver={"method": "srkn4", "dt": 5e-4})
    r = simulate(sc)
    v = r.v + case["noise"] * np.random.default_rng(case["noise_seed"]).standard_normal(r.v.size)
    return r.t, v


def fit_scores(case, table_scene):
    """z-scores and coverage of (ln s, γ, vᵢ) of :func:`fit_medium` on the case's head wave."""
    t, v = _record(case, None, 1.3)
    fit = fit_medium((t, v), case["told"], 2.5, table_scene=table_scene, noise=case["noise"])
    lo, hi = fit.stiffness_scale_interval
    glo, ghi = fit.damping_interval
    vlo, vhi = fit.vi_interval
    return dict(z_s=math.log(fit.stiffness_scale / case["s"]) / fit.sigma_log_s,
                z_g=(fit.damping - case["gamma"]) / fit.sigma_damping,
                z_vi=(fit.vi - case["vi"]) / fit.sigma_vi,
                c_s=lo <= case["s"] <= hi, c_g=glo <= case["gamma"] <= ghi + 1e-12, c_vi=vlo <= case["vi"] <= vhi)


def depth_scores(case):
    """Depth z-score (against the interval's half-width toward the truth) and coverage of
    :func:`estimate_in_medium` on the case's full record with one object."""
    d = case["depth"]
    if case["grains"] - d < 100:          # keep the object clear of the bottom's echo
        case = dict(case, grains=1000)
    k = min(1.0, 0.19 / (case["vi"] * case["s"] ** (1.0 / 3.0)))   # inside the table's vᵢ range once mapped
    case = dict(case, vi=case["vi"] * k, told=case["told"] * k, noise=case["noise"] * k)
    t, v = _record(case, d, None)
    est = estimate_in_medium((t, v), case["told"], exponent=2.5, noise=case["noise"]).estimate
    if not est.detected or est.depth is None:
        return dict(z_d=float("nan"), c_d=False, detected=False, warnings=est.warnings)
    lo, hi = est.depth_interval
    half = (hi - est.depth) if est.depth < d else (est.depth - lo)
    return dict(z_d=(est.depth - d) / (half / Z90) if half > 0 else float("inf"), c_d=lo <= d <= hi,
                detected=True, depth=est.depth, interval=(lo, hi), warnings=est.warnings)


def summary(rows, keys):
    """``{key: (rms z, mean z, coverage)}`` over ``rows``."""
    out = {}
    for k in keys:
        z = np.array([r["z_" + k] for r in rows], float)
        c = np.array([r["c_" + k] for r in rows], bool)
        z = z[np.isfinite(z)]
        out[k] = (float(np.sqrt(np.mean(z**2))), float(np.mean(z)), float(np.mean(c)))
    return out


@pytest.mark.slow
def test_fit_intervals_cover_at_least_their_nominal_level():
    """60 random media: the 90 % intervals of s, γ and vᵢ cover at least 85 % of the truths, also on the
    undamped records alone (made at the automatic step, whose coherent head-wave error the fit must carry:
    without it they covered 59 % with RMS z 1.44), and their ln s z-scores are not too wide."""
    ts = load_default_table(2.5).base_scene
    cases = [draw_case(k) for k in range(60)]
    rows = [fit_scores(c, ts) for c in cases]
    auto = [r for r, c in zip(rows, cases) if c["gamma"] == 0.0]
    res, res_auto = summary(rows, ("s", "g", "vi")), summary(auto, ("s", "vi"))
    for k, (rms, mean, cover) in res.items():
        assert cover >= 0.85, (k, res[k])
    for k, (rms, mean, cover) in res_auto.items():
        assert cover >= 0.85 and rms < 1.2, (k, res_auto[k])


@pytest.mark.slow
def test_ln_s_z_scores_are_calibrated_where_white_noise_dominates():
    """40 random media with σ = 1e-4–3e-4·vᵢ (white noise above the systematic terms): RMS z of ln s within
    0.7–1.3 and the 90 % intervals cover 85–100 %."""
    ts = load_default_table(2.5).base_scene
    rows = [fit_scores(draw_case(k, (1e-4, 3e-4)), ts) for k in range(40)]
    rms, mean, cover = summary(rows, ("s",))["s"]
    assert 0.7 <= rms <= 1.3 and cover >= 0.85, (rms, mean, cover)


@pytest.mark.slow
def test_depth_intervals_cover_at_least_their_nominal_level():
    """20 random media with an object at 150–900: every object is found and 85–100 % of the depth
    intervals cover it (20 cases: one miss is 95 %)."""
    rows = [depth_scores(draw_case(k)) for k in range(20)]
    assert all(r["detected"] for r in rows)
    assert np.mean([r["c_d"] for r in rows]) >= 0.85


if __name__ == "__main__":
    import sys
    import time

    n_fit = int(sys.argv[1]) if len(sys.argv) > 1 else 60
    n_depth = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    lo_noise = float(sys.argv[3]) if len(sys.argv) > 3 else 1e-6
    draw = (lambda k: draw_case(k, (lo_noise, 3e-4)))
    ts = load_default_table(2.5).base_scene
    clock = time.perf_counter()
    rows = []
    for k in range(n_fit):
        c = draw(k)
        rows.append(fit_scores(c, ts))
        print(k, {x: float(f"{y:.4g}") if isinstance(y, float) else y for x, y in c.items()},
              {x: round(float(y), 2) for x, y in rows[-1].items()}, flush=True)
    if rows:
        for k, (rms, mean, cover) in summary(rows, ("s", "g", "vi")).items():
            print(f"fit {k}: rms z {rms:.2f}, mean z {mean:+.2f}, 90 % coverage {cover:.1%} ({len(rows)} cases)")
    drows = []
    for k in range(n_depth):
        drows.append(depth_scores(draw(k)))
        print("depth", k, draw(k), drows[-1], flush=True)
    if drows:
        rms, mean, cover = summary(drows, ("d",))["d"]
        print(f"depth: rms z {rms:.2f}, mean z {mean:+.2f}, 90 % coverage {cover:.1%} ({len(drows)} cases)")
    print(f"{time.perf_counter() - clock:.0f} s")
