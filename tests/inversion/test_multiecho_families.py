"""Families of records made with minefinder's own simulator, against the multi-echo estimate.

Every case is simulated here (nothing cached on disk) and estimated with :func:`minefinder.inversion.estimate`.
What every case must satisfy (:func:`_check`):

* every object is found within 1 grain of its depth, with the right reflector type;
* no extra object is reported;
* the bottom is found within 3 grains whenever the record reaches its echo (and is absent otherwise);
* nothing is silently wrong: a truth outside its reported 90 % interval (object depth, object mass or the
  bottom) is allowed only when a warning casts doubt on the numbers (:func:`_doubts`: a warning that only
  reports the record's reach or a replaced input vouches for the numbers and does not count). On noisy
  records a 90 % interval misses one truth in ten by design (the calibration test below measures that rate),
  so there the rule is the interval stretched to twice its half-widths, 3.3 σ (:func:`_within`);
* a pristine record (also one simulated with another integrator or step) is not detected.

Noisy records (SNR = |leading peak of the echo| / σ of seeded white noise): at SNR 10 and 3 the rules above
hold. At SNR 1 an object may legitimately be undetectable. The rule there (:func:`_check_low_snr`): either it
is detected and then within 1 grain *and* covered by its stretched interval (or warned about), or it is not detected,
and then the result says where it looked (``searched_depths`` holds the truth, and the summary states the
range with "no echo"). Whatever the SNR, no object may be reported farther than 1 grain from the truth
unless its (stretched) interval covers the truth and a warning is given (a wrong depth with a tight interval is the
failure this hunts for).

The long sweep is ``slow``; a few cases run by default (about a minute in all on a loaded 2-core machine).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from minefinder.forward import simulate
from minefinder.inversion import estimate
from minefinder.inversion.bottom import bottom_data
from minefinder.inversion.medium_estimate import estimate_in_medium
from minefinder.inversion.result import warning_code
from minefinder.scene import Impurity, paper_scene
from minefinder.tables import load_default_table
from minefinder.tables.model import table_model


def _scene(objects, vi=0.05, grains=1000, duration=30.0, exponent=2.5, solver=None, sample_interval=None, **chain):
    sensor = {"duration": float(duration)}
    if sample_interval is not None:
        sensor["sample_interval"] = float(sample_interval)
    kw = dict(chain={"grains": int(grains)}, impurities=[Impurity(depth=d, count=5, mass=m) for d, m in objects],
              sensor=sensor)
    if solver is not None:
        kw["solver"] = solver
    return paper_scene(depth=None, velocity=vi, exponent=exponent, **chain).with_(**kw)


def _record(objects, **kw):
    res = simulate(_scene(objects, **kw))
    return np.asarray(res.t, float), np.asarray(res.v, float)


def _echo_peak(objects, **kw):
    """|leading peak| of the record minus its pristine twin (the echo the SNR refers to)."""
    t, v = _record(objects, **kw)
    _, v0 = _record([], **kw)
    return float(np.max(np.abs(v - v0)))


def _bottom_time(vi, grains, exponent=2.5):
    bd = bottom_data(load_default_table(exponent))
    return bd.features(vi, grains)[0]


#: Codes of warnings that report a corrected input, the record's reach or the grain count fitted, not doubt
#: about a reported number: they do not excuse a truth outside its interval.
NOT_DOUBT = ("search_limited", "vi_replaced", "exponent_replaced", "count_fitted")


def _doubts(est):
    """The warnings that say a reported number may be off (see :data:`NOT_DOUBT`)."""
    return [w for w in est.warnings if warning_code(w) not in NOT_DOUBT]


def _covers(interval, x):
    lo, hi = interval
    return lo <= x <= hi


def _within(interval, x, noisy, log=False):
    """``x`` inside the 90 % interval; on a noisy record inside it stretched to twice its half-widths (3.3 σ:
    a 90 % interval misses 10 % of noisy truths by design, which the calibration test measures; beyond 3.3 σ
    a miss has probability 1e-3)."""
    lo, hi = (math.log(interval[0]), math.log(interval[1])) if log else interval
    x = math.log(x) if log else x
    if noisy:
        c = 0.5 * (lo + hi)
        lo, hi = c - (hi - lo), c + (hi - lo)
    return lo <= x <= hi


def _check(est, objects, grains=None, duration=None, vi=0.05, exponent=2.5, noisy=False):
    """The rules of the module docstring for a record whose echoes are all well above the noise."""
    s = est.summary()
    truths = sorted(objects)
    assert len(est.echoes) == len(truths), s
    for e, (d, m) in zip(est.echoes, truths):
        assert abs(e.depth - d) <= 1.0, s
        assert e.reflector == ("heavy" if m > 1 else "light"), s
        if not _within(e.depth_interval, d, noisy) or not _within(e.mass_ratio_interval, m, noisy, log=True):
            assert _doubts(est), f"silently wrong: truth ({d}, {m}) outside its interval, no warning\n{s}"
    if not truths:
        assert not est.detected, s
    if grains is not None:
        reaches = duration is not None and _bottom_time(vi, grains, exponent) + 0.5 < duration
        if reaches:
            assert est.bottom is not None and abs(est.bottom.depth - grains) <= 3, s
            if not _covers(est.bottom.depth_interval, grains):
                assert _doubts(est), f"silently wrong: bottom {grains} outside its interval, no warning\n{s}"
        elif duration is not None and _bottom_time(vi, grains, exponent) > duration:
            assert est.bottom is None, s


def _check_low_snr(est, d, m):
    """SNR 1: detected, near and covered (or warned) — or not detected, saying where it looked."""
    s = est.summary()
    for e in est.echoes:
        near = abs(e.depth - d) <= 1.0
        covered = _within(e.depth_interval, d, True)
        assert (near and (covered or _doubts(est))) or (covered and _doubts(est)), \
            f"object reported at a wrong depth with an interval that excludes the truth\n{s}"
    if not est.detected:
        lo, hi = est.searched_depths
        assert lo <= d <= hi, s
        assert "no echo" in s and "searched depths" in s, s


# -- families -------------------------------------------------------------------------------------------------

TWO_OBJECTS = {
    "light+light 300/600": [(300, 0.5), (600, 0.5)],
    "light+light 150/600": [(150, 0.5), (600, 0.5)],
    "light+light 200/700 (0.3, 0.6)": [(200, 0.3), (700, 0.6)],
    "heavy+light 310/640": [(310, 2.0), (640, 0.5)],
    "heavy+light 250/500 (3, 0.4)": [(250, 3.0), (500, 0.4)],
    "light+light 40 apart 400/440": [(400, 0.5), (440, 0.5)],
    "heavy+light 40 apart 600/640": [(600, 2.0), (640, 0.5)],
}

CHAIN_LENGTHS = {
    "N600 object 400": (600, [(400, 0.5)], 20.0),
    "N600 object 230": (600, [(230, 0.5)], 20.0),
    "N600 pristine": (600, [], 20.0),
    "N1500 object 900": (1500, [(900, 0.5)], 38.0),
    "N1500 light 300 heavy 800": (1500, [(300, 0.5), (800, 2.0)], 38.0),
    "N3000 object 500": (3000, [(500, 0.5)], 30.0),
    "N3000 pristine": (3000, [], 30.0),
}


def _between_echo_and_multiple(d, frac):
    """A duration ``frac`` of the way from the echo's arrival T to its first surface multiple (≈ 2T)."""
    T = float(table_model(load_default_table(2.5)).features(0.05, d, 0.5)[0])
    return T + frac * T


FIXED_DURATIONS = {
    "250 to t=25": (250, 25.0),
    "300 to t=25": (300, 25.0),
    "350 to t=25": (350, 25.0),
    "400 to t=25": (400, 25.0),
    "300 halfway to its multiple": (300, None),
    "500 halfway to its multiple": (500, None),
}

PRISTINE_SOLVERS = {
    "verlet dt=2e-4": ({"method": "verlet", "dt": 2e-4}, 1000),
    "verlet dt=1e-4": ({"method": "verlet", "dt": 1e-4}, 1000),
    "gear3 dt=1e-3": ({"method": "gear3", "dt": 1e-3}, 1000),
    "gear3 dt=5e-4": ({"method": "gear3", "dt": 5e-4}, 1000),
    "srkn4 dt=1e-3": ({"method": "srkn4", "dt": 1e-3}, 1000),
    "verlet dt=2e-4 N600": ({"method": "verlet", "dt": 2e-4}, 600),
}

OTHER_SOLVER_OBJECTS = {
    "verlet dt=2e-4 object 300": ({"method": "verlet", "dt": 2e-4}, [(300, 0.5)]),
    "gear3 dt=1e-3 heavy 450": ({"method": "gear3", "dt": 1e-3}, [(450, 2.0)]),
}

SNR_CASES = [(d, m, snr) for snr in (10.0, 3.0, 1.0) for d, m in ((300, 0.5), (700, 0.5), (250, 2.0), (600, 2.0))]

SAMPLE_INTERVALS = [(0.01, 450, 0.5), (0.02, 450, 0.5), (0.05, 450, 0.5), (0.1, 450, 0.5), (0.03, 600, 2.0)]

WRONG_VI = [(300, 1.05), (300, 0.95), (700, 1.05), (700, 0.95)]

EXPONENT3 = [(250, 0.5), (400, 0.5), (600, 2.0)]


#: Objects a few tens of grains above the wall (N = 1000), whose echoes run into the bottom's; the records of
#: ``tests/inversion/test_inversion.py``'s near-wall draws (exponent, depth, vᵢ, mass; duration "auto").
NEAR_WALL = [(2.5, 913, 0.0162, 0.6), (2.5, 937, 0.0142, 0.5), (2.5, 945, 0.1209, 0.4), (3.0, 931, 0.0732, 0.5),
             (3.0, 937, 0.0303, 0.5)]


def _case_count():
    return (len(NEAR_WALL) + len(TWO_OBJECTS) + len(CHAIN_LENGTHS) + len(FIXED_DURATIONS) + len(PRISTINE_SOLVERS)
            + len(OTHER_SOLVER_OBJECTS) + len(SNR_CASES) + len(SAMPLE_INTERVALS) + len(WRONG_VI) + len(EXPONENT3))


def test_family_case_count():
    assert _case_count() >= 40


# -- default run: a few cheap cases ---------------------------------------------------------------------------

def test_fast_two_objects_40_grains_apart_short_record():
    objects = [(400, 0.5), (440, 0.5)]
    est = estimate(_record(objects, duration=16.0), 0.05, exponent=2.5)
    _check(est, objects, 1000, 16.0)


def test_fast_pristine_gear3_not_detected():
    est = estimate(_record([], duration=15.0, solver={"method": "gear3", "dt": 1e-3}), 0.05, exponent=2.5)
    assert not est.detected and not est.echoes, est.summary()
    assert "no echo" in est.summary() and "searched depths" in est.summary()


def test_fast_coarse_samples_and_noise():
    t, v = _record([(300, 0.5)], duration=13.0, sample_interval=0.05)
    peak = _echo_peak([(300, 0.5)], duration=13.0, sample_interval=0.05)
    v = v + np.random.default_rng(11).normal(0.0, peak / 3.0, v.size)
    _check(estimate((t, v), 0.05, exponent=2.5), [(300, 0.5)], 1000, 13.0, noisy=True)


def test_fast_stiffer_medium_object_at_157():
    # The medium fit maps the record onto the table's medium; the object's fit must not be pulled off by a
    # host-like second fit of the model's own residual at 0.2 % of the echo.
    res = simulate(paper_scene(depth=157, velocity=0.1, contact_coefficient=5657 * 1.25))
    me = estimate_in_medium(res, 0.1, exponent=2.5)
    est = me.result()
    assert me.medium.stiffness_scale == pytest.approx(1.25, rel=1e-3)
    _check(est, [(157, 0.5)], vi=0.1)
    assert _covers(est.echoes[0].depth_interval, 157) or _doubts(est), est.summary()


# -- the long sweep -------------------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("objects", list(TWO_OBJECTS.values()), ids=list(TWO_OBJECTS))
def test_two_objects(objects):
    _check(estimate(_record(objects), 0.05, exponent=2.5), objects, 1000, 30.0)


@pytest.mark.slow
@pytest.mark.parametrize("exponent, depth, vi, mass", NEAR_WALL, ids=["913", "937", "945", "n3-931", "n3-937"])
def test_near_the_wall(exponent, depth, vi, mass):
    sc = paper_scene(depth=None, velocity=vi, exponent=exponent).with_(
        impurities=[Impurity(depth=depth, count=5, mass=mass)])
    res = simulate(sc)
    est = estimate(res, vi, exponent=exponent)
    _check(est, [(depth, mass)], 1000, float(res.t[-1]), vi=vi, exponent=exponent)
    assert not est.warnings, est.summary()      # a record the model explains: no warning that cries wolf


@pytest.mark.slow
@pytest.mark.parametrize("grains, objects, duration", list(CHAIN_LENGTHS.values()), ids=list(CHAIN_LENGTHS))
def test_chain_lengths(grains, objects, duration):
    est = estimate(_record(objects, grains=grains, duration=duration), 0.05, exponent=2.5)
    _check(est, objects, grains, duration)


@pytest.mark.slow
@pytest.mark.parametrize("depth, duration", list(FIXED_DURATIONS.values()), ids=list(FIXED_DURATIONS))
def test_fixed_durations(depth, duration):
    duration = _between_echo_and_multiple(depth, 0.5) if duration is None else duration
    est = estimate(_record([(depth, 0.5)], duration=duration), 0.05, exponent=2.5)
    _check(est, [(depth, 0.5)], 1000, duration)


@pytest.mark.slow
@pytest.mark.parametrize("solver, grains", list(PRISTINE_SOLVERS.values()), ids=list(PRISTINE_SOLVERS))
def test_pristine_other_solver_not_detected(solver, grains):
    duration = 30.0 if grains == 1000 else 20.0
    est = estimate(_record([], grains=grains, duration=duration, solver=solver), 0.05, exponent=2.5)
    _check(est, [], grains, duration)


@pytest.mark.slow
@pytest.mark.parametrize("solver, objects", list(OTHER_SOLVER_OBJECTS.values()), ids=list(OTHER_SOLVER_OBJECTS))
def test_objects_other_solver(solver, objects):
    est = estimate(_record(objects, duration=20.0, solver=solver), 0.05, exponent=2.5)
    _check(est, objects, 1000, 20.0)


@pytest.mark.slow
@pytest.mark.parametrize("depth, mass, snr", SNR_CASES, ids=[f"{d}-m{m}-snr{s:g}" for d, m, s in SNR_CASES])
def test_white_noise(depth, mass, snr):
    duration = float(table_model(load_default_table(2.5)).features(0.05, depth, mass)[0]) + 4.0
    t, v = _record([(depth, mass)], duration=duration)
    peak = _echo_peak([(depth, mass)], duration=duration)
    rng = np.random.default_rng(depth * 100 + int(10 * snr) + int(10 * mass))
    est = estimate((t, v + rng.normal(0.0, peak / snr, v.size)), 0.05, exponent=2.5)
    if snr >= 3:
        _check(est, [(depth, mass)], 1000, duration, noisy=True)
    else:
        _check_low_snr(est, depth, mass)


@pytest.mark.slow
@pytest.mark.parametrize("ds, depth, mass", SAMPLE_INTERVALS, ids=[f"ds{s:g}-{d}" for s, d, _ in SAMPLE_INTERVALS])
def test_sample_intervals(ds, depth, mass):
    duration = float(table_model(load_default_table(2.5)).features(0.05, depth, mass)[0]) + 4.0
    est = estimate(_record([(depth, mass)], duration=duration, sample_interval=ds), 0.05, exponent=2.5)
    _check(est, [(depth, mass)], 1000, duration)


@pytest.mark.slow
@pytest.mark.parametrize("depth, factor", WRONG_VI, ids=[f"{d}-vi×{f:g}" for d, f in WRONG_VI])
def test_wrongly_told_vi(depth, factor):
    est = estimate(_record([(depth, 0.5)], duration=25.0), 0.05 * factor, exponent=2.5)
    _check(est, [(depth, 0.5)], 1000, 25.0)
    assert "vi_replaced" in est.warning_codes, est.summary()
    assert est.vi == pytest.approx(0.05, rel=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("depth, mass", EXPONENT3, ids=[f"{d}-m{m}" for d, m in EXPONENT3])
def test_exponent_3_record_without_exponent(depth, mass):
    duration = float(table_model(load_default_table(3.0)).features(0.05, depth, mass)[0]) + 4.0
    est = estimate(_record([(depth, mass)], exponent=3.0, duration=duration), 0.05)
    assert est.exponent == 3.0, est.summary()
    _check(est, [(depth, mass)], 1000, duration, exponent=3.0)


# -- simulation-based calibration -----------------------------------------------------------------------------

SBC_CASES = 60


def _sbc_case(k):
    rng = np.random.default_rng(1000 + k)
    depth = int(rng.integers(40, 900))
    mass = float(math.exp(rng.uniform(math.log(0.25), math.log(4.0))))
    snr = float(math.exp(rng.uniform(math.log(5.0), math.log(50.0))))
    vi = float(math.exp(rng.uniform(math.log(0.02), math.log(0.15))))
    return depth, mass, snr, vi, rng


@pytest.mark.slow
def test_simulation_based_calibration_of_the_intervals():
    """90 % depth and mass intervals over random cases (seeded): depth 40–900, mass 0.25–4 (log-uniform),
    SNR 5–50, vᵢ 0.02–0.15. Coverage must lie in [85 %, 97 %]: at a true 90 %, 60 cases fall in that band
    with probability ≈ 0.85 (binomial), so a padded (100 %) or overconfident interval fails. A case not
    detected or detected at the wrong number of objects counts as not covered."""
    cov_d = cov_m = 0
    rows, z_d, z_m = [], [], []
    for k in range(SBC_CASES):
        depth, mass, snr, vi, rng = _sbc_case(k)
        duration = float(table_model(load_default_table(2.5)).features(vi, depth, mass)[0]) + 3.0
        t, v = _record([(depth, mass)], vi=vi, duration=duration)
        peak = _echo_peak([(depth, mass)], vi=vi, duration=duration)
        est = estimate((t, v + rng.normal(0.0, peak / snr, v.size)), vi, exponent=2.5)
        ok_d = ok_m = False
        if len(est.echoes) == 1:
            e = est.echoes[0]
            ok_d = _covers(e.depth_interval, depth)
            ok_m = _covers(e.mass_ratio_interval, mass)
            # standardised errors (the 90 % half-width is 1.645 σ), reported beside the coverage
            z_d.append((e.depth - depth) / ((e.depth_interval[1] - e.depth_interval[0]) / (2 * 1.6449)))
            z_m.append(math.log(e.mass_ratio / mass)
                       / (math.log(e.mass_ratio_interval[1] / e.mass_ratio_interval[0]) / (2 * 1.6449)))
        cov_d += ok_d
        cov_m += ok_m
        rows.append((depth, round(mass, 3), round(snr, 1), round(vi, 4), ok_d, ok_m,
                     est.echoes[0].depth if est.echoes else None))
    fd, fm = cov_d / SBC_CASES, cov_m / SBC_CASES
    print(f"SBC coverage: depth {fd:.3f}, mass {fm:.3f} over {SBC_CASES} cases; RMS standardised error: depth "
          f"{float(np.sqrt(np.mean(np.square(z_d)))):.3f}, ln mass {float(np.sqrt(np.mean(np.square(z_m)))):.3f}")
    for r in rows:
        print(r)
    assert 0.85 <= fd <= 0.97, (fd, [r for r in rows if not r[4]])
    assert 0.85 <= fm <= 0.97, (fm, [r for r in rows if not r[5]])
