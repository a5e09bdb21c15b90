"""Accuracy of the inversion on fresh synthetic buried impurities (the shipped tables of the paper's medium).

Every case is simulated here, off the calibration grids: depths between grid points, vᵢ between grid points,
both exponents' tables, shallow and near-wall depths, other masses and counts, added noise.
"""

import json
import math

import numpy as np
import pytest

from minefinder.cli import run
from minefinder.base.errors import EstimateError, MinefinderError
from minefinder.inversion import estimate, estimate_from_features
from minefinder.scene import Impurity, paper_scene
from minefinder.io import write_signal
from minefinder.echo import echo_features
from minefinder.forward import pristine_twin, simulate
from minefinder.tables import load_default_table

EXPONENTS = (2.5, 3.0)


@pytest.fixture(scope="module")
def tables():
    return {n: load_default_table(n) for n in EXPONENTS}


def _offgrid_vi(rng, table):
    """A vᵢ strictly between two grid values of the table."""
    grid = np.log(table.vi)
    k = int(rng.integers(0, grid.size - 1))
    return float(np.exp(grid[k] + rng.uniform(0.25, 0.75) * (grid[k + 1] - grid[k])))


def _offgrid_depth(rng, table, lo, hi):
    grid = set(int(d) for d in table.depth)
    while True:
        d = int(rng.integers(lo, hi + 1))
        if d not in grid:
            return d


def _case(exponent, depth, vi, mass=0.5, count=5):
    sc = paper_scene(depth=None, velocity=vi, exponent=exponent).with_(
        impurities=[Impurity(depth=depth, count=count, mass=mass)])
    return simulate(sc)


def _cases(rng, tables, n, lo=25, hi=940, masses=(0.3, 0.4, 0.5, 0.6, 0.7)):
    out = []
    for i in range(n):
        exponent = EXPONENTS[i % 2]
        tab = tables[exponent]
        d = _offgrid_depth(rng, tab, lo, hi)
        out.append((exponent, d, _offgrid_vi(rng, tab), float(rng.choice(masses))))
    return out


# The full sweeps simulate and invert tens of records (minutes on 2 cores): `slow`. The default run keeps
# the first cases of the same seeded draws, with the same assertions.
FULL = pytest.param("full", marks=pytest.mark.slow, id="full")


@pytest.mark.parametrize("size", ["subset", FULL])
def test_noiseless_depth_accuracy(tables, capsys, size):
    rng = np.random.default_rng(2024)
    cases = (_cases(rng, tables, 16) + _cases(rng, tables, 6, 20, 79) + _cases(rng, tables, 4, 925, 945))
    if size == "subset":          # mid depths with both exponents, one shallow and one near-wall depth
        cases = cases[:2] + cases[16:17] + cases[23:24]
    errs, pl_errs = [], []
    for exponent, d, vi, m in cases:
        res = _case(exponent, d, vi, m)
        est = estimate(res, vi, table=tables[exponent])
        assert est.detected and est.depth is not None, (exponent, d, vi, m)
        assert est.reflector == "light"
        errs.append(abs(est.depth - d))
        if est.depth_powerlaw is not None and m == 0.5:
            pl_errs.append(abs(est.depth_powerlaw - d) / d)
    errs = np.array(errs)
    with capsys.disabled():
        print(f"\nnoiseless: {len(errs)} cases, median |depth error| {np.median(errs):.3f} grains, "
              f"worst {errs.max():.3f}; paper's power law (mass 0.5): median relative error "
              f"{np.median(pl_errs) if pl_errs else float('nan'):.1%}")
    assert np.median(errs) <= 0.25
    assert errs.max() <= 1.0


@pytest.mark.parametrize("size", ["subset", FULL])
def test_noisy_intervals_are_honest(tables, capsys, size):
    """Echo SNR ≈ 20 (noise σ = |leading peak| / 20): 90 % intervals cover ≥ 80 %, median error ≤ 1 grain."""
    rng = np.random.default_rng(77)
    cases = _cases(rng, tables, 30, 25, 930)
    if size == "subset":
        cases = cases[:10]
    covered, errs = 0, []
    for exponent, d, vi, m in cases:
        res = _case(exponent, d, vi, m)
        echo = res.v - pristine_twin(res).v
        f = echo_features(res.t, echo, t_max=0.97 * 2 * res.model.travel_time()[-1])
        sigma = abs(f.peak_velocity) / 20.0
        noisy = res.v + rng.normal(0.0, sigma, res.v.size)
        est = estimate((res.t, noisy), vi, table=tables[exponent])
        assert est.detected and est.depth is not None, (exponent, d, vi, m)
        lo, hi = est.depth_interval
        covered += lo <= d <= hi
        errs.append(abs(est.depth - d))
        assert est.noise_sigma == pytest.approx(sigma, rel=0.15)
    coverage = covered / len(cases)
    with capsys.disabled():
        print(f"\nnoisy (SNR 20): coverage of 90 % intervals {coverage:.0%}, median error "
              f"{np.median(errs):.3f} grains, worst {np.max(errs):.3f}")
    assert coverage >= 0.8
    assert np.median(errs) <= 1.0


@pytest.mark.parametrize("mass,count", [(0.35, 5), (0.65, 5)] + [
    pytest.param(m, c, marks=pytest.mark.slow) for m, c in ((1.8, 5), (3.0, 5), (0.5, 3), (0.5, 8), (2.5, 3))])
def test_other_masses_and_counts(tables, mass, count):
    rng = np.random.default_rng(int(mass * 100) + count)
    for exponent in EXPONENTS:
        tab = tables[exponent]
        d = _offgrid_depth(rng, tab, 60, 900)
        vi = _offgrid_vi(rng, tab)
        est = estimate(_case(exponent, d, vi, mass, count), vi, table=tab)
        assert est.detected and est.depth is not None
        assert abs(est.depth - d) <= 2.0, (exponent, d, vi, mass, count, est.depth)
        assert est.reflector == ("heavy" if mass > 1 else "light")
        assert est.polarity == (1 if mass > 1 else -1)


@pytest.mark.parametrize("noise", [0.0, pytest.param(1e-4, marks=pytest.mark.slow)])
@pytest.mark.parametrize("repeats", [1, pytest.param(3, marks=pytest.mark.slow)])
def test_pristine_chain_is_not_detected(tables, noise, repeats):
    rng = np.random.default_rng(5)
    for exponent in EXPONENTS:
        tab = tables[exponent]
        for _ in range(repeats):
            vi = _offgrid_vi(rng, tab)
            res = simulate(paper_scene(depth=None, velocity=vi, exponent=exponent))
            v = res.v + rng.normal(0.0, noise * vi, res.v.size) if noise else res.v
            est = estimate((res.t, v), vi, table=tab)
            assert not est.detected, (exponent, vi, est.detection_statistic, est.detection_threshold)
            assert est.depth is None


@pytest.mark.slow
def test_false_alarm_rate_on_pure_noise(tables, capsys):
    """Noise only (no echo): the detector's false alarms stay near the stated probability (200 whole
    inversions, about 3 min on a loaded 2-core machine: slow)."""
    rng = np.random.default_rng(11)
    tab = tables[2.5]
    vi = float(tab.vi[3])
    res = simulate(paper_scene(depth=None, velocity=vi))
    alarms = 0
    trials = 200
    for _ in range(trials):
        v = res.v + rng.normal(0.0, 1e-3 * vi, res.v.size)
        alarms += estimate((res.t, v), vi, table=tab, false_alarm=0.05).detected
    with capsys.disabled():
        print(f"\npure noise: {alarms} false alarms in {trials} trials at a stated 5 %")
    assert 0.01 <= alarms / trials <= 0.11      # stated 5 %: binomial 4-sigma band over 200 trials


@pytest.mark.parametrize("noise", [0.0, pytest.param(1e-4, marks=pytest.mark.slow)])
def test_pristine_of_another_solver_is_not_detected(tables, noise):
    """A pristine record from another correct integrator and step (gear3, dt = 0.002: it differs from the
    model's by ~3e-5·vᵢ in the head wave, ~1e-10·vᵢ later) is not detected: the model floor enters the scan
    and the fitted candidate's confirmation, so the simulator's own error never makes an object."""
    rng = np.random.default_rng(8)
    tab = tables[2.5]
    vi = _offgrid_vi(rng, tab)
    res = simulate(paper_scene(depth=None, velocity=vi).with_(solver={"method": "gear3", "dt": 0.002}))
    v = res.v + rng.normal(0.0, noise * vi, res.v.size) if noise else res.v
    est = estimate((res.t, v), vi, table=tab)
    assert not est.detected and not est.echoes, (est.detection_statistic, est.detection_threshold, est.notes)


@pytest.mark.slow
def test_object_grain_count_is_fitted(tables):
    """A 3-grain heavy object (the table's objects have 5): the count is fitted, the depth is right and no
    spurious objects are reported beside it."""
    tab = tables[3.0]
    est = estimate(_case(3.0, 711, 0.0075848, 2.5, 3), 0.0075848, table=tab)
    assert len(est.echoes) == 1, est.summary()
    e = est.echoes[0]
    assert e.count == 3 and abs(e.depth - 711) <= 0.5 and e.depth_interval[0] <= 711 <= e.depth_interval[1]
    assert "count_fitted" in est.warning_codes


def test_features_entry_point(tables):
    tab = tables[2.5]
    vi = 0.05
    res = _case(2.5, 333, vi)
    f = echo_features(res.t, res.v - pristine_twin(res).v, t_max=20.0)
    est = estimate_from_features(f.peak_velocity, f.peak_time, vi, table=tab)
    assert abs(est.depth - 333) < 1.5
    assert est.reflector == "light"


def test_estimate_result_refuses_bad_input(tables):
    tab = tables[2.5]
    res = _case(2.5, 300, 0.05)
    for bad_vi in (0.0, -1.0, math.nan, 10.0):
        with pytest.raises(EstimateError):
            estimate(res, bad_vi, table=tab)
    with pytest.raises(MinefinderError):
        estimate(res, 0.05, exponent=7.0)


def test_cli_estimate_json_contract(tables, tmp_path, capsys):
    vi = 0.05
    res = _case(2.5, 418, vi)
    path = tmp_path / "signal.csv"
    write_signal(path, res.t, res.v)
    assert run(["estimate", str(path), "--vi", str(vi), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("detected", "depth", "depth_interval", "depth_m", "arrival_time", "peak_velocity", "polarity",
                "reflector", "mass_ratio", "mass_ratio_interval", "snr", "noise_sigma", "depth_powerlaw"):
        assert key in out
    assert out["detected"] and abs(out["depth"] - 418) < 1
    assert out["reflector"] == "light" and out["polarity"] == -1
    assert 0.4 < out["depth_m"] < 0.42      # 417 diameters of 1 mm less the overlaps


def test_cli_estimate_si_matches_program_units(tables, tmp_path, capsys):
    from minefinder.physics.units import PROGRAM

    vi = 0.05
    res = _case(2.5, 612, vi)
    prog, si = tmp_path / "p.csv", tmp_path / "s.csv"
    write_signal(prog, res.t, res.v)
    write_signal(si, res.t * PROGRAM.time_s, res.v * PROGRAM.velocity_m_s, units="si")
    # --scene implies the table's medium model: compare with the same model on the program-unit record
    assert run(["estimate", str(prog), "--vi", str(vi), "--medium", "table", "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    # an SI record needs its medium (without one the table's beads would be silently assumed): give the table's
    medium = tmp_path / "medium.toml"
    medium.write_text(tables[2.5].base_scene.converted("si").to_toml())
    assert run(["estimate", str(si), "--vi", str(vi * PROGRAM.velocity_m_s), "--units", "si", "--scene", str(medium),
                "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert b["depth"] == pytest.approx(a["depth"], abs=1e-6)
    assert b["arrival_time"] == pytest.approx(a["arrival_time"] * PROGRAM.time_s, rel=1e-9)


def test_cli_estimate_from_features(tables, capsys):
    assert run(["estimate", "--vr", "-0.0039", "--tr", "14.36", "--vi", "0.1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert abs(out["depth"] - 500) < 5


@pytest.mark.parametrize("content,needle", [
    (b"", "empty"),
    (b"t,v\n", "no data"),
    (b"hello world\nfoo bar\n", "header"),
    (b"\x00\x01\x02\x03binary", "binary"),
    (b"t,v\n0,1\n0.002,nan\n0.004,1\n", "NaN"),
    (b"t,v\n0,1\n0.002,inf\n0.004,1\n", "inf"),
    (b"t,v\n0,1\n0,2\n0.004,1\n", "duplicated"),
    (b"t,v\n0,1\n0.004,2\n0.002,1\n", "increas"),
    (b"t,v\n0,1\n", "sample"),
    (b"t,x\n0,1\n0.002,2\n0.004,1\n", "v"),
    (b"t,v\n0,1\n0.002\n0.004,1\n", "line"),
])
def test_cli_estimate_bad_signals(tmp_path, capsys, content, needle):
    p = tmp_path / "bad.csv"
    p.write_bytes(content)
    assert run(["estimate", str(p), "--vi", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err and needle.lower() in err.lower(), err


@pytest.mark.parametrize("args,needle", [
    (["{sig}", "--vi", "0"], "vi"),
    (["{sig}", "--vi", "nan"], "vi"),
    (["{sig}", "--vi", "-0.1"], "vi"),
    (["--vr", "-0.004", "--tr", "14"], "--vi"),      # vi is optional with a SIGNAL (from the head wave)
    (["{sig}", "--vi", "0.1", "--exponent", "7"], "7"),
    (["{sig}", "--vi", "0.1", "--table", "{corrupt}"], "table"),
    (["{sig}", "--vi", "0.1", "--table", "{foreign}"], "table"),
    (["{missing}", "--vi", "0.1"], "missing"),
    (["{dir}", "--vi", "0.1"], "director"),
])
def test_cli_estimate_bad_arguments(tmp_path, capsys, args, needle):
    res = _case(2.5, 300, 0.1)
    sig = tmp_path / "s.csv"
    write_signal(sig, res.t, res.v)
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"PK\x03\x04 this is not a zip")
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, a=np.arange(3))
    fmt = dict(sig=sig, corrupt=corrupt, foreign=foreign, missing=tmp_path / "missing.csv", dir=tmp_path)
    assert run(["estimate", *[a.format(**fmt) for a in args]]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err and needle.lower() in err.lower(), err


def test_estimate_from_features_compiles_nothing():
    """`minefinder estimate --vr --tr` loads neither numba nor the kernels (checked in a fresh interpreter).

    A SIGNAL is now inverted with the simulator in the loop, so only the features path keeps this property.
    """
    import subprocess
    import sys

    code = ("import sys; from minefinder.cli import run; rc = run(['estimate', '--vr', '-0.0039', '--tr', '14.36', "
            "'--vi', '0.1', '--json']); "
            "print('RESULT', rc, 'numba' in sys.modules, 'minefinder.forward._kernels' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "RESULT 0 False False"


def test_cli_estimate_plot(tables, tmp_path, capsys):
    res = _case(2.5, 222, 0.05)
    sig = tmp_path / "s.csv"
    write_signal(sig, res.t, res.v)
    out = tmp_path / "fig.png"
    assert run(["estimate", str(sig), "--vi", "0.05", "--plot", str(out)]) == 0
    assert "depth 222" in capsys.readouterr().out
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bottom_is_found_not_assumed(tables):
    """The record past the bottom's echo is explained by the model (the bottom is fitted, not cut off).

    Replaces the check that samples after ``search_end`` were ignored: the chain's length is now found from
    its echo, so those samples are used, and a record of the tables' chain reports the bottom at 1000.
    """
    tab = tables[2.5]
    vi = 0.05
    sc = paper_scene(depth=None, velocity=vi).with_(impurities=[Impurity(depth=700, count=5, mass=0.5)],
                                                    sensor={"duration": 30.0})
    est = estimate(simulate(sc), vi, table=tab)
    assert len(est.echoes) == 1 and abs(est.depth - 700) < 1
    assert est.bottom is not None and abs(est.bottom.depth - 1000) < 3
    assert est.searched_depths[1] < 1000


def test_record_in_si_maps_onto_the_table(tables):
    """estimate_record of an SI record: the table-unit estimate, expressed back in SI (the CLI's --json)."""
    from minefinder.inversion import RecordMapping, estimate_record
    from minefinder.physics.units import PROGRAM

    tab = tables[2.5]
    vi = 0.05
    res = _case(2.5, 512, vi)
    medium = tab.base_scene.converted("si")      # an SI record needs its medium (refused without one)
    with pytest.raises(EstimateError) as no_medium:
        estimate_record((res.t * PROGRAM.time_s, res.v * PROGRAM.velocity_m_s), vi * PROGRAM.velocity_m_s,
                        table=tab, units="si")
    assert no_medium.value.parameter == "scene"
    si = estimate_record((res.t * PROGRAM.time_s, res.v * PROGRAM.velocity_m_s), vi * PROGRAM.velocity_m_s,
                         table=tab, units="si", medium=medium)
    assert si.mapping == RecordMapping.for_record("si", tab, medium)
    direct = estimate(res, vi, table=tab)
    assert si.estimate.depth == pytest.approx(direct.depth, abs=1e-6)
    assert si.record["units"] == "si" and si.record["depth"] == si.estimate.depth
    assert si.record["vi"] == pytest.approx(vi * PROGRAM.velocity_m_s, rel=1e-12)
    assert si.record["arrival_time"] == pytest.approx(direct.arrival_time * PROGRAM.time_s, rel=1e-9)
    with pytest.raises(EstimateError) as bad:
        RecordMapping.for_record("furlongs", tab)
    assert bad.value.parameter == "units"


def test_library_errors_name_parameters_not_flags(tables):
    tab = tables[2.5]
    cases = [(lambda: estimate_from_features(0.0, 14.0, 0.1, table=tab), "vr"),
             (lambda: estimate_from_features(-0.004, -1.0, 0.1, table=tab), "tr"),
             (lambda: estimate_from_features(-0.004, 14.0, 0.1, table=tab, velocity_sigma=0.0), "noise"),
             (lambda: estimate_from_features(-0.004, 14.0, 10.0, table=tab), "vi")]
    res = _case(2.5, 300, 0.05)
    cases += [(lambda: estimate(res, 0.05, table=tab, noise=-1.0), "noise"),
              (lambda: estimate(res, 0.05, table=tab, false_alarm=1.5), "false_alarm")]
    for call, parameter in cases:
        with pytest.raises(EstimateError) as exc:
            call()
        assert exc.value.parameter == parameter
        assert "--" not in str(exc.value)
