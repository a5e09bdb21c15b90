"""``[solver] echo_tolerance``: the automatic step aimed at an echo accuracy the user asks for.

The step comes from the measured envelope :data:`minefinder.forward.solver.AUTO_ENVELOPE`; here it is checked on
chains outside the set it was measured on, against converged references, and shown not to be trivially small.
"""

import json
import math

import pytest

from minefinder.bench.runs import compare_runs, echo_run
from minefinder.cli import run
from minefinder.base.errors import SceneError
from minefinder.forward import (AUTO_ENVELOPE, AUTO_SAFETY, AUTO_SAFETY_OPENING, ChainModel, resolve_solver,
                                tolerance_fraction)
from minefinder.scene import Chain, Impulse, Impurity, Scene, Sensor, paper_scene

from tests.conftest import CLI_SCENE

#: ``dt = "auto"`` of these scenes before ``echo_tolerance`` existed (repr of the float, made on one CPU): the
#: default step, including where the impulse-resolution, dashpot and sample-interval bounds bind.
#: Another CPU's arithmetic (FMA, AVX-512 reductions) may differ in the last bits of the chain's highest
#: frequency, so the step is compared to within :data:`STEP_ULPS` units in the last place: the same rule and
#: code path, not one machine's rounding.
DEFAULT_STEPS = {
    "paper_005": 0.0063881304781010255,
    "paper_07": 0.003160748231570078,
    "light_top": 0.007235751122563386,
    "damped": 0.0025,
    "coarse_sampling": 0.006666666666666667,
}


STEP_ULPS = 16


def _default_cases():
    return {
        "paper_005": paper_scene(depth=500, velocity=0.05),
        "paper_07": paper_scene(depth=500, velocity=0.7),
        "light_top": paper_scene(depth=1, velocity=0.05).with_(impurities=[Impurity(depth=1, count=1, mass=0.2)]),
        "damped": paper_scene(depth=500, velocity=0.05).with_(chain={"damping": 50.0}),
        "coarse_sampling": paper_scene(depth=100, velocity=0.05, grains=300).with_(sensor={"sample_interval": 0.02}),
    }


def off_set_scene(velocity):
    """A chain the envelope was not measured on: N = 700, 3 grains of mass 0.5 from grain 350."""
    return Scene(chain=Chain(grains=700), impurities=(Impurity(depth=350, count=3, mass=0.5),),
                 impulse=Impulse(velocity=velocity), sensor=Sensor(duration="auto"))


@pytest.mark.parametrize("name", sorted(DEFAULT_STEPS))
def test_default_step_is_unchanged(name):
    sc = _default_cases()[name]
    assert sc.solver.echo_tolerance is None
    method, dt, _ = resolve_solver(sc)
    assert method == "srkn4"
    want = DEFAULT_STEPS[name]
    assert abs(dt - want) <= STEP_ULPS * math.ulp(want), f"{dt!r} differs from {want!r} by more than {STEP_ULPS} ulp"


def test_the_step_check_sees_a_changed_rule():
    """A step 1e-12 relative off (a changed rule, far above rounding) is outside the ulp window."""
    want = DEFAULT_STEPS["paper_005"]
    assert abs(want * (1 + 1e-12) - want) > STEP_ULPS * math.ulp(want)


def test_envelope_is_a_running_maximum_containing_the_defaults():
    for regime, default in (("normal", AUTO_SAFETY["srkn4"]), ("opening", AUTO_SAFETY_OPENING["srkn4"])):
        env = AUTO_ENVELOPE[regime]
        fracs, errs = zip(*env)
        assert list(fracs) == sorted(fracs) and list(errs) == sorted(errs)
        assert default in fracs
        # asking for exactly the default's measured error gives the default
        assert tolerance_fraction(dict(env)[default], regime) == default


def test_tolerance_fraction_rule():
    env = AUTO_ENVELOPE["normal"]
    for (f0, e0), (f1, e1) in zip(env, env[1:]):
        assert tolerance_fraction(e0, "normal") == f0
        assert tolerance_fraction(math.sqrt(e0 * e1), "normal") == (f0 if e1 > e0 else f1)
    assert tolerance_fraction(1.0, "normal") == env[-1][0]          # met with room: the largest fraction
    with pytest.raises(SceneError, match=r"solver\.echo_tolerance .* at least 5\.5e-08.* explicit solver\.dt"):
        tolerance_fraction(0.5 * env[0][1], "normal")


def test_larger_tolerances_give_larger_steps():
    for vi, regime in ((0.05, "normal"), (0.7, "opening")):
        sc = paper_scene(depth=500, velocity=vi)
        _, dt0, lim = resolve_solver(sc)
        steps = [resolve_solver(sc.with_(solver={"echo_tolerance": tol}))[1] for tol in (1e-4, 1e-3)]
        assert dt0 < steps[0] < steps[1]
        assert steps[1] == pytest.approx(AUTO_ENVELOPE[regime][-1][0] * lim, rel=1e-12)
    normal = paper_scene(depth=500, velocity=0.05)
    _, dt, lim = resolve_solver(normal.with_(solver={"echo_tolerance": 1e-4}))
    assert dt / lim == pytest.approx(0.6)


def test_impulse_resolution_bound_keeps_its_place_relative_to_the_fraction():
    sc = _default_cases()["light_top"]            # a light top grain: the bound binds at the default
    model = ChainModel.from_scene(sc)
    _, dt0, lim = resolve_solver(sc, model)
    assert dt0 / lim < AUTO_SAFETY["srkn4"]
    _, dt, _ = resolve_solver(sc.with_(solver={"echo_tolerance": 1e-4}), model)
    assert dt == pytest.approx(dt0 * 0.6 / 0.3, rel=1e-12)


@pytest.fixture(scope="module")
def references():
    """Converged echoes (srkn4 at dt = 2.5e-4, own error ~1e-10·vᵢ) of the two off-set chains."""
    return {vi: echo_run(off_set_scene(vi), "srkn4", 2.5e-4) for vi in (0.08, 0.6)}


@pytest.mark.parametrize("vi, tolerances, sharp", [
    (0.08, (1e-5, 1e-4, 1e-3), (1e-5, 1e-4, 1e-3)),
    # With contacts opening the error is erratic in dt and can fall far below the envelope at a given step;
    # at the largest step it is still within 10x of the tolerance.
    (0.6, (2e-5, 1e-4, 1e-3), (1e-3,)),
])
def test_echo_error_meets_the_tolerance_off_the_validation_set(references, vi, tolerances, sharp):
    sc = off_set_scene(vi)
    regime = "opening" if ChainModel.from_scene(sc).contacts_open() else "normal"
    assert regime == ("normal" if vi < 0.3 else "opening")
    ref = references[vi]
    for tol in tolerances:
        s = sc.with_(solver={"echo_tolerance": tol})
        got = echo_run(s)
        err = compare_runs(got, ref, vi)["echo_error"]
        _, dt, lim = resolve_solver(s)
        assert got.result.dt == dt and dt / lim == pytest.approx(tolerance_fraction(tol, regime))
        assert err <= tol, f"tolerance {tol:g}: echo error {err:.3g} at {dt / lim:.3g} x limit"
        if tol in sharp:       # the step is not trivially small: a 10x tighter tolerance would fail here
            assert err > tol / 10, f"tolerance {tol:g}: echo error {err:.3g} is far inside it"


# -- the scene schema and the command line ----------------------------------------------------------------


def test_toml_round_trip_and_unit_conversions_keep_the_tolerance(tmp_path):
    sc = paper_scene(depth=500, velocity=0.05).with_(solver={"echo_tolerance": 2.18e-4})
    text = sc.to_toml()
    assert "echo_tolerance = 0.000218" in text
    p = tmp_path / "s.toml"
    p.write_text(text)
    assert Scene.from_toml(p) == sc
    assert "echo_tolerance" not in paper_scene().to_toml()
    assert sc.converted("si").solver.echo_tolerance == 2.18e-4
    assert sc.converted("si").converted("program").solver.echo_tolerance == 2.18e-4
    twin = sc.similar(mass=2.0, contact_coefficient=1000.0, gravity=9.81)
    assert twin.solver.echo_tolerance == 2.18e-4
    # the tolerance is dimensionless: the similar scene resolves the same fraction of its own limit
    _, dt, lim = resolve_solver(twin)
    assert dt / lim == pytest.approx(0.7)


def test_numeric_step_given_through_with_drops_the_tolerance():
    sc = paper_scene(depth=500, velocity=0.05).with_(solver={"echo_tolerance": 1e-4})
    assert sc.with_(solver={"dt": 1e-3}).solver.echo_tolerance is None
    assert sc.with_(solver={"method": "srkn4", "dt": "auto"}).solver.echo_tolerance == 1e-4
    with pytest.raises(SceneError, match="echo_tolerance"):
        sc.with_(solver={"dt": 1e-3, "echo_tolerance": 1e-4})


@pytest.mark.parametrize("solver, needle", [
    ({"dt": 1e-3, "echo_tolerance": 1e-4}, 'solver.echo_tolerance steers only dt = "auto"'),
    ({"method": "verlet", "echo_tolerance": 1e-4}, "solver.echo_tolerance was validated for srkn4 only"),
    ({"echo_tolerance": 0.0}, "solver.echo_tolerance must be > 0"),
    ({"echo_tolerance": "loose"}, "solver.echo_tolerance must be a number"),
    ({"echo_tolerance": True}, "solver.echo_tolerance must be a number"),
])
def test_bad_tolerances_are_scene_errors(solver, needle):
    with pytest.raises(SceneError) as exc:
        Scene.from_dict({"chain": {"grains": 10}, "solver": solver})
    assert needle in str(exc.value) and "\n" not in str(exc.value)


SCENE = CLI_SCENE + "[solver]\n"


@pytest.mark.parametrize("solver, needle", [
    ("echo_tolerance = 1e-9", "at least 5.5e-08"),
    ("dt = 0.001\necho_tolerance = 1e-4", 'steers only dt = "auto"'),
    ('method = "gear3"\necho_tolerance = 1e-4', "validated for srkn4 only"),
    ('echo_tolerance = "tight"', "must be a number"),
])
def test_cli_refuses_bad_tolerances_with_one_line(tmp_path, capsys, solver, needle):
    p = tmp_path / "scene.toml"
    p.write_text(SCENE + solver + "\n")
    out = tmp_path / "signal.csv"
    assert run(["simulate", str(p), "--out", str(out), "-q"]) == 2
    errout = capsys.readouterr().err.strip()
    assert errout.startswith("error:") and "\n" not in errout and "solver.echo_tolerance" in errout
    assert needle in errout
    assert not out.exists()


def test_cli_json_reports_fraction_and_tolerance(tmp_path, capsys):
    p = tmp_path / "scene.toml"
    out = tmp_path / "signal.csv"
    for solver, fraction, tol in (("", 0.3, None), ("echo_tolerance = 1e-4", 0.6, 1e-4)):
        p.write_text(SCENE + solver + "\n")
        assert run(["simulate", str(p), "--out", str(out), "--json", "-q"]) == 0
        summary = json.loads(capsys.readouterr().out)
        assert summary["dt_fraction"] == pytest.approx(fraction) and summary["echo_tolerance"] == tol


# -- the envelope itself ------------------------------------------------------------------------------------


@pytest.mark.slow
def test_shipped_envelope_is_what_the_bench_measures():
    """Re-measure :data:`AUTO_ENVELOPE` (about a minute): the shipped bounds hold and are tight."""
    from minefinder.bench import run_envelope

    got = run_envelope("full")
    for regime, rows in got["envelope"].items():
        shipped = dict(AUTO_ENVELOPE[regime])
        assert [r["fraction"] for r in rows] == list(shipped)
        for r in rows:
            assert r["failed"] == 0
            assert shipped[r["fraction"]] / 1.1 <= r["envelope"] <= shipped[r["fraction"]], (regime, r)
        if regime == "normal":      # contacts closed: the error grows with the step, case by case
            assert all(r["monotone"] for r in rows)
