"""Coloured noise (1/f, 1/f², AR) and slow baseline drift: the object is found within a grain and covered (or a
severity-"warning" says why not), pristine coloured records report nothing, white records read as before."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from minefinder.base.errors import MinefinderError
from minefinder.echo.coloured import coloured_noise, smooth_drift
from minefinder.forward import pristine_twin, simulate
from minefinder.inversion import estimate
from minefinder.inversion.codes import warning_severity
from minefinder.inversion.detection import FALSE_ALARM
from minefinder.io.signal import as_signal
from minefinder.inversion.noise_model import with_noise_model
from minefinder.scene import Impurity, paper_scene

VI = 0.1
#: Echo of the light object at 500 (its leading-peak size): the scale of a pristine record's noise and drift.
REFERENCE = (500, 0.5)


@functools.lru_cache(maxsize=None)
def _clean(depth, mass, duration="auto"):
    """``(t, v, echo)`` of the paper's chain with a 5-grain object (``depth`` 0: none)."""
    sc = paper_scene(depth=None, velocity=VI).with_(
        impurities=[Impurity(depth=depth, count=5, mass=mass)] if depth else [], sensor={"duration": duration})
    r = simulate(sc)
    echo = r.v - pristine_twin(r).v if depth else np.zeros_like(r.v)
    return r.t, r.v, echo


def _record(depth, mass, kind, snr, drift, seed, phi=0.95, duration="auto"):
    """The clean record plus seeded ``kind`` noise of σ = echo peak / ``snr`` and a drift of ``drift`` × the echo
    peak (periods ≥ 5 time units)."""
    t, v, echo = _clean(depth, mass, duration)
    peak = float(np.max(np.abs(echo if depth else _clean(*REFERENCE)[2])))
    rng = np.random.default_rng(seed)
    noise = coloured_noise(kind, v.size, rng, phi=phi) * peak / snr
    base = smooth_drift(t, drift * peak, rng) if drift else 0.0
    return t, v + noise + base


def _warned(est):
    return any(warning_severity(w) == "warning" for w in est.warnings)


def _reading(est, depth):
    """"covered" (an echo within 1 grain whose interval holds ``depth``), "warned" or "missed"; and the count of
    other reported objects."""
    echoes = [e for e in est.to_dict()["echoes"]] if est.detected else []
    near = [e for e in echoes if abs(e["depth"] - depth) <= 1.0]
    covered = any(e["depth_interval"][0] <= depth <= e["depth_interval"][1] for e in near)
    return ("covered" if covered else "warned" if _warned(est) else "missed"), len(echoes) - len(near)


def test_ar_noise_and_a_drift_ten_times_the_echo():
    t, v = _record(300, 0.5, "ar1", 5, 10, seed=11, phi=0.95)
    est = estimate((t, v), VI)
    assert _reading(est, 300) == ("covered", 0)
    assert "noise_coloured" in est.warning_codes and not _warned(est)


def test_ar_noise_in_the_fitted_medium_is_not_read_as_a_medium():
    """Under the default fitted medium the free head-wave fit chased this noise (n = 4, s = 680, then refused with
    its impulse outside the table); its head wave does not establish a medium other than the table's."""
    t, v = _record(300, 0.5, "ar1", 5, 10, seed=11, phi=0.95)
    est = estimate((t, v), VI, medium="fit")
    assert _reading(est, 300) == ("covered", 0) and not _warned(est)
    assert "medium_unresolved" in est.warning_codes and est.medium["stiffness_basis"] == "table"
    lo, hi = est.medium["stiffness_scale_interval"]
    assert lo < 0.95 and hi > 1.05        # the stiffness the head wave leaves open stays in the intervals
    (d_lo, d_hi), (m_lo, m_hi) = est.depth_interval, est.depth_m_interval
    assert (m_hi - m_lo) / est.depth_m == pytest.approx((d_hi - d_lo) / est.depth, rel=0.01)   # metres follow


def test_a_heavy_object_under_pink_noise_and_drift():
    t, v = _record(150, 2.0, "pink", 5, 10, seed=12)
    assert _reading(estimate((t, v), VI), 150) == ("covered", 0)


def test_a_pristine_coloured_record_holds_nothing():
    t, v = _record(0, 0.5, "ar1", 5, 10, seed=13, phi=0.97, duration=12.0)
    est = estimate((t, v), VI)
    assert not est.detected and "noise_coloured" in est.warning_codes and not _warned(est)


@pytest.mark.parametrize("snr", [None, 20, 5])
def test_a_white_record_is_read_as_before(snr):
    """No drift and white noise: the noise model stays off (the estimate runs as it did without it)."""
    t, v, _ = _clean(300, 0.5)
    if snr is not None:
        t, v = _record(300, 0.5, "white", snr, 0, seed=14)
    assert with_noise_model(as_signal((t, v)), VI, None) is None
    est = estimate((t, v), VI)
    assert "noise_coloured" not in est.warning_codes and _reading(est, 300) == ("covered", 0)


FAMILY = [(d, m, kind, snr, drift) for d, m in ((150, 0.5), (400, 2.0), (650, 0.5), (850, 2.0))
          for kind in ("pink", "brown", "ar1") for snr, drift in ((1, 0), (3, 20), (10, 5), (10, 20))]


def _family_tally(cases, seed0, **options):
    """Read every case: each object within 1 grain and covered, or a severity-"warning"; no phantom without a
    warning. Returns the tally of readings."""
    tally = {}
    for k, (d, m, kind, snr, drift) in enumerate(cases):
        phi = 0.9 + 0.09 * ((k * 7) % 10) / 9
        try:
            est = estimate(_record(d, m, kind, snr, drift, seed=seed0 + k, phi=phi), VI, **options)
        except MinefinderError as e:
            pytest.fail(f"{(d, m, kind, snr, drift, phi)} refused: {e}")
        reading, phantoms = _reading(est, d)
        tally[reading] = tally.get(reading, 0) + 1
        assert reading != "missed", (d, m, kind, snr, drift, est.warning_codes)
        assert phantoms == 0 or _warned(est), (d, m, kind, snr, drift)
    return tally


@pytest.mark.slow
def test_coloured_noise_family(capsys):
    """Every object within 1 grain and covered, or a severity-"warning"; no phantom without a warning."""
    tally = _family_tally(FAMILY, 100)
    with capsys.disabled():
        print(f"\ncoloured-noise family ({len(FAMILY)} records): {tally}")


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="(850, 2.0, ar1, SNR 10, drift 5, seed 323): the record, cut 0.4 time units "
                   "after the wall's echo, is read in the table's medium with a light object of mass 0.05 at 994.4 "
                   "(mass_off_grid, a note) instead of the bottom at 1000; the other 23 records read right")
def test_coloured_noise_family_in_the_fitted_medium(capsys):
    """The family read as ``minefinder estimate`` reads by default (the medium fitted): the same standard."""
    tally = _family_tally(FAMILY[::2], 300, medium="fit")
    with capsys.disabled():
        print(f"\ncoloured-noise family in the fitted medium ({len(FAMILY[::2])} records): {tally}")


@pytest.mark.slow
def test_pristine_coloured_records_keep_the_false_alarm_rate(capsys):
    """≥ 30 pristine coloured records (1/f, 1/f², AR φ 0.9–0.99; noise σ = the reference echo / 1–10; drift up
    to 20× it): objects reported no more often than the stated rate allows (binomial, 1 % one-sided)."""
    from scipy.stats import binom

    n, hits = 36, 0
    for k in range(n):
        kind = ("pink", "brown", "ar1")[k % 3]
        snr, drift, phi = (1, 3, 10)[(k // 3) % 3], (0, 5, 20)[(k // 9) % 4 if k // 9 < 3 else 2], 0.9 + 0.01 * (k % 10)
        est = estimate(_record(0, 0.5, kind, snr, drift, seed=500 + k, phi=phi, duration=20.0), VI)
        hits += bool(est.detected)
    with capsys.disabled():
        print(f"\npristine coloured records: {hits} of {n} with an object (stated rate {FALSE_ALARM:g})")
    assert hits <= binom.isf(0.01, n, FALSE_ALARM)
