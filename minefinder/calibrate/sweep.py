"""Fan a sweep of independent runs out over one core, all cores or a dask cluster, with checkpoints.

Backends (all through joblib, so the task code is the same everywhere):

``serial``
    In this process, one run after another (no pickling; the reference for the others).
``loky``
    joblib's default process pool. Each worker loads the numba kernels from the on-disk cache the parent
    filled when it warmed them (:func:`warm_kernels`), so no worker compiles.
``threads``
    joblib's thread pool. The kernels are compiled ``nogil=True``, so threads run in parallel; only the
    Python set-up of each run holds the GIL.
``dask``
    joblib's dask backend on a ``dask.distributed`` client: the scheduler at ``scheduler`` (``tcp://host:8786``)
    or, without one, a local cluster of threads bound to 127.0.0.1. Needs the ``cluster`` extra
    (``pip install minefinder[cluster]``). Remote workers need the same minefinder version installed; tasks carry
    their inputs (spec, pristine signal slices), so no shared file system is needed.

Results come back unordered as they finish; the *parent* writes each one to the checkpoint directory at once
(atomically), so remote workers need no shared file system and a killed sweep keeps every result that reached
the parent. Results never depend on the backend: each run is a deterministic function of its arguments.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._atomic import atomic_path, atomic_write_text
from ..errors import CalibrationError

BACKENDS = ("serial", "loky", "threads", "dask")
_JOBLIB_NAMES = {"loky": "loky", "threads": "threading", "dask": "dask"}
#: Seconds to wait for a dask scheduler before calling it unreachable.
SCHEDULER_TIMEOUT = 10.0
MANIFEST = "manifest.json"


@dataclass(frozen=True)
class Task:
    """One unit of work: ``func(*args)`` returning a dict of arrays and scalars, stored under ``key``."""

    key: str
    func: Callable
    args: tuple


def _call(task: Task):
    return task.key, task.func(*task.args)


def validate_backend(backend: str, n_jobs: int, scheduler: str | None = None) -> None:
    """Raise :class:`CalibrationError` for an unknown backend, ``n_jobs == 0`` or a misplaced scheduler."""
    if backend not in BACKENDS:
        raise CalibrationError(f"unknown backend {backend!r} (choose {', '.join(BACKENDS)})", parameter="backend")
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs == 0 or n_jobs < -1:
        raise CalibrationError(f"n_jobs must be a positive integer or -1 (all cores), got {n_jobs!r}",
                               parameter="n_jobs")
    if scheduler is not None and backend != "dask":
        raise CalibrationError("a scheduler address needs backend='dask'", parameter="scheduler")


def effective_jobs(n_jobs: int) -> int:
    """``n_jobs`` with -1 resolved to the number of usable cores."""
    if n_jobs == -1:
        try:
            return len(os.sched_getaffinity(0))
        except AttributeError:       # not on Linux
            return os.cpu_count() or 1
    return n_jobs


def warm_kernels(exponent: float = 2.5, method: str = "srkn4") -> None:
    """Compile (or load from the disk cache) the simulator's kernels in this process.

    Run once in the parent before fanning out, so loky workers find a filled cache and threads find
    compiled code, instead of every worker compiling for ~4 s.
    """
    from ..scene import Chain, Scene, Sensor, Solver
    from ..forward import simulate

    scene = Scene(chain=Chain(grains=16, exponent=exponent), sensor=Sensor(duration=0.05),
                  solver=Solver(method=method))
    simulate(scene, leading_peaks=True)
    simulate(scene)


@contextlib.contextmanager
def dask_client(scheduler: str | None, n_jobs: int) -> Iterator[object]:
    """A ``dask.distributed.Client``: connected to ``scheduler`` or to a new loopback-only local cluster.

    Raises
    ------
    CalibrationError
        dask is not installed, or the scheduler cannot be reached within :data:`SCHEDULER_TIMEOUT` seconds.
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise CalibrationError("backend='dask' needs dask[distributed]: pip install 'minefinder[cluster]'",
                               parameter="backend") from None
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise CalibrationError(f"cannot reach dask scheduler {scheduler!r}: {msg}") from None
    else:
        # Threads in this process (the kernels release the GIL); loopback only, no dashboard.
        cluster = LocalCluster(n_workers=1, threads_per_worker=effective_jobs(n_jobs), processes=False, protocol="tcp",
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_tasks(tasks: Iterable[Task], *, backend: str = "loky", n_jobs: int = -1, client=None
              ) -> Iterator[tuple[str, dict]]:
    """Run ``tasks`` and yield ``(key, result)`` as each finishes (in no particular order).

    Parameters
    ----------
    tasks : iterable of Task
    backend : {"serial", "loky", "threads", "dask"}
    n_jobs : int
        Workers (-1: all cores). Ignored by ``serial``; with ``dask`` the cluster decides.
    client : dask.distributed.Client, optional
        Required for ``backend="dask"`` (see :func:`dask_client`).
    """
    tasks = list(tasks)
    if not tasks:
        return
    if backend == "serial":
        for task in tasks:
            yield _call(task)
        return
    import joblib

    jobs = effective_jobs(n_jobs)
    if backend == "dask":
        if client is None:
            raise CalibrationError("backend='dask' needs a client (see minefinder.calibrate.sweep.dask_client)")
        jobs = -1
    with joblib.parallel_config(backend=_JOBLIB_NAMES[backend], n_jobs=jobs):
        par = joblib.Parallel(return_as="generator_unordered")
        yield from par(joblib.delayed(_call)(t) for t in tasks)


class Checkpoint:
    """A directory of finished results, one atomically written ``.npz`` per task key.

    ``manifest.json`` records the digest of the spec the results belong to, so a resume can never mix results
    of two different sweeps.

    Parameters
    ----------
    directory : Path
        Usually ``<out>.parts``.
    digest : str
        Identifies the sweep (e.g. :meth:`minefinder.calibrate.CalibrationSpec.digest`).
    resume : bool
        Reuse an existing directory of the same digest. Without it an existing directory is an error (it holds
        an interrupted sweep's work, which a fresh start would silently throw away).
    description : str
        Stored in the manifest for humans.
    """

    def __init__(self, directory, digest: str, *, resume: bool = False, description: str = ""):
        self.directory = Path(directory)
        self.digest = digest
        manifest = self.directory / MANIFEST
        if self.directory.exists() and not self.keys():
            # nothing finished yet (e.g. a sweep killed during its first run): nothing to lose, start afresh
            self.remove()
        if self.directory.exists():
            if not resume:
                raise CalibrationError(f"{str(self.directory)!r} holds checkpoints of an interrupted calibration: "
                                       "resume it (resume=True), or delete the directory", parameter="resume")
            try:
                found = json.loads(manifest.read_text(encoding="utf-8")).get("digest")
            except (OSError, ValueError, AttributeError):
                found = None
            if found != digest:
                raise CalibrationError(f"{str(self.directory)!r} holds checkpoints of a different calibration "
                                       "spec; delete it or write the table elsewhere", parameter="out")
            for stale in self.directory.glob(".*.tmp*"):      # left behind by a kill during a write
                with contextlib.suppress(OSError):
                    stale.unlink()
        else:
            self.directory.mkdir(parents=True)
            atomic_write_text(manifest, json.dumps({"digest": digest, "description": description,
                                                    "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}, indent=1))

    def path(self, key: str) -> Path:
        return self.directory / f"{key}.npz"

    def keys(self) -> set[str]:
        """Keys of the results on disk."""
        return {p.stem for p in self.directory.glob("*.npz") if not p.name.startswith(".")}

    def save(self, key: str, result: dict) -> None:
        """Write ``result`` (a dict of arrays and scalars) atomically."""
        arrays = {k: np.asarray(v) for k, v in result.items()}
        with atomic_path(self.path(key)) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)

    def load(self, key: str) -> dict | None:
        """The stored result, or None if it is missing or unreadable (then it is deleted and rerun)."""
        path = self.path(key)
        try:
            with np.load(path, allow_pickle=False) as z:
                return {k: (z[k][()] if z[k].ndim == 0 else z[k]) for k in z.files}
        except FileNotFoundError:
            return None
        except Exception:            # noqa: BLE001 - any damage means: run it again
            with contextlib.suppress(OSError):
                path.unlink()
            return None

    def remove(self) -> None:
        """Delete the directory (after the table has been written)."""
        shutil.rmtree(self.directory, ignore_errors=True)


class SweepReport:
    """Counts finished runs and passes ``(done, total, fresh)`` to a progress callback (or to nobody)."""

    def __init__(self, total: int, done: int, callback: Callable[[int, int, int], None] | None):
        self.total, self.done, self._callback = total, done, callback or None
        if self._callback is not None:
            self._callback(done, total, 0)

    def advance(self, fresh: int) -> None:
        self.done += 1
        if self._callback is not None:
            self._callback(self.done, self.total, fresh)
