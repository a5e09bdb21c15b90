"""minefinder.pod: binomial intervals, aggregation, a resumable study, and (slow) the false-alarm rate it states
reproduced on pristine records and POD rising with the echo's SNR."""

import math

import pytest

from minefinder.base.errors import EstimateError
from minefinder.cli import run as cli
from minefinder import pod
from minefinder.scene import paper_scene

SCENE = paper_scene(depth=None, velocity=0.05).with_(chain={"grains": 300}, sensor={"duration": 9.0})


def test_clopper_pearson_matches_its_closed_forms():
    lo, hi = pod.clopper_pearson(0, 10)
    assert lo == 0.0 and math.isclose(hi, 1 - 0.025 ** (1 / 10), rel_tol=1e-9)
    lo, hi = pod.clopper_pearson(10, 10)
    assert hi == 1.0 and math.isclose(lo, 0.025 ** (1 / 10), rel_tol=1e-9)
    assert all(math.isnan(x) for x in pod.clopper_pearson(0, 0))


def test_summary_pod_roc_and_minimum_detectable_mass():
    def trial(depth, mass, k, hit, stat):
        return {"depth": depth, "mass_ratio": mass, "trial": k, "detected": hit, "hit": hit, "statistic": stat,
                "depth_error": 0.1 if hit else None, "error": None}

    trials = [trial(100, 0.9, k, k < 5, 4.0 + k) for k in range(10)] + \
             [trial(100, 0.5, k, True, 20.0 + k) for k in range(10)] + \
             [trial(None, None, k, k == 0, 1.0 + 0.1 * k) for k in range(10)]
    res = pod.summarise(trials, [100], [0.5, 0.9], false_alarm=0.1, roc_depth=100)
    cells = {c["mass_ratio"]: c for c in res.cells}
    assert cells[0.9]["pod"] == 0.5 and cells[0.5]["pod"] == 1.0 and cells[None]["pod"] == 0.1
    assert res.minimum_detectable == {100: 0.5}
    fa, pd = res.roc["false_alarm"], res.roc["pod"]
    assert fa[0] == pd[0] == 0.0 and fa[-1] == pd[-1] == 1.0
    assert all(a <= b for a, b in zip(fa, fa[1:])) and all(a <= b for a, b in zip(pd, pd[1:]))
    assert "minimum detectable mass ratio at depth 100: 0.5" in res.summary()


def test_bad_study_inputs_are_refused(tmp_path):
    kw = dict(noise=1e-3, trials=1, out=tmp_path / "p")
    with pytest.raises(EstimateError, match="not 1") as exc:
        pod.run(SCENE, depths=[150], mass_ratios=[1.0], **kw)
    assert exc.value.parameter == "mass_ratios"
    with pytest.raises(EstimateError, match="no room") as exc:
        pod.run(SCENE, depths=[299], mass_ratios=[0.5], **kw)
    with pytest.raises(EstimateError, match="noise"):
        pod.run(SCENE, depths=[150], mass_ratios=[0.5], **{**kw, "noise": 0.0})
    assert not (tmp_path / "p").exists()


def test_a_small_study_writes_its_files_and_resumes(tmp_path, capsys):
    scene = tmp_path / "medium.toml"
    scene.write_text(SCENE.to_toml())
    args = ["pod", "--scene", str(scene), "--noise", "1e-3", "--depths", "150", "--mass", "0.8", "--trials", "1",
            "--false-alarm", "0.05", "--out", str(tmp_path / "pod"), "--backend", "serial", "-q"]
    assert cli(args) == 0
    text = capsys.readouterr().out
    assert "POD 1/1" in text and "minimum detectable mass ratio at depth 150: 0.8" in text
    assert {p.name for p in (tmp_path / "pod").iterdir()} >= {"pod.csv", "trials.csv", "pod.json", "pod.png",
                                                              "roc.png"}
    res = pod.run(SCENE, noise=1e-3, depths=[150], mass_ratios=[0.8], trials=1, false_alarm=0.05,
                  out=tmp_path / "pod", draw=False)
    assert res.fresh == 0 and res.missing == 0        # every trial was finished: nothing runs again


@pytest.mark.slow
def test_false_alarm_rate_reproduced_and_pod_rises_with_snr(tmp_path):
    stated = 0.05
    res = pod.run(SCENE, noise=1e-3, depths=[150], mass_ratios=[0.99, 0.96, 0.8], trials=8, pristine_trials=40,
                  false_alarm=stated, out=tmp_path / "pod", backend="loky", n_jobs=2, seed=3)
    p = res.pristine
    assert p["trials"] == 40 and p["pod_low"] <= stated <= p["pod_high"], res.summary()
    pods = [next(c["pod"] for c in res.cells if c["mass_ratio"] == m) for m in (0.99, 0.96, 0.8)]
    assert pods[0] <= pods[1] <= pods[2] and pods[2] >= 0.9 > pods[0], res.summary()


def test_each_trial_runs_its_share_of_the_cores_of_simulations(tmp_path, monkeypatch):
    """Trials on as many workers as cores run one simulation at once each; serially, as many as the cores."""
    import sys
    import threading

    from minefinder.calibrate import sweep
    from minefinder.inversion import runcache

    module = sys.modules["minefinder.pod.run"]
    seen, lock = [], threading.Lock()

    def fake_trial(scene_toml, depth, mass, trial, *, seed, noise, count, options):
        with lock:
            seen.append(runcache.simulation_threads())
        return {"depth": depth, "mass_ratio": mass, "trial": trial, "detected": False, "hit": False,
                "statistic": 1.0, "threshold": 3.0, "depth_estimate": None, "depth_error": None, "error": None,
                "seconds": 0.0}

    monkeypatch.setattr(module, "run_trial", fake_trial)
    monkeypatch.setattr(sweep, "usable_cores", lambda: 2)
    for backend, n_jobs, expected in (("threads", 2, 1), ("serial", 1, min(2, runcache.THREADS))):
        seen.clear()
        pod.run(SCENE, noise=1e-3, depths=[150], mass_ratios=[0.8], trials=2, false_alarm=0.05,
                out=tmp_path / backend, backend=backend, n_jobs=n_jobs, draw=False)
        assert seen == [expected] * 4, backend
