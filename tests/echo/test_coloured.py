"""Coloured noise and drift: the seeded draws, and the noise model chosen by evidence (off for white noise)."""

from __future__ import annotations

import numpy as np
import pytest

from minefinder.echo.coloured import coloured_noise, fit_noise_model, robust_baseline, smooth_drift

T = np.arange(10000) * 0.002


@pytest.mark.parametrize("kind", ["white", "pink", "brown", "ar1"])
def test_draws_are_seeded_and_unit_variance(kind):
    a = coloured_noise(kind, 5000, np.random.default_rng(1), phi=0.95)
    b = coloured_noise(kind, 5000, np.random.default_rng(1), phi=0.95)
    assert np.array_equal(a, b) and a.std() == pytest.approx(1.0, rel=0.05)


def test_red_noise_has_more_power_at_low_frequency():
    rng = np.random.default_rng(2)
    for kind in ("pink", "brown", "ar1"):
        x = coloured_noise(kind, 8192, rng, phi=0.95)
        p = np.abs(np.fft.rfft(x)) ** 2
        assert p[1:50].mean() > 10 * p[-1000:].mean(), kind


def test_drift_is_slow_and_scaled():
    d = smooth_drift(T, 0.3, np.random.default_rng(3))
    assert np.max(np.abs(d)) == pytest.approx(0.3)
    # periods of at least 5 time units: its curvature is bounded by (2π/5)² times its size
    assert np.max(np.abs(np.diff(d, 2))) / 0.002**2 <= 3 * (2 * np.pi / 5) ** 2 * 0.3


def test_white_noise_gets_the_white_model():
    for seed in range(5):
        nm = fit_noise_model(T, 1e-3 * np.random.default_rng(seed).standard_normal(T.size))
        assert not nm.coloured and not nm.has_drift
        assert nm.innovation_sigma == pytest.approx(1e-3, rel=0.1)


def test_ar_noise_and_drift_are_found():
    rng = np.random.default_rng(4)
    x = 1e-3 * coloured_noise("ar1", T.size, rng, phi=0.95) + smooth_drift(T, 0.05, rng)
    nm = fit_noise_model(T, x)
    assert nm.has_drift and nm.coloured
    assert -nm.ar[1] == pytest.approx(0.95, abs=0.03)
    w = nm.whiten(x - nm.baseline)
    # the whitened residual is white: its lag-one correlation is small
    assert abs(np.corrcoef(w[1:], w[:-1])[0, 1]) < 0.1


def test_an_echo_is_an_outlier_to_the_drift():
    rng = np.random.default_rng(5)
    echo = -0.01 * np.exp(-0.5 * ((T - 10.0) / 0.3) ** 2)
    drift = smooth_drift(T, 0.1, rng)
    base, _ = robust_baseline(T, drift + echo + 1e-3 * rng.standard_normal(T.size), 4.0)
    # the baseline follows the drift, not the echo: the echo survives its removal
    assert np.max(np.abs(base - drift)) < 0.25 * 0.01
