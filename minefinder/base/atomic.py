"""Atomic file output shared by every module that writes files (signals, tables, plots).

A file written through these helpers is either absent / unchanged or complete: the data go to a
temporary file in the *same directory* as the target, which is flushed, ``fsync``-ed and then renamed
onto the target with :func:`os.replace` (atomic on POSIX and on Windows for files on one volume).
If anything fails in between, the temporary file is removed and the target is left untouched.

Notes
-----
* The temporary file is named ``.<stem>.<random>.tmp<suffix>``: it is hidden, recognisable if a crash
  (power loss, ``SIGKILL``) ever leaves one behind, and it keeps the target's suffix so libraries that
  pick a format from the file name (``matplotlib.savefig``, ``numpy.savez``) behave as for the target.
* The new file gets the permission bits of the file it replaces, or ``0o666 & ~umask`` for a new file
  (not the ``0o600`` of :func:`tempfile.mkstemp`).
* A target that is a symbolic link or a directory is refused (:class:`~minefinder.base.errors.OutputError`):
  renaming over a link would silently replace the user's link, following it would bypass it. A target that
  is an existing device or FIFO (``/dev/null``, a pipe) is written *through*: opened and written in place,
  never renamed over (that would delete the device node); a FIFO without a reader is refused, not waited on.
* Failures raise :class:`OSError` naming the *target* (never the temporary file) and re-raise whatever the
  caller's code raised; turning an ``OSError`` into a typed error is the caller's job.
* :func:`check_outputs` checks every output of a command before any work: its directory exists, it is not a
  link or a directory, and it is neither an input nor another output (same resolved path or same inode).
* :func:`atomic_paths` writes several outputs all or nothing: none is renamed into place unless every one
  was written.
* :func:`terminate_as_interrupt` makes ``SIGTERM`` raise :class:`KeyboardInterrupt` like ``SIGINT``, so the
  temporary files of a terminated write are removed as those of an interrupted one.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import os
import signal
import stat
import tempfile
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path

from .validate import shown
from .errors import OutputError

__all__ = ["atomic_path", "atomic_paths", "atomic_write_bytes", "atomic_write_text", "check_output_folder",
           "check_outputs", "terminate_as_interrupt"]

_UMASK_LOCK = threading.Lock()


@functools.lru_cache(maxsize=1)
def process_umask() -> int:
    """The process's file-creation mask, read once when a new file first needs it (nothing runs at import).

    Linux reports it in ``/proc/self/status``; elsewhere it can only be read by setting it, which is done
    once, under a lock, and restored at once.
    """
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    with _UMASK_LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask

_MAX_PREFIX_STEM = 100  # keep temporary names well below the usual 255-byte file-name limit


def _fsync_file(path: Path) -> None:
    """Flush the data of the file at `path` to stable storage."""
    fd = os.open(path, os.O_RDWR | getattr(os, "O_BINARY", 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(directory: Path) -> None:
    """Best-effort ``fsync`` of a directory so a completed rename survives a crash (POSIX only)."""
    if os.name != "posix":
        return
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _target_mode(target: Path) -> int:
    """Permission bits the new file should get."""
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except OSError:
        return 0o666 & ~process_umask()


def _renamed(exc: OSError, target: Path) -> OSError:
    """``exc`` naming the user's ``target`` instead of whatever file the failing call was given."""
    return OSError(exc.errno, exc.strerror or str(exc), str(target))


def _through_kind(target: Path) -> str | None:
    """``None`` for an absent or regular target; ``"device"`` or ``"fifo"`` to write through; else refuse."""
    try:
        st = os.lstat(target)
    except (FileNotFoundError, NotADirectoryError):
        return None     # creating the temporary file will say what is missing
    except OSError as exc:
        raise _renamed(exc, target) from None
    if stat.S_ISLNK(st.st_mode):
        raise OSError(errno.ELOOP, "is a symbolic link; refusing to replace it (give the file it points to, or "
                      "another name)", str(target))
    if stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(errno.EISDIR, "is a directory; give a file name", str(target))
    if stat.S_ISREG(st.st_mode):
        return None
    if stat.S_ISCHR(st.st_mode):
        return "device"
    if stat.S_ISFIFO(st.st_mode):
        return "fifo"
    raise OutputError(f"{shown(str(target), 200)} is a block device or socket; refusing to write to it")


@contextlib.contextmanager
def _write_through(target: Path, kind: str) -> Iterator[Path]:
    if kind == "fifo":   # a pipe without a reader would block forever: refuse instead
        try:
            fd = os.open(target, os.O_WRONLY | os.O_NONBLOCK)
        except OSError:
            raise OutputError(f"{shown(str(target), 200)} is a FIFO with no reader; refusing to wait for one"
                              ) from None
        os.close(fd)   # the reader stays; the caller reopens it blocking
    try:
        yield target
    except OSError as exc:
        raise _renamed(exc, target) from None


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path that is renamed onto `path` when the ``with`` block succeeds.

    The temporary file already exists (empty) when the block starts; the block may open it, or hand
    its name to a library (``np.savez``, ``fig.savefig``, ...), and may overwrite it freely.  On normal
    exit the file is ``fsync``-ed and atomically renamed onto `path`; if the block raises (any
    exception, including ``KeyboardInterrupt``) or the rename fails, the temporary file is removed,
    `path` is left as it was, and the exception propagates.  An existing device or FIFO at `path` is
    yielded itself (written through, nothing renamed).

    Parameters
    ----------
    path : str or os.PathLike
        Final destination.  Its directory must exist.

    Yields
    ------
    pathlib.Path
        Temporary file in the same directory as `path`, with the same suffix (or `path` itself for a
        device or FIFO).

    Raises
    ------
    OutputError
        `path` is a block device or socket, or a FIFO without a reader.
    OSError
        `path` is a symbolic link (``ELOOP``) or a directory (``EISDIR``): callers turn it into their typed
        error naming the path.
        If the temporary file cannot be created (missing or read-only directory, ...), written, or the
        rename fails; the error names `path`.

    Examples
    --------
    >>> with atomic_path("figure.png") as tmp:          # doctest: +SKIP
    ...     fig.savefig(tmp)
    """
    target = Path(os.fspath(path))
    kind = _through_kind(target)
    if kind is not None:
        with _write_through(target, kind) as through:
            yield through
        return
    directory = target.parent
    stem = target.stem[:_MAX_PREFIX_STEM]
    mode = _target_mode(target)
    # A ^C or SIGTERM between the file's creation and the cleanup's ``try`` would leave it behind: the signals
    # wait until the name is held, and are raised (if they came meanwhile) inside the ``try``.
    deferred = _defer_signals()
    try:
        fd, name = tempfile.mkstemp(dir=directory, prefix=f".{stem}.", suffix=f".tmp{target.suffix}")
        os.close(fd)
    except OSError as exc:
        _restore_signals(deferred)
        raise _renamed(exc, target) from None
    except BaseException:
        _restore_signals(deferred)
        raise
    tmp = Path(name)
    try:
        try:
            _restore_signals(deferred)
            yield tmp
            _fsync_file(tmp)  # before chmod: the final mode may be read-only
            with contextlib.suppress(OSError):  # chmod may be unsupported (some network file systems)
                os.chmod(tmp, mode)
            if _through_kind(target) is not None:   # became a device or FIFO meanwhile: never rename over it
                raise OutputError(f"{shown(str(target), 200)} changed into a device or FIFO while writing")
            os.replace(tmp, target)
        except OSError as exc:
            raise _renamed(exc, target) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(directory)


class _Abandoned(Exception):
    """Thrown into the contexts of outputs not to be renamed into place (never escapes this module)."""


def _abandon(managers) -> None:
    """Remove the temporary files of ``managers`` (``atomic_path`` contexts) without renaming them."""
    for manager in managers:
        with contextlib.suppress(_Abandoned):
            manager.__exit__(_Abandoned, _Abandoned(), None)


@contextlib.contextmanager
def atomic_paths(*paths: str | os.PathLike[str] | None) -> Iterator[tuple[Path | None, ...]]:
    """Temporary paths for several outputs, renamed onto them only when the ``with`` block succeeds.

    As :func:`atomic_path` for each of ``paths`` (None: that output is not written, None is yielded for it),
    with one difference: if the block raises, *no* output is replaced, not only the one being written, and
    the block's exception propagates unchanged. The renames at the end follow one another (each atomic, the
    set not), after every output was written. A device or FIFO among ``paths`` is yielded itself, for the
    writer to write through (see :func:`atomic_path`): what went through it cannot be taken back.

    Examples
    --------
    >>> with atomic_paths("a.csv", "b.png") as (a, b):     # doctest: +SKIP
    ...     write_signal(a, signal); fig.savefig(b)
    """
    managers, temporaries = [], []
    try:
        for p in paths:
            target = None if p is None else Path(os.fspath(p))
            if target is None or _through_kind(target) is not None:
                temporaries.append(target)
                continue
            manager = atomic_path(target)
            deferred = _defer_signals()     # a signal after the file's creation finds its manager listed
            try:
                temporaries.append(manager.__enter__())
                managers.append(manager)
            finally:
                _restore_signals(deferred)
        yield tuple(temporaries)
    except BaseException:
        _abandon(managers)
        raise
    for i, manager in enumerate(managers):
        try:
            manager.__exit__(None, None, None)
        except BaseException:
            _abandon(managers[i + 1:])
            raise


_DEFERRED = (signal.SIGINT, signal.SIGTERM)


def _defer_signals():
    """Hold ``SIGINT`` and ``SIGTERM`` until :func:`_restore_signals` (called with this return value).

    Python runs signal handlers in the main thread whichever thread the kernel delivers a signal to, so a
    thread's signal mask cannot hold them while other threads run: the handlers themselves are swapped for
    ones that only record the signal. Off the main thread (where no handler runs) nothing is changed."""
    if threading.current_thread() is not threading.main_thread():
        return None
    received = []
    previous = {}
    try:
        for signum in _DEFERRED:
            previous[signum] = signal.signal(signum, lambda num, frame: received.append(num))
    except (ValueError, OSError):       # an interpreter that manages signals itself
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        return None
    return previous, received


def _restore_signals(deferred) -> None:
    """Undo :func:`_defer_signals` and handle, as the previous handlers would have, the signals held."""
    if deferred is None:
        return
    previous, received = deferred
    for signum, handler in previous.items():
        signal.signal(signum, signal.SIG_DFL if handler is None else handler)
    for signum in dict.fromkeys(received):
        handler = previous.get(signum)
        if callable(handler):
            handler(signum, None)
        elif handler == signal.SIG_DFL or handler is None:
            os.kill(os.getpid(), signum)        # the default action (SIGINT's default handler is callable)


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt(f"terminated by signal {signum}")


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Within the block, ``SIGTERM`` raises :class:`KeyboardInterrupt` (as ``SIGINT`` does), so ``finally``
    clauses and :func:`atomic_path` clean up a terminated run; the previous handler is restored after.

    Only in the main thread (the only one Python delivers signals to); elsewhere the block runs unchanged.
    Long native calls (a numba kernel) are interrupted when they next return to Python, as with ``SIGINT``.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def _identity(path: Path):
    """What a path names, for "same file" checks: (device, inode) if it exists, else its resolved path."""
    try:
        st = os.stat(path)
        return ("inode", st.st_dev, st.st_ino), stat.S_ISCHR(st.st_mode)
    except OSError:
        return ("path", os.path.realpath(path)), False


def check_outputs(outputs: Mapping[str, object], inputs: Mapping[str, object] | None = None) -> None:
    """Refuse, before any work, outputs that cannot be written safely.

    Parameters
    ----------
    outputs : mapping
        Parameter name (the Python argument, e.g. ``"out"``) → output path (``str`` keeps a trailing
        separator visible) or None (not given).
    inputs : mapping, optional
        Parameter name → input path or None.

    Raises
    ------
    OutputError
        With ``parameter`` naming the output at fault: a path ending in a separator or naming a directory, a
        symbolic link, a missing directory or one that is not a directory, or the same file (resolved path or
        inode; character devices excepted) as an input or as another output.
    """
    seen: dict = {}
    for role, p in (inputs or {}).items():
        if p is not None:
            seen.setdefault(_identity(Path(os.fspath(p)))[0], ("input", role, p))
    for role, p in outputs.items():
        if p is None:
            continue
        raw = os.fspath(p)
        q = shown(raw, 200)
        if raw.endswith(("/", os.sep)) or (os.altsep and raw.endswith(os.altsep)):
            raise OutputError(f"{q} names a directory; give a file name", parameter=role)
        target = Path(raw)
        parent = target.parent
        if not parent.is_dir():
            why = "does not exist" if not os.path.lexists(parent) else "is not a directory"
            raise OutputError(f"cannot write {q}: directory {shown(str(parent), 200)} {why}", parameter=role)
        try:
            _through_kind(target)
        except OutputError as exc:
            raise OutputError(str(exc), parameter=role) from None
        except OSError as exc:
            raise OutputError(f"{q} {exc.strerror}", parameter=role) from None
        key, is_device = _identity(target)
        if key in seen and not is_device:
            kind, other, other_path = seen[key]
            raise OutputError(f"{q} is the same file as the {kind} {shown(os.fspath(other_path), 200)} "
                              f"({other.replace('_', ' ')}); refusing to overwrite it", parameter=role)
        seen[key] = ("output", role, p)


def check_output_folder(folder: str | os.PathLike[str], names, *, parameter: str = "out") -> None:
    """:func:`check_outputs` for the files ``names`` a command writes into ``folder``, before any work.

    An existing ``folder`` (a link to a folder is followed: it is the user's way of naming one) has each file
    checked; a missing one will be made with its missing parents, so the outermost missing folder is checked
    as an output (its parent exists, it is no dangling link).

    Raises
    ------
    OutputError
        With ``parameter``, as :func:`check_outputs`.
    """
    folder = Path(os.fspath(folder))
    if folder.is_dir():
        for name in names:
            check_outputs({parameter: folder / name})
        return
    while not os.path.lexists(folder) and not folder.parent.exists() and folder.parent != folder:
        folder = folder.parent
    check_outputs({parameter: folder})


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write `data` to `path` atomically (all or nothing).

    Parameters
    ----------
    path : str or os.PathLike
        Destination file; an existing file is replaced.
    data : bytes
        Complete file content (any bytes-like object).

    Returns
    -------
    pathlib.Path
        The destination path.

    Raises
    ------
    OSError
        If the file cannot be written; the destination is then unchanged and no temporary file remains.
    """
    target = Path(os.fspath(path))
    with atomic_path(target) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write `text` to `path` atomically, encoded with `encoding`, newlines written as ``"\\n"``.

    Parameters
    ----------
    path : str or os.PathLike
        Destination file; an existing file is replaced.
    text : str
        Complete file content.
    encoding : str, optional
        Text encoding (default ``"utf-8"``).

    Returns
    -------
    pathlib.Path
        The destination path.

    Raises
    ------
    OSError
        If the file cannot be written.
    UnicodeEncodeError
        If `text` cannot be encoded; nothing is written.
    """
    return atomic_write_bytes(path, text.encode(encoding))
