"""Interpolation on a table's grids (numpy only): the bracketing cell of a point and cubic Hermite curves.

Used by the table's interpolant (:mod:`minefinder.tables.model`) and the inversion's bottom-echo model.
"""

from __future__ import annotations

import numpy as np


def bracket(grid, x):
    """Index ``i`` and weight ``w`` with ``x = (1-w)·grid[i] + w·grid[i+1]``; ``x`` must lie in the grid."""
    grid = np.asarray(grid, dtype=float)
    x = np.asarray(x, dtype=float)
    if grid.size == 1:
        return np.zeros(x.shape, dtype=int), np.zeros(x.shape)
    i = np.clip(np.searchsorted(grid, x, side="right") - 1, 0, grid.size - 2)
    w = (x - grid[i]) / (grid[i + 1] - grid[i])
    return i, w


def hermite_slopes(x, y):
    """Three-point finite-difference slopes of ``y`` (last axis) on a non-uniform grid ``x``."""
    n = x.size
    s = np.empty_like(y)
    if n == 1:
        return np.zeros_like(y)
    if n == 2:
        s[...] = ((y[..., 1] - y[..., 0]) / (x[1] - x[0]))[..., None]
        return s
    h0 = x[1:-1] - x[:-2]
    h1 = x[2:] - x[1:-1]
    d0 = (y[..., 1:-1] - y[..., :-2]) / h0
    d1 = (y[..., 2:] - y[..., 1:-1]) / h1
    s[..., 1:-1] = (h1 * d0 + h0 * d1) / (h0 + h1)
    s[..., 0] = d0[..., 0] + (d0[..., 0] - d1[..., 0]) * h0[0] / (h0[0] + h1[0])
    s[..., -1] = d1[..., -1] + (d1[..., -1] - d0[..., -1]) * h1[-1] / (h0[-1] + h1[-1])
    return s


def hermite_eval(x, y, s, xq):
    """Cubic Hermite interpolant of ``y`` (last axis on grid ``x``, slopes ``s``) at ``xq`` (broadcast)."""
    i, w = bracket(x, xq)
    h = x[i + 1] - x[i]
    w2, w3 = w * w, w * w * w
    h00, h10, h01, h11 = 2 * w3 - 3 * w2 + 1, w3 - 2 * w2 + w, -2 * w3 + 3 * w2, w3 - w2
    return h00 * y[..., i] + h10 * h * s[..., i] + h01 * y[..., i + 1] + h11 * h * s[..., i + 1]
