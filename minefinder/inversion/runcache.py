"""The simulations a record model has run, shared by the threads that fit it, and the worker that runs two at once.

:class:`RunCache` holds top-grain velocities keyed by the request that made them (medium, vᵢ, step, objects,
N), least recently used dropped past its byte budget; a longer run serves a shorter request. Every read and
write holds its lock: the fits call it from the calling thread and from the worker of :func:`map_pairwise` at
once. One process-wide instance, :data:`RUN_CACHE`, is the default of every :class:`~.simmodel.RecordModel`;
a caller that wants its own (a benchmark, a test) passes one in.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections import OrderedDict

import numpy as np

from ..base.errors import EstimateError

#: Most memory the process-wide cache holds (bytes).
CACHE_BYTES = 256 * 2**20

#: Simulations run at once by :func:`map_pairwise` (the kernel releases the GIL), unless the calling thread
#: asks for fewer (:func:`limited_threads`).
THREADS = max(1, min(2, os.cpu_count() or 1))

_LIMIT = threading.local()


def simulation_threads() -> int:
    """Simulations the calling thread runs at once: :data:`THREADS`, or its :func:`limited_threads` limit."""
    limit = getattr(_LIMIT, "threads", None)
    return THREADS if limit is None else min(THREADS, limit)


@contextlib.contextmanager
def limited_threads(threads: int | None):
    """Within the block, the calling thread runs at most ``threads`` simulations at once (None: no limit).

    The limit belongs to the thread that sets it, so several estimates sharing a process (a thread pool, a
    dask worker) each keep their own; a process pool of as many workers as cores sets 1 so that its workers
    do not compete for the cores with a second simulation each.
    """
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise EstimateError(f"threads must be a positive integer or None, got {threads!r}", parameter="threads")
    previous = getattr(_LIMIT, "threads", None)
    _LIMIT.threads = threads
    try:
        yield
    finally:
        _LIMIT.threads = previous


@contextlib.contextmanager
def single_threaded_blas():
    """Within the block, numpy's and scipy's BLAS run on one thread.

    An estimate's linear algebra is on small matrices (a few thousand rows by at most a few hundred columns),
    while :func:`map_pairwise` keeps both cores busy with simulations: a second BLAS thread only waits
    for a core, spinning, and on a loaded machine such spinning cost a fit-medium estimate a fifth of its CPU
    time. The results are those of one thread (the same on every machine). threadpoolctl ships with
    scikit-learn; without it the block runs unchanged.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:          # pragma: no cover - scikit-learn requires it
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


class RunCache:
    """A thread-safe least-recently-used store of simulated fine-grid signals.

    Parameters
    ----------
    max_bytes : int
        Budget of the stored arrays; the oldest are dropped past it (the newest is always kept).
    """

    def __init__(self, max_bytes: int = CACHE_BYTES):
        self.max_bytes = int(max_bytes)
        self._runs: OrderedDict = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        #: A simulation has completed in this process (the kernel is compiled or loaded), so runs can be shared
        #: between threads without two of them compiling it.
        self.warm = False

    def get(self, key, n: int) -> np.ndarray | None:
        """The first ``n`` samples stored under ``key``, or None when absent or shorter."""
        with self._lock:
            hit = self._runs.get(key)
            if hit is None or hit.size < n:
                return None
            self._runs.move_to_end(key)
            return hit[:n]

    def put(self, key, y: np.ndarray) -> None:
        """Store ``y`` under ``key`` (replacing what was there) and drop the oldest runs past the budget."""
        with self._lock:
            old = self._runs.pop(key, None)
            if old is not None:
                self._bytes -= old.nbytes
            self._runs[key] = y
            self._bytes += y.nbytes
            while self._bytes > self.max_bytes and len(self._runs) > 1:
                _, dropped = self._runs.popitem(last=False)
                self._bytes -= dropped.nbytes

    def clear(self) -> None:
        """Forget every stored run."""
        with self._lock:
            self._runs.clear()
            self._bytes = 0

    @property
    def nbytes(self) -> int:
        """Bytes of the stored arrays."""
        return self._bytes

    def __len__(self) -> int:
        return len(self._runs)


#: The process-wide cache every record model uses unless handed another.
RUN_CACHE = RunCache()


class _Worker:
    """The one worker thread :func:`map_pairwise` shares, made on first use under a lock."""

    def __init__(self):
        self._lock = threading.Lock()
        self._pool = None

    def submit(self, fn, *args):
        with self._lock:
            if self._pool is None:
                from concurrent.futures import ThreadPoolExecutor

                self._pool = ThreadPoolExecutor(max_workers=max(THREADS - 1, 1), thread_name_prefix="minefinder-sim")
            pool = self._pool
        return pool.submit(fn, *args)


_WORKER = _Worker()


def map_pairwise(fn, items, parallel=True, threads: int | None = None) -> list:
    """``[fn(x) for x in items]``, two at a time on :data:`THREADS` = 2 cores (the simulation kernel releases
    the GIL): the calling thread takes every other item, the shared worker thread the rest.

    ``fn`` must not itself wait on the shared worker (it is the only one): pass ``parallel=False`` inside.
    ``threads`` overrides :func:`simulation_threads` (1: run in the calling thread only).
    """
    items = list(items)
    threads = simulation_threads() if threads is None else threads
    if not parallel or threads < 2 or len(items) < 2:
        return [fn(x) for x in items]
    futures = {i: _WORKER.submit(fn, items[i]) for i in range(1, len(items), 2)}
    out = {i: fn(items[i]) for i in range(0, len(items), 2)}
    out.update({i: f.result() for i, f in futures.items()})
    return [out[i] for i in range(len(items))]
