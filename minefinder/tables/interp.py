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


def hermite_basis(x, xq):
    """The cubic Hermite basis on grid ``x`` at ``xq`` (broadcast): ``(i, c_y0, c_s0, c_y1, c_s1)``, the cell
    of each point and the weights of the values and slopes at its two ends (the slopes' scaled by the cell's
    width), so that the interpolant is ``c_y0·y[i] + c_s0·s[i] + c_y1·y[i+1] + c_s1·s[i+1]``. One basis serves
    every curve on the same grid and points (:func:`hermite_apply`)."""
    i, w = bracket(x, xq)
    h = x[i + 1] - x[i]
    w2, w3 = w * w, w * w * w
    return i, 2 * w3 - 3 * w2 + 1, (w3 - 2 * w2 + w) * h, -2 * w3 + 3 * w2, (w3 - w2) * h


def hermite_apply(basis, y, s, rows=None):
    """The interpolant of :func:`hermite_basis` applied to values ``y`` and slopes ``s`` (last axis on the
    grid). ``rows`` (integer array, broadcast with the points): for 2-D ``y`` and ``s``, take each point's
    curve from that row instead of returning every row's."""
    i, c_y0, c_s0, c_y1, c_s1 = basis
    if rows is None:
        return c_y0 * y[..., i] + c_s0 * s[..., i] + c_y1 * y[..., i + 1] + c_s1 * s[..., i + 1]
    return c_y0 * y[rows, i] + c_s0 * s[rows, i] + c_y1 * y[rows, i + 1] + c_s1 * s[rows, i + 1]


def hermite_eval(x, y, s, xq):
    """Cubic Hermite interpolant of ``y`` (last axis on grid ``x``, slopes ``s``) at ``xq`` (broadcast)."""
    return hermite_apply(hermite_basis(x, xq), y, s)
