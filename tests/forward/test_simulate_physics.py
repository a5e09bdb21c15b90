"""Physics of the forward simulator: equilibrium, energy, paper laws, time of flight, reference values."""

import csv
from pathlib import Path

import numpy as np
import pytest

from minefinder.forward import _kernels as K
from minefinder.physics.equilibrium import contact_loads, static_overlaps
from minefinder.scene import Chain, Impurity, Scene, paper_scene
from minefinder.echo import echo_features
from minefinder.forward import ChainModel, simulate

from tests.conftest import echo_of

REFERENCE = Path(__file__).resolve().parents[3] / "shared" / "reference" / "echo_sweep.csv"


def test_static_balance_is_discrete_and_exact():
    """The contact under grain i carries the weight of grains 1..i (plus top load); forces cancel exactly."""
    sc = paper_scene(depth=300).with_(chain={"top_load": 2.0})
    model = ChainModel.from_scene(sc)
    m = sc.masses()
    np.testing.assert_allclose(model.loads, 2.0 + np.cumsum(m))
    np.testing.assert_allclose(model.static_force, model.loads, rtol=1e-13)
    # The kernel's own force at the static overlaps minus f0 is exactly zero: a grain at rest stays at rest.
    u = np.zeros(sc.chain.grains + 1)
    df = np.empty(sc.chain.grains)
    K.force_change(u, model.overlaps, model.force_coefficient, model.static_force, model.mode, model.p,
                    sc.chain.grains, df)
    assert np.all(df == 0.0)


def test_undisturbed_grains_stay_exactly_at_rest():
    sc = paper_scene(depth=None, velocity=0.1).with_(sensor={"duration": 2.0})
    res = simulate(sc, snapshots=0.5, active_window=False)
    tt = res.model.travel_time()
    for t, u, v in zip(res.snapshot_times, res.snapshot_u, res.snapshot_v):
        far = tt > 2.0 * t + 1.0   # far ahead of the front: not even the precursor has arrived
        assert np.all(u[far] == 0.0) and np.all(v[far] == 0.0)


@pytest.mark.parametrize("exponent", [2.5, 3.0])
def test_energy_conserved_over_round_trip(exponent):
    """Total energy above the static state stays within 1e-6 of the impulse energy at the default step."""
    vi = 0.1
    sc = paper_scene(depth=500, velocity=vi, exponent=exponent).with_(sensor={"duration": 27.0})
    res = simulate(sc, snapshots=0.25)
    e = res.energy()
    e0 = 0.5 * vi**2
    assert res.method == "srkn4"
    assert np.max(np.abs(e - e0)) <= 1e-6 * e0


def test_gear_energy_drift_is_measured_and_small_but_real():
    """The paper's Gear method is not symplectic: its energy drifts (documented in the README)."""
    vi = 0.05
    sc = paper_scene(depth=500, velocity=vi).with_(sensor={"duration": 27.0}, solver={"method": "gear3",
                                                                                       "dt": 1e-3})
    e = simulate(sc, snapshots=0.5).energy()
    drift = (e[-1] - e[0]) / e[0]
    srkn = simulate(sc.with_(solver={"method": "srkn4", "dt": 4e-3}), snapshots=0.5).energy()
    assert 1e-6 < abs(drift) < 1e-3
    assert abs(drift) > 100 * np.max(np.abs(srkn - srkn[0])) / srkn[0]


def _alpha(res, vi, lo=40, hi=900):
    d = np.arange(1, res.leading_peak.size + 1)
    m = (d >= lo) & (d <= hi)
    return -np.polyfit(np.log(d[m]), np.log(res.leading_peak[m] / vi), 1)[0]


def test_hertz_leading_peak_alpha_matches_paper(paper_hertz_peaks):
    alpha = _alpha(paper_hertz_peaks, 0.1)
    assert abs(alpha - 0.250) <= 0.01


def test_other_exponents_alpha_like_fig2_and_hong_ji_kim():
    """Fig. 2: n = 3, 3.5, 4 have slopes close to each other, well below Hertz's.

    Hong-Ji-Kim's law (1/4)(1/3 + 1/(n-1)) holds for n = 3 and departs for n >= 3.5, where the leading
    peak decays faster than that law (measured: 0.214, 0.203, 0.201 against 0.208, 0.183, 0.167).
    """
    alphas = {}
    for n in (2.5, 3.0, 3.5, 4.0):
        sc = paper_scene(depth=None, velocity=0.1, exponent=n).with_(sensor={"duration": 18.0})
        alphas[n] = _alpha(simulate(sc, leading_peaks=True), 0.1)
    others = [alphas[n] for n in (3.0, 3.5, 4.0)]
    assert max(others) - min(others) < 0.02
    assert all(alphas[2.5] - a > 0.03 for a in others)
    hjk = {n: 0.25 * (1 / 3 + 1 / (n - 1)) for n in alphas}
    assert abs(alphas[3.0] - hjk[3.0]) < 0.01
    assert alphas[3.5] - hjk[3.5] > 0.015 and alphas[4.0] - hjk[4.0] > 0.025


@pytest.mark.parametrize("exponent", [2.5, 3.0])
def test_echo_arrival_within_two_percent_of_time_of_flight(exponent):
    """Onset and leading peak of the echo lie within 2 % of the linear sound-speed round trip (d >= 100).

    Shallower, the echo's own duration (~0.25 time units) is more than 2 % of the travel time.
    """
    for depth in (101, 301, 601, 901):
        res, echo = echo_of(paper_scene(depth=depth, velocity=0.05, exponent=exponent))
        f = echo_features(res.t, echo)
        tof = 2.0 * res.model.travel_time()[depth - 1]
        assert abs(f.onset_time / tof - 1) < 0.02
        assert abs(f.peak_time / tof - 1) < 0.02
        assert f.polarity == -1   # light reflector: the top grain first moves down


def test_heavy_reflector_echo_moves_top_grain_up():
    sc = paper_scene(depth=300, velocity=0.05).with_(impurities=[Impurity(depth=300, count=5, mass=3.0)])
    res, echo = echo_of(sc)
    assert echo_features(res.t, echo).polarity == 1


def test_reference_echo_sweep():
    """Independent reference simulation (velocity Verlet, dt = 2e-4): onset and peak of all 60 rows."""
    if not REFERENCE.exists():
        pytest.skip("shared reference not available")
    rows = list(csv.DictReader(REFERENCE.open()))
    assert len(rows) >= 60
    for row in rows:
        vi = float(row["vi"])
        res = simulate(paper_scene(depth=int(row["depth"]), velocity=vi, exponent=float(row["exponent"])))
        t, v = res.t, res.v
        quiet = np.abs(v) <= 0.02 * vi
        # end of the initial ringing: the first 0.3 time units without crossing the 2 % level
        run = np.convolve(quiet, np.ones(150, dtype=int), mode="valid")
        start = int(np.argmax(run == 150))
        onset = start + int(np.argmax(~quiet[start:]))
        window = (t >= t[onset]) & (t <= t[onset] + 1.5)
        peak = int(np.argmax(np.where(window, v, -np.inf)))
        assert abs(t[onset] - float(row["echo_onset_time"])) <= 0.0025
        assert v[peak] == pytest.approx(float(row["max_upward_top_velocity_in_echo"]), rel=1e-3)
        assert abs(t[peak] - float(row["time_of_that_peak"])) <= 0.0025


def test_loads_helpers_agree_with_closed_form():
    m = np.ones(10)
    loads = contact_loads(m, 1.0, 0.5)
    np.testing.assert_allclose(loads, 0.5 + np.arange(1, 11))
    d0 = static_overlaps(loads, 2.5 * 5657.0, 1.5)
    np.testing.assert_allclose(2.5 * 5657.0 * d0**1.5, loads, rtol=1e-13)


def test_free_chain_without_load_is_a_sonic_vacuum():
    """Zero gravity, no load, free bottom: overlaps vanish; the impulse still travels (Nesterenko)."""
    sc = Scene(chain=Chain(grains=60, gravity=0.0, bottom="free"),
               sensor=paper_scene().sensor.__class__(grains=(1, 30), duration=5.0))
    res = simulate(sc)
    assert np.all(np.isfinite(res.traces))
    assert np.max(-res.trace(30)) > 0.5 * 0.1   # a solitary wave keeps most of its amplitude


def test_damping_dissipates_and_costs_nothing_when_absent():
    sc = paper_scene(depth=300, velocity=0.05).with_(chain={"grains": 400}, sensor={"duration": 10.0})
    free = simulate(sc, snapshots=0.5)
    damped = simulate(sc.with_(chain={"damping": 5.0}), snapshots=0.5)
    e = damped.energy()
    assert np.all(np.diff(e) <= 1e-12 * e[0]) and e[-1] < 0.9 * e[0]
    assert np.max(np.abs(free.energy() - e[0])) <= 1e-6 * e[0]


def test_horizontal_chain_with_top_load():
    """Zero gravity with a top load: uniform precompression, constant sound speed, the echo still found."""
    sc = paper_scene(depth=None, velocity=0.05).with_(
        chain={"grains": 400, "gravity": 0.0, "top_load": 100.0},
        impurities=[Impurity(depth=200, count=5, mass=0.5)], sensor={"duration": "auto"})
    res, echo = echo_of(sc)
    model = res.model
    assert np.allclose(model.loads, 100.0)
    f = echo_features(res.t, echo)
    tof = 2.0 * model.travel_time()[199]
    assert f.polarity == -1 and abs(f.peak_time / tof - 1) < 0.03
