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

Results come back unordered as they finish; the *parent* writes them to the checkpoint directory (one file per
run, each renamed into place complete), so remote workers need no shared file system. It writes them in batches
(:meth:`Checkpoint.add`): once :data:`FLUSH_RUNS` results are pending or :data:`FLUSH_SECONDS` after the last
write, and whenever the sweep stops, so a killed sweep loses at most the results that came in during its
last second (never more than ``FLUSH_RUNS - 1``).
Results never depend on the backend: each run is a deterministic function of its arguments.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.atomic import atomic_write_bytes
from ..base.validate import shown
from ..base.errors import CalibrationError
from .manifest import LOCK, MANIFEST, check_folder, is_temporary, remove_own, write_manifest

BACKENDS = ("serial", "loky", "threads", "dask")
_JOBLIB_NAMES = {"loky": "loky", "threads": "threading", "dask": "dask"}
#: Seconds to wait for a dask scheduler before calling it unreachable.
SCHEDULER_TIMEOUT = 10.0
#: :meth:`Checkpoint.add` writes the pending results once this many have come in, or once this many seconds
#: have passed since its last write (a file per run costs ~0.1 ms to write; syncing each to the disk would cost
#: ~5 ms of waiting, a quarter of a typical run).
FLUSH_RUNS = 64
FLUSH_SECONDS = 1.0
#: The one member of a checkpoint file: a structured record with a field per result entry.
RECORD = "__record__"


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


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity where the system has one, else all of them)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:       # not on Linux
        return os.cpu_count() or 1


def effective_jobs(n_jobs: int, backend: str | None = None, scheduler: str | None = None) -> int:
    """The workers a sweep starts: ``n_jobs`` with -1 resolved to, and anything larger capped at, the usable
    cores (:func:`usable_cores`) -- more processes or threads than cores only compete for them. A dask
    scheduler (``backend="dask"`` with ``scheduler``) is another machine's: its request is not capped."""
    cores = usable_cores()
    if n_jobs == -1:
        return cores
    if backend == "dask" and scheduler:
        return n_jobs
    return min(n_jobs, cores)


def threads_per_worker(backend: str, n_jobs: int, scheduler: str | None = None) -> int | None:
    """Threads each task of a sweep may use so that workers × threads = the usable cores (at least 1): all of
    them serially, one each when there are as many workers as cores. None for a dask scheduler, whose
    machines are not this one."""
    if backend == "dask" and scheduler:
        return None
    workers = 1 if backend == "serial" else effective_jobs(n_jobs, backend, scheduler)
    return max(1, usable_cores() // workers)


def jobs_note(n_jobs: int, backend: str | None = None, scheduler: str | None = None) -> str | None:
    """Why fewer workers than ``n_jobs`` run (None when they all do); for the sweep's result and its caller."""
    used = effective_jobs(n_jobs, backend, scheduler)
    if n_jobs == -1 or used >= n_jobs or backend == "serial":
        return None
    return (f"n_jobs = {n_jobs} is more than the {used} usable cores of this machine: {used} workers run "
            "(name a dask scheduler to use more machines)")


def warm_kernels(exponent: float = 2.5, method: str = "srkn4") -> None:
    """Compile (or load from the disk cache) the simulator's kernels in this process.

    Run once in the parent before fanning out, so loky workers find a filled cache and threads find
    compiled code, instead of every worker compiling for ~4 s.
    """
    from ..scene.schema import Chain, Scene, Sensor, Solver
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
        Workers (-1: all usable cores; more are capped at them, see :func:`effective_jobs`). Ignored by
        ``serial``; with ``dask`` the cluster decides.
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
    """A directory of finished results, one atomically written ``.npz`` per task key, locked by its run.

    ``manifest.json`` records the digest of the spec the results belong to, and every result stores it too
    (``__digest__``), so a resume can never mix results of two different sweeps. While a sweep runs it holds
    an exclusive lock (``fcntl.flock``) on ``<directory>/lock``, which records its PID, host and start time:
    a second sweep on the same directory is refused naming that process; a lock whose holder died (even by
    ``kill -9``) is released by the kernel and simply taken over.

    An existing directory is used only when it is this tool's checkpoint folder, checked before anything is
    written in it (:func:`.manifest.check_folder`): a symbolic link, a folder without the manifest or with
    files this tool does not write is refused naming it, never followed or emptied; only this tool's own
    files are ever removed from it.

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
        self._lock_fd, self._made_lock = None, False
        self._pending: list[tuple[str, bytes]] = []
        self._last_flush = time.monotonic()
        check_folder(self.directory)          # before anything is created in it: never a link or a foreign folder
        self.created = not os.path.lexists(self.directory)
        if self.created:
            try:
                self.directory.mkdir()
            except FileExistsError:          # another run made it first: the lock decides
                self.created = False
            except OSError as exc:
                raise CalibrationError(f"cannot create {shown(str(self.directory), 200)}: "
                                       f"{exc.strerror or exc}", parameter="out") from None
        try:
            self._lock(description)
            self._adopt(resume, description)
        except BaseException:
            self.release(remove_if_created=True)
            raise

    def _lock(self, description: str) -> None:
        import fcntl
        import socket

        lock_path = self.directory / LOCK
        for _ in range(3):
            made = not os.path.lexists(lock_path)
            try:
                fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0)
                             | getattr(os, "O_NOFOLLOW", 0), 0o644)
            except OSError as exc:
                raise CalibrationError(f"cannot lock {shown(str(self.directory), 200)}: {exc.strerror or exc}",
                                       parameter="out") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = _holder(fd)
                os.close(fd)
                raise CalibrationError(
                    f"{shown(str(self.directory), 200)} is in use by a running calibration (pid "
                    f"{holder.get('pid', '?')} on {holder.get('host', '?')}, started {holder.get('started', '?')}); "
                    "wait for it to finish or stop it", parameter="out") from None
            try:
                same = os.stat(lock_path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:        # the previous holder finished and removed the directory
                same = False
            if same:
                self._lock_fd, self._made_lock = fd, made
                info = {"pid": os.getpid(), "host": socket.gethostname(), "digest": self.digest,
                        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "description": description}
                os.ftruncate(fd, 0)
                os.pwrite(fd, json.dumps(info).encode(), 0)
                return
            os.close(fd)
            self.directory.mkdir(exist_ok=True)
        raise CalibrationError(f"cannot lock {shown(str(self.directory), 200)}: it keeps being removed",
                               parameter="out")

    def _adopt(self, resume: bool, description: str) -> None:
        found = check_folder(self.directory)        # again, now that the lock keeps other sweeps out
        where = shown(str(self.directory), 200)
        keys = self.keys()
        if not keys:
            # nothing finished yet (a fresh folder, or a sweep killed during its first run): start afresh,
            # removing only what this tool wrote
            self._remove_temporaries()
            write_manifest(self.directory, self.digest, description)
            return
        if found is None or not isinstance(found.get("digest"), str):
            raise CalibrationError(f"{where}/{MANIFEST} is corrupt (not a minefinder manifest): delete the "
                                   "directory", parameter="out")
        if not resume:
            raise CalibrationError(f"{where} holds checkpoints of an interrupted calibration: resume it "
                                   "(resume=True), or delete the directory", parameter="resume")
        if found["digest"] != self.digest:
            raise CalibrationError(f"{where} holds checkpoints of a different calibration spec (digest "
                                   f"{found['digest'][:12]}, this spec {self.digest[:12]}); delete it or write the "
                                   "table elsewhere", parameter="out")
        self._remove_temporaries()                  # left behind by a kill during a write
        if found["legacy"]:                         # an earlier version's manifest: the current format from now on
            write_manifest(self.directory, self.digest, str(found.get("description", description)),
                           found.get("created") if isinstance(found.get("created"), str) else None)

    def _remove_temporaries(self) -> None:
        for entry in os.scandir(self.directory):
            if is_temporary(entry.name) and entry.is_file(follow_symlinks=False):
                with contextlib.suppress(OSError):
                    os.unlink(entry.path)

    def path(self, key: str) -> Path:
        return self.directory / f"{key}.npz"

    def keys(self) -> set[str]:
        """Keys of the results on disk."""
        return {p.stem for p in self.directory.glob("*.npz") if not p.name.startswith(".")}

    def save(self, key: str, result: dict) -> None:
        """Write ``result`` (a dict of arrays and scalars) at once, atomically and synced to the disk, stamped
        with the sweep's digest (any results :meth:`add` holds are written first)."""
        self.flush()
        atomic_write_bytes(self.path(key), _pack(self.digest, result))

    def add(self, key: str, result: dict) -> None:
        """Queue ``result`` for the next batch write; write the batch if it is due (see :data:`FLUSH_RUNS`).

        The result is serialised at once (the caller may drop or reuse it). Each file of a batch is written
        under a hidden temporary name and renamed into place complete, so a killed process leaves finished
        results and temporary files (removed on resume), never a partial result. Files are not synced one by
        one: after a power failure a result whose data had not reached the disk fails its CRC check on
        resume and is run again.
        """
        self._pending.append((key, _pack(self.digest, result)))
        if len(self._pending) >= FLUSH_RUNS or time.monotonic() - self._last_flush >= FLUSH_SECONDS:
            self.flush()

    def flush(self) -> None:
        """Write every result :meth:`add` holds (each atomically renamed into place)."""
        pending, self._pending = self._pending, []
        written = 0
        try:
            for key, data in pending:
                _write_renamed(self.path(key), data)
                written += 1
        except BaseException:          # what was not written stays pending
            self._pending = pending[written:] + self._pending
            raise
        self._last_flush = time.monotonic()

    def load(self, key: str) -> dict | None:
        """The stored result, or None if it is missing or unreadable (then it is deleted and rerun).

        Raises
        ------
        CalibrationError
            The result belongs to another sweep (its digest differs): two runs' checkpoints were mixed.
        """
        path = self.path(key)
        try:
            with np.load(path, allow_pickle=False) as z:
                if z.files == [RECORD]:
                    rec = z[RECORD]
                    out = {k: (rec[k][()] if rec[k].ndim == 0 else rec[k]) for k in rec.dtype.names}
                else:                # one member per entry: the layout of earlier versions
                    out = {k: (z[k][()] if z[k].ndim == 0 else z[k]) for k in z.files}
        except FileNotFoundError:
            return None
        except Exception:            # noqa: BLE001 - any damage means: run it again
            with contextlib.suppress(OSError):
                path.unlink()
            return None
        if str(out.pop("__digest__", "")) != self.digest:
            raise CalibrationError(f"checkpoint {shown(str(path), 200)} belongs to another calibration spec (or "
                                   "an older minefinder): delete the directory and start again", parameter="out")
        return out

    def remove(self) -> None:
        """Delete the directory (after the table has been written) and release the lock."""
        self._pending = []
        remove_own(self.directory)
        self.release()

    def release(self, *, remove_if_created: bool = False) -> None:
        """Release the lock; with ``remove_if_created``, first delete a directory this run made and filled
        with nothing (so a refused or failed start leaves nothing behind)."""
        if self._pending and self._lock_fd is not None:
            with contextlib.suppress(OSError):     # keep what finished for a resume, if the disk lets us
                self.flush()
        if remove_if_created and self.created and self._lock_fd is not None and not self.keys():
            remove_own(self.directory)
        elif remove_if_created and self.created and self._lock_fd is None:
            with contextlib.suppress(OSError):     # empty unless another run took it over: then it is theirs
                os.rmdir(self.directory)
        elif remove_if_created and self._made_lock and self._lock_fd is not None:
            with contextlib.suppress(OSError):    # a refused start on someone else's directory: leave it as it was
                (self.directory / LOCK).unlink()
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None


def _pack(digest: str, result: dict) -> bytes:
    """``result`` and ``digest`` (as ``__digest__``) as the bytes of an ``.npz`` holding one structured record.

    One member instead of one per entry: a third of the time to write and a seventh to read, and every byte
    still under the zip's CRC.
    """
    arrays = {"__digest__": np.asarray(digest)}
    for k, v in result.items():
        if k in arrays:
            raise ValueError(f"a result may not have an entry named {k!r}")
        arrays[k] = np.asarray(v)
    rec = np.empty((), dtype=[(k, a.dtype, a.shape) for k, a in arrays.items()])
    for k, a in arrays.items():
        rec[k] = a
    buf = io.BytesIO()
    np.savez(buf, **{RECORD: rec})
    return buf.getvalue()


def _write_renamed(path: Path, data: bytes) -> None:
    """Write ``data`` to a hidden temporary file beside ``path`` and rename it onto ``path``."""
    tmp = path.with_name(f".{path.stem}.{os.urandom(4).hex()}.tmp{path.suffix}")
    try:
        with open(tmp, "xb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _holder(fd) -> dict:
    """The lock holder's record (pid, host, started), or {} while it is being written."""
    try:
        info = json.loads(os.pread(fd, 4096, 0) or b"{}")
    except (OSError, ValueError):
        return {}
    return info if isinstance(info, dict) else {}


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
