"""The chain's bottom: what its echo looks like for any chain length, to recognise it in a record.

A record's chain may have any length N; the tables are built on N = 1000. The bottom-echo data
``calibration/bottom-n<exponent>.npz`` (built by ``calibration/build_bottom.py`` for each shipped table's
medium) hold, for a geometric grid of chain lengths and the tables' vᵢ, the bottom echo's leading-peak time and
signed velocity and its waveform. :class:`BottomData` interpolates them (cubic Hermite in ln N of the time's
difference from the linear round trip and of the amplitude per unit impulse, linear in ln vᵢ); the chain
length itself is then fitted with the simulator (:func:`~.simfit.profile_bottom`).

Beyond the grid's longest chain (3500 grains) the data are continued by the chain's physics: the linear round
trip is the medium's own (:meth:`BottomData.reaching`; a power law in N without it), the leading peak's lead
over it linear in ln N and its amplitude a power law in N, from the grid's last two lengths. They only steer
the search (the bottom bank's arrivals, the wall lookup and the profile's start): the chain length reported
is the simulator's (:func:`~.simfit.profile_bottom`).
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import replace

import numpy as np

from ..tables.interp import bracket, hermite_eval, hermite_slopes
from .detection import TemplateBank, bank_entry


class BottomData:
    """Interpolating view of one medium's bottom-echo data (see the module docstring).

    Parameters
    ----------
    arrays : mapping
        The file's arrays: ``vi`` (V,), ``n_grid`` (K,), ``round_trip`` (K,), ``peak_time``, ``peak_velocity``
        (V, K), ``template`` (V, K, L), ``template_dt``, ``template_pre``.
    """

    def __init__(self, arrays):
        self.vi = np.asarray(arrays["vi"], dtype=float)
        self.n_grid = np.asarray(arrays["n_grid"], dtype=float)
        self.round_trip = np.asarray(arrays["round_trip"], dtype=float)
        self.peak_time = np.asarray(arrays["peak_time"], dtype=float)
        self.peak_velocity = np.asarray(arrays["peak_velocity"], dtype=float)
        self.template = np.asarray(arrays["template"], dtype=float)
        self.template_dt = float(arrays["template_dt"])
        self.template_pre = float(arrays["template_pre"])
        self._x = np.log(self.n_grid)
        self._y = np.stack([self.peak_time - self.round_trip[None, :], self.peak_velocity / self.vi[:, None]],
                           axis=1)                                   # (V, 2, K)
        self._s = hermite_slopes(self._x, self._y)
        self._curve = {}
        self._round_trip_beyond = None

    def reaching(self, round_trip):
        """A copy whose chains beyond the grid take their linear round trip from ``round_trip(n)`` (time units,
        the medium's own; see the module docstring)."""
        out = copy.copy(self)
        out._round_trip_beyond = round_trip
        out._curve = {}
        return out

    @property
    def longest(self) -> float:
        """Longest chain the wall lookup and the bank cover (grains): :data:`EXTRAPOLATE` × the grid's."""
        return float(self.n_grid[-1]) * EXTRAPOLATE

    def features(self, vi, n):
        """Leading-peak time and signed velocity of the bottom echo of a chain of ``n`` grains (float allowed;
        clipped to the grid's shortest, continued beyond its longest as the module docstring says)."""
        i, w = bracket(np.log(self.vi), math.log(vi))
        i, w = int(i), float(np.clip(w, 0.0, 1.0))
        x = math.log(n)
        xq = float(np.clip(x, self._x[0], self._x[-1]))
        rt = math.exp(float(np.interp(xq, self._x, np.log(self.round_trip))))
        val = np.zeros(2)
        for a, wa in ((i, 1 - w), (min(i + 1, self.vi.size - 1), w)):
            val += wa * hermite_eval(self._x, self._y[a], self._s[a], xq)
        if x <= self._x[-1] or self._x.size < 2:
            return rt + float(val[0]), float(val[1]) * vi
        dx = x - self._x[-1]
        step = self._x[-1] - self._x[-2]
        if self._round_trip_beyond is not None:
            rt = float(self._round_trip_beyond(n))
        else:
            rt *= math.exp(math.log(self.round_trip[-1] / self.round_trip[-2]) / step * dx)
        lead, amp = val
        for a, wa in ((i, 1 - w), (min(i + 1, self.vi.size - 1), w)):
            y = self._y[a]
            lead += wa * (y[0, -1] - y[0, -2]) / step * dx
            if y[1, -1] * y[1, -2] > 0:
                amp *= math.exp(wa * math.log(y[1, -1] / y[1, -2]) / step * dx)
        return rt + float(lead), float(amp) * vi

    def wall_at(self, vi, T):
        """(chain length whose bottom echo peaks at ``T``, that echo's signed peak velocity), or (None, None)
        outside the grid."""
        key = round(float(vi), 12)
        if key not in self._curve:
            ns = np.geomspace(self.n_grid[0], self.longest, 900)
            self._curve[key] = (ns, np.array([self.features(vi, n) for n in ns]))
        ns, TA = self._curve[key]
        if T < TA[0, 0] or T > TA[-1, 0]:
            return None, None
        return float(np.interp(T, TA[:, 0], ns)), float(np.interp(T, TA[:, 0], TA[:, 1]))

    def bank(self, vi, dt):
        """Bottom-echo templates of every grid length (nearest vᵢ) on a record's sample grid."""
        a = int(np.argmin(np.abs(np.log(self.vi) - math.log(vi))))
        T = np.array([self.features(vi, n)[0] for n in self.n_grid])
        L = self.template.shape[-1]
        k0 = int(math.floor(-self.template_pre / dt))
        tk = (k0 + np.arange(int(L * self.template_dt / dt) + 2)) * dt
        entries = []
        for k in range(self.n_grid.size):
            lo = 0.5 * (T[k - 1] + T[k]) if k > 0 else T[0] - 0.3
            hi = 0.5 * (T[k] + T[k + 1]) if k + 1 < T.size else T[k] + 0.5 * (T[k] - T[k - 1])
            x = (tk + self.template_pre) / self.template_dt
            s = np.interp(x, np.arange(L), self.template[a, k], left=0.0, right=0.0)
            entries.append(bank_entry(k0, s, lo, hi, dt, ("bottom", k, None)))
        # chains longer than the grid's: its longest chain's template, over their arrivals
        s = np.interp(x, np.arange(L), self.template[a, -1], left=0.0, right=0.0)
        lo = entries[-1]["hi"]
        entries.append(bank_entry(k0, s, lo, max(lo, self.features(vi, self.longest)[0]), dt,
                                  ("bottom", self.n_grid.size - 1, None)))
        return TemplateBank(dt, entries)

    @property
    def first_time(self) -> float:
        """Earliest bottom-echo peak time of the grid (any vᵢ)."""
        return float(np.min(self.peak_time))


#: The wall lookup and the bottom bank reach chains this many times longer than the grid's longest.
EXTRAPOLATE = 8.0

#: The wall's contact coefficient is an unknown of the record's model (a floor, a plate, a softer support):
#: a bottom's interval spans the readings of walls this many times stiffer and softer than the chain's.
WALL_STIFFNESS_RANGE = 10.0


def wall_stiffness_shifts(rm, objects, N, T, dT_dd, factor=WALL_STIFFNESS_RANGE, unbounded=None):
    """How far a chain of ``N`` grains read with the model's wall could lie from the truth when the wall is
    ``factor`` times stiffer or softer (grains, ``(stiffer, softer)``: truth = reading − shift).

    The bottom echo of each wall (``objects`` above it, integer depths) is simulated and its leading-peak time
    compared with the model wall's; a stiffer wall returns earlier, so it is read as a shorter chain.

    Parameters
    ----------
    rm : RecordModel
        The record's model (its base scene's wall is the one read with).
    objects : list of (float, float)
        (depth, mass ratio) of the fitted objects.
    N : int
        The chain length found.
    T : float
        Its echo's arrival (time units): the runs end a time unit after it.
    dT_dd : callable
        Round-trip time per grain at a depth (time units per grain).
    factor : float
        How many times stiffer and softer the walls tried are.
    unbounded : int, optional
        Length of a chain whose wall echoes only after the runs end (default
        :data:`~.simmodel.N_UNBOUNDED`).

    Returns
    -------
    (float, float)
    """
    from ..echo.features import lead_time
    from .object_shape import shaped, table_count
    from .simmodel import N_UNBOUNDED, RecordModel

    unbounded = N_UNBOUNDED if unbounded is None else int(unbounded)
    cfg = [(int(round(d)), m) for d, m in objects]
    ch = rm.base_scene.chain
    a_w = ch.wall_contact_coefficient if ch.wall_contact_coefficient is not None else ch.contact_coefficient
    dur = float(T) + 1.0
    times = []
    for f in (1.0, factor, 1.0 / factor):
        # the stiffer wall's contact rings faster: its model resolves its own stable step
        scene = replace(rm.base_scene, chain=replace(ch, wall_contact_coefficient=a_w * f))
        # objects of their own shape keep it (:mod:`.object_shape`)
        model = rm if f == 1.0 else shaped(RecordModel(scene, rm.vi, rm.t, count=table_count(rm),
                                                       contact_ratios=rm.contact_ratios, dt=rm.dt if f < 1.0 else None,
                                                       cache=rm.cache), getattr(rm, "shapes", ()))
        e = model.integer_signal(cfg, N, dur) - model.integer_signal(cfg, unbounded, dur)
        times.append(lead_time(e, model.fine))
    per_grain = float(dT_dd(N))
    return ((times[1] - times[0]) / per_grain, (times[2] - times[0]) / per_grain)


def bottom_data(table):
    """The shipped bottom-echo data of ``table``'s medium, or None when none ships for it.

    Data ship for the paper's medium only: a table of another medium (its base scene differs from the
    shipped table's of its exponent) gets None.
    """
    from ..tables.format import available_default_tables

    key = float(table.exponent)
    if key not in available_default_tables():
        return None
    if _shipped_chain(key) != repr(table.base_scene.chain):
        return None
    return _shipped_bottom(key)


@functools.lru_cache(maxsize=None)
def _shipped_chain(exponent: float) -> str:
    """The shipped table's chain (loading a table costs ~50 ms: it is compared once per process)."""
    from ..tables.format import shipped_table

    return repr(shipped_table(exponent).base_scene.chain)


@functools.lru_cache(maxsize=None)
def _shipped_bottom(exponent: float):
    """The shipped bottom-echo data of one exponent, or None when none ships."""
    from ..tables.format import shipped_table_dir

    path = shipped_table_dir() / f"bottom-n{exponent:g}.npz"
    if not path.is_file():
        return None
    with np.load(path, allow_pickle=False) as z:
        return BottomData({k: z[k] for k in z.files})
