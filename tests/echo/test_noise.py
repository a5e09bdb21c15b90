"""Tests of minefinder.echo.noise and the echo's lead time: the robust σ of a record and its block median."""

import numpy as np
import pytest

from minefinder.echo import block_noise, lead_time, mad_sigma, robust_sigma


def test_robust_sigma_reads_white_noise_under_a_smooth_echo(rng):
    t = np.arange(20_000) * 0.01
    noise = 0.02 * rng.standard_normal(t.size)
    echo = 5.0 * np.exp(-((t - 100.0) / 3.0) ** 2)            # smooth: barely moves the differences
    assert robust_sigma(noise + echo) == pytest.approx(0.02, rel=0.03)
    assert robust_sigma(noise + echo, centred=False) == pytest.approx(0.02, rel=0.03)
    assert robust_sigma(noise[:3]) == 0.0                      # fewer than 3 differences
    assert robust_sigma(noise[:3], min_differences=1) > 0.0


def test_mad_sigma_about_the_median_or_a_given_level(rng):
    x = 3.0 + 0.5 * rng.standard_normal(50_000)
    assert mad_sigma(x) == pytest.approx(0.5, rel=0.02)
    assert mad_sigma(x, centre=float(np.median(x))) == mad_sigma(x)
    assert mad_sigma(x, centre=0.0) == pytest.approx(1.4826 * 3.0, rel=0.02)


def test_block_noise_ignores_a_rough_stretch_the_whole_record_median_would_count(rng):
    r = 0.01 * rng.standard_normal(25_000)
    r[:10_000] += 0.2 * rng.standard_normal(10_000)            # 40 % of the record is far noisier
    assert robust_sigma(r) > 0.015                             # the whole-record median is pulled up
    assert block_noise(r) == pytest.approx(0.01, rel=0.1)
    assert block_noise(r[:2500]) == robust_sigma(r[:2500])     # fewer than 3 blocks: the whole record


def test_lead_time_is_the_sub_sample_time_of_the_leading_extremum():
    dt = 0.01
    t = np.arange(2000) * dt
    echo = -np.exp(-((t - 5.003) / 0.2) ** 2) + 0.2 * np.exp(-((t - 9.0) / 0.2) ** 2)
    assert lead_time(echo, dt) == pytest.approx(5.003, abs=2e-4)
    assert lead_time(np.zeros(10), dt) == 0.0
