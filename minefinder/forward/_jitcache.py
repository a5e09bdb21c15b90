"""Whether numba can cache the simulation kernels on disk, and whether it compiles at all.

Imported by :mod:`minefinder.forward._kernels` only (it imports numba). The probe lives in the kernels'
directory, so numba's search for a cache directory (``NUMBA_CACHE_DIR``, the package's ``__pycache__``, the
user's cache directory) is the one it makes for the kernels.
"""

from __future__ import annotations

import time

import numba

from ..base.errors import MinefinderNote


class KernelCacheWarning(MinefinderNote):
    """The kernels cannot be cached on disk (no writable cache directory): they compile in every process."""


def _cache_probe():   # never called: only numba's search for a cache directory for this directory is wanted
    return 0


def cache_note() -> str | None:
    """Why numba cannot cache the kernels, or None when it can (or the JIT is disabled).

    ``cache=True`` raises ``RuntimeError`` on decoration when no cache directory is writable (a read-only
    install); the kernels then compile without a cache instead of failing.
    """
    try:
        numba.njit(cache=True)(_cache_probe)
    except RuntimeError:
        return ("numba finds no writable cache directory (NUMBA_CACHE_DIR, the package's __pycache__, the user's "
                "cache): the simulation kernels compile in every process; set NUMBA_CACHE_DIR to a writable "
                "directory to cache them")
    return None


#: False with ``NUMBA_DISABLE_JIT=1``: the kernels are then plain Python functions (slow, uncompiled).
JIT_ENABLED = hasattr(numba.njit(_cache_probe), "overloads")


def dispatcher_cache_is_warm(entry, signature, note: str | None) -> bool | None:
    """Whether compiling the numba dispatcher ``entry`` for ``signature`` will load it from the disk cache.

    Reads numba's cache index without loading anything; True also when the kernel is already in this process
    or the JIT is disabled (nothing compiles), False when there is no disk cache (``note``, from
    :func:`cache_note`, is not None). None when it cannot tell (a numba without the cache layout this reads).
    """
    if not JIT_ENABLED or entry.overloads:
        return True
    if note is not None:
        return False
    try:
        cache = entry._cache
        index = cache._cache_file._load_index()
        key = cache._index_key(signature, entry.targetctx.codegen())
    except Exception:                  # numba internals differ: unknown, not an error
        return None
    return key in index


def compile_once(entry, signature, lock) -> float:
    """Compile ``entry`` for ``signature`` (or load it from the disk cache) once, then disable compilation;
    seconds spent (0 when already compiled or the JIT is disabled)."""
    if not JIT_ENABLED or entry.overloads:
        return 0.0
    # Threads simulating at once (the estimate's worker pool) must not both compile: the second would find
    # compilation disabled by the first.
    with lock:
        if entry.overloads:
            return 0.0
        t0 = time.perf_counter()
        entry.compile(signature)
        entry.disable_compile()
        return time.perf_counter() - t0
