"""The one interpolant of a calibration table: echo arrival, amplitude, waveform and pristine response
between grid points.

Arrival times are interpolated as the small, smooth difference from the linear round trip (cubic Hermite in
depth), amplitudes per unit impulse likewise, both linear in ln vᵢ and ln m; waveforms are the neighbouring
templates shifted to the interpolated arrival, scaled and blended; the pristine response is 4-point
Lagrange in ln vᵢ with its leave-one-out error as an error bound. :func:`table_model` builds it once per
table and caches it on the table.
"""

from __future__ import annotations

import math

import numpy as np

from ..physics import equilibrium as eq
from ..base.validate import positive
from ..base.errors import EstimateError, TableError
from .interp import bracket, hermite_apply, hermite_basis, hermite_slopes


# -- interpolation helpers (numpy only) -------------------------------------------------------------------

def _lagrange_weights(grid, x, points=4):
    """Indices and weights of ``points``-point Lagrange interpolation at scalar ``x`` (nearest stencil)."""
    grid = np.asarray(grid, dtype=float)
    k = min(points, grid.size)
    i0 = int(np.clip(np.searchsorted(grid, x) - k // 2, 0, grid.size - k))
    idx = np.arange(i0, i0 + k)
    w = np.ones(k)
    for a in range(k):
        for b in range(k):
            if a != b:
                w[a] *= (x - grid[idx[b]]) / (grid[idx[a]] - grid[idx[b]])
    return idx, w


def catmull_rom(y, t0, dt, tq):
    """Cubic (Catmull–Rom) interpolation of uniform samples at arbitrary times.

    Parameters
    ----------
    y : array_like, shape (n,)
        Samples at times ``t0 + k·dt``, ``k = 0 .. n-1``.
    t0, dt : float
        Time of the first sample and the sample interval.
    tq : array_like
        Query times (any shape).

    Returns
    -------
    ndarray, shape like ``tq``
        Exact at the samples; zero outside ``[t0, t0 + (n-1)·dt]``.
    """
    y = np.asarray(y, dtype=float)
    n = y.size
    x = (np.asarray(tq, dtype=float) - t0) / dt
    with np.errstate(invalid="ignore", over="ignore"):      # non-finite times: zero, set below
        k = np.floor(x)
        f = x - k
        k = k.astype(np.int64)
        # the four neighbours, the stencil clamped at the ends (``take``'s clip mode: no index arrays to build)
        p0, p1 = np.take(y, k - 1, mode="clip"), np.take(y, k, mode="clip")
        p2, p3 = np.take(y, k + 1, mode="clip"), np.take(y, k + 2, mode="clip")
        out = np.asarray(p1 + 0.5 * f * (p2 - p0 + f * (2 * p0 - 5 * p1 + 4 * p2 - p3 + f * (3 * (p1 - p2) + p3 - p0))))
    out[~((x >= 0) & (x <= n - 1))] = 0.0
    return out


# -- the table as an interpolating model --------------------------------------------------------------------

class TableModel:
    """Smooth interpolants of one calibration table (get it with :func:`table_model`, which caches it).

    Parameters
    ----------
    table : minefinder.tables.Table
        The calibration table (program units of its base scene).

    Raises
    ------
    TableError
        If a grid point of the table has no echo (NaN features).
    """

    def __init__(self, table):
        self.table = table
        self.exponent = float(table.exponent)
        self.vi = np.asarray(table.vi, dtype=float)
        self.log_vi = np.log(self.vi)
        self.depth = np.asarray(table.depth, dtype=float)
        self.mass = np.asarray(table.mass_ratio, dtype=float)
        self.log_m = np.log(self.mass)
        base = table.base_scene
        ch = base.chain
        tof = eq.chain_travel_time(np.full(ch.grains, ch.mass), ch.contact_coefficient, ch.exponent, ch.gravity,
                                   ch.top_load)
        self._tof_grid = np.arange(1, ch.grains + 1, dtype=float)
        self._tof = 2.0 * tof
        self.peak_time = np.asarray(table.peak_time, dtype=float)
        self.peak_velocity = np.asarray(table.peak_velocity, dtype=float)
        if not (np.all(np.isfinite(self.peak_time)) and np.all(np.isfinite(self.peak_velocity))):
            raise TableError("the calibration table has grid points without an echo (NaN features)")
        # Arrival time minus the linear round trip: small and smooth in depth, so cubic interpolation of it
        # is far more accurate than of the arrival time itself.
        self._dT = self.peak_time - self.round_trip(self.depth)[None, :, None]
        self._dT_s = hermite_slopes(self.depth, np.moveaxis(self._dT, 1, -1))
        self._dT_y = np.moveaxis(self._dT, 1, -1)                     # (V, M, D)
        # Amplitudes per unit impulse, interpolated in log|A| where the sign is constant along depth.
        self._A_y = np.moveaxis(self.peak_velocity / self.vi[:, None, None], 1, -1)
        self._A_s = hermite_slopes(self.depth, self._A_y)
        # Taper the last quarter of each template to zero (raised cosine): a waveform cut off abruptly would
        # make the fitted echo jump whenever a sample crosses the cut, and Gauss-Newton would oscillate.
        tmpl = np.asarray(table.template, dtype=float)
        L = tmpl.shape[-1]
        n_taper = max(L // 4, 1)
        taper = np.ones(L)
        taper[L - n_taper:] = 0.5 * (1 + np.cos(np.pi * (np.arange(n_taper) + 1) / n_taper))
        self.template = tmpl * taper
        self.template_dt = float(table.template_dt)
        self.template_pre = float(table.template_pre)
        self.onset_time = np.asarray(table.onset_time, dtype=float)
        self.sample_interval = float(table.sample_interval)
        self.pristine_v = np.asarray(table.pristine_v, dtype=float)
        self.pristine_norm = self.pristine_v / self.vi[:, None]
        self.pristine_t_end = (self.pristine_v.shape[1] - 1) * self.sample_interval
        self.wall_echo_time = np.asarray(table.wall_echo_time, dtype=float)
        self._pristine_err = self._leave_one_out_pristine()
        self.fits = getattr(table, "fits", {}) or {}

    # depth ↔ time --------------------------------------------------------------------------------------
    def round_trip(self, depth):
        """Linear round-trip time of flight (time units) to 1-based ``depth`` (fractional allowed, any shape)."""
        return np.interp(depth, self._tof_grid, self._tof)

    def check_vi(self, vi) -> float:
        """``vi`` as a float, checked to be a positive number inside the table's calibrated range.

        Raises
        ------
        EstimateError
            Otherwise (``parameter="vi"``).
        """
        vi = positive(vi, "vi", error=EstimateError, parameter="vi")
        lo, hi = self.vi[0], self.vi[-1]
        if vi < lo * (1 - 1e-9) or vi > hi * (1 + 1e-9):
            raise EstimateError(f"vi = {vi:g} lies outside the table's calibrated range [{lo:g}, {hi:g}]",
                                parameter="vi")
        return vi

    def vi_weights(self, vi) -> tuple[int, float]:
        """Index ``i`` and weight ``w`` of ``vi`` between grid values ``i`` and ``i+1`` (linear in ln vᵢ)."""
        i, w = bracket(self.log_vi, math.log(vi))
        return int(i), float(w)

    def bottom_onset(self, vi) -> float:
        """Onset of the bottom wall's echo (time units) for impulse ``vi``, linear in ln vᵢ between grid values."""
        return float(np.interp(math.log(vi), self.log_vi, self.wall_echo_time))

    def features(self, vi, depth, mass):
        """Predicted leading-peak time and signed velocity of the echo.

        Parameters
        ----------
        vi : float
            Impulse velocity.
        depth, mass : array_like
            Depths (grains) and mass ratios, broadcast together.

        Returns
        -------
        (ndarray, ndarray)
            Arrival time ``T`` (time units) and ``A`` (velocity units), of the broadcast shape.
        """
        depth, mass = np.broadcast_arrays(np.asarray(depth, dtype=float), np.asarray(mass, dtype=float))
        im, wm = bracket(self.log_m, np.log(mass))
        # 4-point Lagrange in ln vᵢ: the features bend in vᵢ enough that linear weights err by ~0.1 grain.
        iv, wv = _lagrange_weights(self.log_vi, math.log(vi))
        T = np.zeros(depth.shape)
        A = np.zeros_like(T)
        last = self.mass.size - 1
        # one Hermite basis in depth for every curve, each point's two bracketing mass curves only
        basis = hermite_basis(self.depth, depth)
        rows = [(np.minimum(im + off, last), wb) for off, wb in ((0, 1 - wm), (1, wm))]
        for a, wa in zip(iv, wv):
            if wa == 0:
                continue
            for b, wb in rows:
                T = T + wa * wb * hermite_apply(basis, self._dT_y[a], self._dT_s[a], b)
                A = A + wa * wb * hermite_apply(basis, self._A_y[a], self._A_s[a], b)
        return T + self.round_trip(depth), A * vi

    # waveforms ------------------------------------------------------------------------------------------
    def _leave_one_out_pristine(self):
        """Envelope of the pristine interpolation error per unit impulse, shape (P,)."""
        V = self.vi.size
        if V < 3:
            return np.full(self.pristine_norm.shape[1], 1e-3)
        errs = []
        for j in range(1, V - 1):
            others = [k for k in range(V) if k != j]
            idx, w = _lagrange_weights(self.log_vi[others], self.log_vi[j])
            guess = np.tensordot(w, self.pristine_norm[others][idx], axes=1)
            errs.append(np.abs(guess - self.pristine_norm[j]))
        env = np.max(errs, axis=0)
        # Spread over ±0.05 time units: the error's oscillation is not phase-locked to the new vᵢ.
        half = max(1, int(round(0.05 / self.sample_interval)))
        padded = np.pad(env, half, mode="edge")
        win = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
        return win.max(axis=1)

    def pristine(self, vi, t):
        """Pristine top velocity for impulse ``vi`` at times ``t`` and its error bound, both shape like ``t``."""
        idx, w = _lagrange_weights(self.log_vi, math.log(vi))
        norm = np.tensordot(w, self.pristine_norm[idx], axes=1)
        ds = self.sample_interval
        on_grid = np.allclose(t / ds, np.round(t / ds), atol=1e-6, rtol=0)
        if on_grid:
            k = np.clip(np.round(t / ds).astype(np.int64), 0, norm.size - 1)
            p, e = norm[k], self._pristine_err[k]
        else:
            p = catmull_rom(norm, 0.0, ds, t)
            e = np.interp(t, np.arange(norm.size) * ds, self._pristine_err)
        return vi * p, vi * e

    def pristine_curve(self, vi, t):
        """The pristine response to draw beside a record: :meth:`pristine` where the table has it, NaN after.

        Parameters
        ----------
        vi : float
            Impulse velocity (program units).
        t : array_like, shape (M,)
            Sample times of the record (program units).

        Returns
        -------
        ndarray, shape (M,)
            Pristine top-grain velocity (program units, up > 0); NaN past :attr:`pristine_t_end`.
        """
        t = np.asarray(t, dtype=float)
        keep = t <= self.pristine_t_end
        out = np.full(t.shape, np.nan)
        out[keep] = self.pristine(vi, t[keep])[0]
        return out

    def template_at(self, iv, idepth, imass, tq):
        """Calibrated echo waveform of grid point ``(iv, idepth, imass)`` at absolute times ``tq``."""
        t0 = self.onset_time[iv, idepth, imass] - self.template_pre
        return catmull_rom(self.template[iv, idepth, imass], t0, self.template_dt, tq)

    def echo(self, vi, depth, mass, t):
        """Predicted echo at ``(depth, mass)`` for impulse ``vi`` at times ``t``."""
        t0, step, y = self.echo_waveform(vi, depth, mass)
        return catmull_rom(y, t0, step, t)

    def echo_waveform(self, vi, depth, mass, oversample=4):
        """Predicted echo at ``(depth, mass)`` on a uniform grid: ``(t0, step, values)``.

        Neighbouring calibrated waveforms are shifted so their leading peaks coincide with the interpolated
        arrival time, scaled to the interpolated amplitude and blended (bilinear in depth and log m,
        linear in log vᵢ), on a grid ``oversample`` times finer than the templates'.
        """
        T, A = self.features(vi, depth, mass)
        T, A = float(T), float(A)
        iv, wv = self.vi_weights(vi)
        jd, wd = bracket(self.depth, depth)
        jm, wm = bracket(self.log_m, math.log(mass))
        jd, jm, wd, wm = int(jd), int(jm), float(wd), float(wm)
        step = self.template_dt / oversample
        before = float(np.max(self.peak_time - self.onset_time)) + self.template_pre
        n = int((before + self.template.shape[-1] * self.template_dt) / step) + 2
        t0 = T - before
        tq = t0 + step * np.arange(n)
        out = np.zeros(n)
        for a, wa in ((iv, 1 - wv), (iv + 1, wv)):
            if wa == 0 or a >= self.vi.size:
                continue
            for b, wb in ((jd, 1 - wd), (jd + 1, wd)):
                if wb == 0 or b >= self.depth.size:
                    continue
                for c, wc in ((jm, 1 - wm), (jm + 1, wm)):
                    if wc == 0 or c >= self.mass.size:
                        continue
                    shift = T - self.peak_time[a, b, c]
                    scale = A / self.peak_velocity[a, b, c]
                    out += wa * wb * wc * scale * self.template_at(a, b, c, tq - shift)
        return t0, step, out

    def depth_in_metres(self, depth):
        """Centre of grain 1 to the centre of grain ``depth`` at equilibrium, in metres (the table's medium, any
        depth: see :func:`depth_in_metres`)."""
        return depth_in_metres(self.table.base_scene, depth)

    def powerlaw_depth(self, vi, peak_velocity):
        """The paper's amplitude-only estimate ``d = (|v_r|/(vᵢ·R(vᵢ)))^(-1/(α+β))``, or None."""
        fits = self.fits
        apb = fits.get("alpha_plus_beta")
        rs = fits.get("R") or []
        if not apb or not rs or peak_velocity == 0:
            return None
        rv = np.array([r["vi"] for r in rs], dtype=float)
        rr = np.array([r["R"] for r in rs], dtype=float)
        order = np.argsort(rv)
        R = float(np.exp(np.interp(math.log(vi), np.log(rv[order]), np.log(rr[order]))))
        return float((abs(peak_velocity) / (vi * R)) ** (-1.0 / apb))


def depth_in_metres(scene, depth) -> float:
    """Centre of grain 1 to the centre of (1-based, fractional) grain ``depth`` of ``scene``'s chain at
    equilibrium (m); below its last grain (a record's chain may be longer than a table's base scene), in the
    chain continued by its own grains: the equilibrium above a grain does not depend on those below it."""
    if depth > scene.chain.grains:
        scene = scene.with_(chain={"grains": int(math.ceil(depth)) + 1})
    return scene.depth_in_metres(depth)


def table_model(table) -> TableModel:
    """The :class:`TableModel` of ``table``, built on first use and cached on the table as ``_table_model``."""
    model = getattr(table, "_table_model", None)
    if model is None:
        model = TableModel(table)
        try:
            object.__setattr__(table, "_table_model", model)
        except (AttributeError, TypeError):   # a table object that takes no attributes: rebuild each time
            pass
    return model
