"""The simulator as the model of a record: the top-grain velocity of a chain holding given objects.

:class:`RecordModel` wraps :func:`minefinder.forward.simulate` for one record: a base scene (the medium: chain,
contact law, gravity; the table's, or a fitted one), the impulse ``vi``, the objects' grain count, one fixed
solver step (so the model is smooth in the mass ratio) and a fine sample grid (so echoes can be shifted by
fractions of a record sample).

Fractional depth (:meth:`RecordModel.blend`): the echo of object ``j`` at depth ``d = lo + f`` is the
time-aligned blend of its echoes at the integer depths ``lo`` and ``lo + 1``::

    e_f(t) = (1 − f)·e_lo(t − f·Δ) + f·e_hi(t + (1 − f)·Δ),   Δ = T_hi − T_lo

with ``e = sim(with j) − sim(without j)`` and ``T`` the leading-peak time of ``e``. It is exact at integer
depths and smooth in between.

Simulations are kept in a locked :class:`~.runcache.RunCache` (the process-wide one unless a model is handed
another): the same (medium, vᵢ, step, objects, N) is integrated once, and a longer run serves a shorter one.
Callers that know which runs they will read next (a fit's iteration, a profile's neighbours) hand them to
:meth:`RecordModel.prefetch`, which integrates them two at a time (:func:`~.runcache.map_pairwise`; the kernel
releases the GIL).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..base.errors import SceneError
from ..echo.features import lead_time
from ..tables.model import catmull_rom
from . import runcache
from .runcache import RUN_CACHE, RunCache, map_pairwise
from .source import instrument_key, model_probe

#: Finest sample interval of the model (record times are interpolated from it, cubic).
FINE_DS = 0.002
#: Chain length used while the bottom is unknown (the light cone makes its cost that of the reached part).
N_UNBOUNDED = 8000
#: Simulated durations are rounded up to multiples of this (time units), so nearby requests share a run.
DURATION_QUANTUM = 0.5
def clear_cache() -> None:
    """Forget every simulation in the process-wide cache."""
    RUN_CACHE.clear()


class RecordModel:
    """Forward model of one record (program units of ``base_scene``).

    Parameters
    ----------
    base_scene : minefinder.scene.Scene
        The medium; its chain length, impurities, sensor grid and solver are replaced, and its source's speed:
        a striker (its mass and contact kept) or the kick; the sensor's instrument (quantity, response, delay,
        gain) is kept.
    vi : float
        The source's speed: the kick's velocity, or the striker's speed.
    t : ndarray, shape (M,)
        The record's sample times (uniform, from 0).
    count : int
        Grains per object.
    dt : float, optional
        Solver step (srkn4) of every simulation; default the automatic step of the medium holding a
        mass-0.2 object (the stiffest contact the fits meet).
    contact_ratios : (float or None, float or None)
        The objects' contact law as the table that calibrated them has it: ``a`` between object grains and
        between an object grain and the host, as ratios to the medium's ``a`` (None: the medium's own).
    cache : RunCache, optional
        Where simulations are kept and looked up; default the process-wide :data:`~.runcache.RUN_CACHE`.
    """

    def __init__(self, base_scene, vi, t, count=5, dt=None, contact_ratios=(None, None),
                 cache: RunCache | None = None):
        self.cache = RUN_CACHE if cache is None else cache
        self.base_scene = base_scene
        self.vi = float(vi)
        self.t = np.asarray(t, dtype=float)
        self.count = int(count)
        self.contact_ratios = tuple(contact_ratios)
        ds = float(self.t[1] - self.t[0]) if self.t.size > 1 else FINE_DS
        self.fine = ds / math.ceil(ds / FINE_DS - 1e-9)
        self.n_sims = 0
        self.sim_time = 0.0
        if dt is None:
            from ..forward import resolve_solver

            probe = self._scene((), 1000, 5.0).with_(impurities=(self._impurity(500, 0.2),),
                                                     solver={"method": "srkn4", "dt": "auto"})
            dt = float(resolve_solver(probe)[1])
        self.dt = float(dt)
        # a run without objects depends on the medium, source and instrument alone: other grain counts share it;
        # of the sensor only its instrument counts (the model sets its grains and grid)
        self._key = (repr(base_scene.chain), repr(base_scene.layers), repr(base_scene.impulse.table()),
                     instrument_key(base_scene.sensor), base_scene.units, self.vi, self.dt, self.fine)
        self._object_key = (self.count, self.contact_ratios)
        #: The bottom's arrival between integer chain lengths (:class:`~.wall_arrival.WallShift`), or None.
        self.wall_shift = None

    def with_count(self, count):
        """The same model with ``count`` grains per object (same medium, vᵢ, samples, solver step and bottom)."""
        out = type(self)(self.base_scene, self.vi, self.t, count=count, dt=self.dt,
                         contact_ratios=self.contact_ratios, cache=self.cache)
        out.wall_shift = self.wall_shift
        return out

    def _impurity(self, depth, mass):
        from ..scene.schema import Impurity

        a = self.base_scene.chain.contact_coefficient
        own, host = self.contact_ratios
        return Impurity(depth=int(depth), count=self.count, mass=float(mass),
                        contact_coefficient=None if own is None else own * a,
                        host_contact_coefficient=None if host is None else host * a)

    def _scene(self, objects, grains, duration):
        imps = tuple(self._impurity(d, m) for d, m in objects)
        dt = getattr(self, "dt", None)
        impulse, sensor = model_probe(self.base_scene, self.vi)
        return self.base_scene.with_(chain={"grains": int(grains)}, impurities=imps, impulse=impulse,
                                     sensor=dict(sensor, sample_interval=self.fine, duration=float(duration),
                                                 grains=(1,)),
                                     solver={"method": "srkn4", "dt": dt if dt is not None else "auto"})

    def _request(self, objects, grains, duration):
        """Cache key, samples wanted and the run's (rounded-up) duration of one simulation request."""
        objs = tuple(sorted((int(d), round(float(m), 12)) for d, m in objects))
        objs = tuple(o for o in objs if o[0] + self.count - 1 < grains)
        n = int(round(duration / self.fine)) + 1
        run = math.ceil(duration / DURATION_QUANTUM + 1e-9) * DURATION_QUANTUM
        return self._key + (self._object_key if objs else ()) + (objs, int(grains)), n, objs, run

    def _run(self, objs, grains, run):
        from ..forward import simulate

        y = simulate(self._scene(objs, grains, run)).v.copy()
        self.cache.warm = True
        return y

    def fine_signal(self, objects, grains, duration):
        """Top-grain velocity on the fine grid from t = 0 to ``duration``, shape (K,).

        The chain of :attr:`wall_shift`'s length has its wall's echo (the run minus the unbounded chain's, the
        objects in both) arriving ``wall_shift.tau`` later than the simulation's: a bottom between integer
        lengths. Every other length is the simulation itself (:meth:`integer_signal`).

        Parameters
        ----------
        objects : sequence of (int, float)
            (depth, mass ratio) of each object; objects reaching past the chain's end are left out.
        grains : int
            Chain length N (rigid wall under grain N).
        duration : float
            Time units.
        """
        shift = self.wall_shift
        if shift is None or int(grains) != shift.grains or shift.tau == 0.0:
            return self.integer_signal(objects, grains, duration)
        objects = [o for o in objects if int(o[0]) + self.count - 1 < int(grains)]
        longer = float(duration) + abs(shift.tau) + 4 * self.fine
        y = self.integer_signal(objects, grains, longer)
        ref = self.integer_signal(objects, shift.unbounded, longer)
        n = int(round(duration / self.fine)) + 1
        k = min(y.size, ref.size)
        return ref[:n] + self.at(y[:k] - ref[:k], np.arange(n) * self.fine - shift.tau)

    def integer_signal(self, objects, grains, duration):
        """:meth:`fine_signal` of the simulation itself: the wall right under grain ``grains``."""
        key, n, objs, run = self._request(objects, grains, duration)
        hit = self.cache.get(key, n)
        if hit is not None:
            return hit
        t0 = time.perf_counter()
        y = self._run(objs, grains, run)
        self.sim_time += time.perf_counter() - t0
        self.n_sims += 1
        self.cache.put(key, y)
        return y[:n]

    def prefetch(self, requests):
        """Simulate, :func:`~.runcache.simulation_threads` at a time, the ``requests`` (``(objects, grains,
        duration)`` triples as :meth:`fine_signal` takes them) the cache cannot serve, so that the calls that
        follow are cache hits.

        The kernel releases the GIL, so independent runs share the cores. A request that fails (an object
        overlapping another or the wall) is skipped here: its own :meth:`fine_signal` call raises.
        """
        todo = {}
        shift = self.wall_shift
        if shift is not None:         # a shifted bottom is read against the unbounded chain with the same objects
            pad = abs(shift.tau) + 4 * self.fine
            requests = [r for o, g, d in requests for r in
                        (((o, g, d + pad), (o, shift.unbounded, d + pad)) if int(g) == shift.grains else ((o, g, d),))]
        for objects, grains, duration in requests:
            key, n, objs, run = self._request(objects, grains, duration)
            if self.cache.get(key, n) is None and (key not in todo or todo[key][2] < run):
                todo[key] = (objs, int(grains), run)
        if len(todo) < 2 or runcache.simulation_threads() < 2 or not self.cache.warm:
            return                    # one run (or a cold kernel, compiled once): nothing to share

        def job(item):
            try:
                return item[0], self._run(*item[1])
            except SceneError:
                return item[0], None

        t0 = time.perf_counter()
        items = list(todo.items())
        done = map_pairwise(job, items)
        self.sim_time += time.perf_counter() - t0
        for key, y in done:
            if y is not None:
                self.n_sims += 1
                self.cache.put(key, y)

    def at(self, y_fine, tq):
        """Fine-grid samples ``y_fine`` (from t = 0) interpolated at times ``tq`` (cubic; zero outside)."""
        return catmull_rom(y_fine, 0.0, self.fine, tq)

    def signal(self, objects, grains, sel=None, duration=None):
        """The model at the record's sample times (``sel``: a mask or slice of the samples), shape like them."""
        tq = self.t if sel is None else self.t[sel]
        duration = float(tq[-1]) + 2 * self.fine if duration is None else duration
        return self.at(self.fine_signal(objects, grains, duration), tq)

    def echo_pair(self, objects, j, grains, duration):
        """Echoes of object ``j`` at the integer depths ``lo = floor(d_j)`` and ``lo + 1`` (fine grid).

        Returns
        -------
        e_lo, e_hi : ndarray
            ``sim(objects) − sim(objects without j)`` with ``j`` at ``lo`` and at ``lo + 1``.
        T_lo, T_hi : float
            Their leading-peak times.
        """
        others = [o for i, o in enumerate(objects) if i != j]
        d, m = objects[j]
        lo = int(math.floor(d))
        ref = self.fine_signal(others, grains, duration)
        e_lo = self.fine_signal(others + [(lo, m)], grains, duration) - ref
        e_hi = self.fine_signal(others + [(lo + 1, m)], grains, duration) - ref
        return e_lo, e_hi, lead_time(e_lo, self.fine), lead_time(e_hi, self.fine)

    def blend(self, e_lo, e_hi, T_lo, T_hi, f, tq):
        """Time-aligned blend of two fine-grid echoes at fraction ``f`` in [0, 1], sampled at ``tq``."""
        D = T_hi - T_lo
        return (1.0 - f) * self.at(e_lo, tq - f * D) + f * self.at(e_hi, tq + (1.0 - f) * D)

    def echo(self, objects, j, grains, duration):
        """Echo of object ``j`` (integer depths, fine grid): the model with it minus the model without it."""
        others = [o for i, o in enumerate(objects) if i != j]
        a = self.fine_signal(objects, grains, duration)
        b = self.fine_signal(others, grains, duration)
        k = min(a.size, b.size)
        return a[:k] - b[:k]
