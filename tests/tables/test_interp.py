"""The table's interpolation helpers against direct computations."""

import warnings

import numpy as np
import pytest

from minefinder.tables.interp import hermite_apply, hermite_basis, hermite_eval, hermite_slopes
from minefinder.tables.model import catmull_rom


def test_hermite_rows_are_each_points_own_curve():
    """``rows`` picks each point's curve: the same numbers as every curve's value at the point, then the row."""
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.uniform(0.5, 2.0, 9))
    y = rng.normal(size=(6, x.size))
    s = hermite_slopes(x, y)
    xq = rng.uniform(x[0], x[-1], (40, 3))
    rows = rng.integers(0, 6, xq.shape)
    every = hermite_eval(x, y, s, xq)                          # (6, 40, 3)
    picked = hermite_apply(hermite_basis(x, xq), y, s, rows)
    assert picked.shape == xq.shape
    assert np.array_equal(picked, np.take_along_axis(every, rows[None], 0)[0])


def test_hermite_reproduces_a_cubic_exactly():
    """Exact slopes make the cubic Hermite interpolant exact for a cubic."""
    x = np.array([0.0, 0.7, 1.5, 3.0, 3.2])
    f = lambda q: 2 * q ** 3 - q ** 2 + 0.5 * q - 1          # noqa: E731
    df = lambda q: 6 * q ** 2 - 2 * q + 0.5                  # noqa: E731
    xq = np.linspace(0.0, 3.2, 57)
    assert np.allclose(hermite_eval(x, f(x), df(x), xq), f(xq), rtol=0, atol=1e-12)


def test_catmull_rom_is_exact_at_samples_and_zero_outside():
    y = np.sin(np.arange(50) * 0.3)
    t0, dt = 1.0, 0.25
    tk = t0 + dt * np.arange(50)
    assert np.allclose(catmull_rom(y, t0, dt, tk), y, rtol=0, atol=1e-15)
    out = catmull_rom(y, t0, dt, np.array([t0 - 1e-9, tk[-1] + 1e-9, -50.0, 1e9]))
    assert np.array_equal(out, np.zeros(4))
    # a quadratic's samples are interpolated exactly between interior samples (the scheme is third order)
    q = (np.arange(50) * 0.1) ** 2
    mid = t0 + dt * (np.arange(1, 47) + 0.37)
    assert np.allclose(catmull_rom(q, t0, dt, mid), ((mid - t0) / dt * 0.1) ** 2, rtol=0, atol=1e-12)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_catmull_rom_gives_zero_at_non_finite_times_without_warnings(bad):
    y = np.arange(10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = catmull_rom(y, 0.0, 1.0, np.array([bad, 2.5]))
        scalar = catmull_rom(y, 0.0, 1.0, 2.5)
    assert np.array_equal(out, [0.0, 2.5]) and np.ndim(scalar) == 0 and float(scalar) == 2.5
