"""Whether numba can cache the simulation kernels on disk, and whether it compiles at all.

Imported by :mod:`minefinder.forward._kernels` only (it imports numba). The probe lives in the kernels'
directory, so numba's search for a cache directory (``NUMBA_CACHE_DIR``, the package's ``__pycache__``, the
user's cache directory) is the one it makes for the kernels.
"""

from __future__ import annotations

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
