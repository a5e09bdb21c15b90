"""Validation and one-line messages shared by :class:`~minefinder.io.signal.Signal` and its file formats.

Private to :mod:`minefinder.io.signal`, :mod:`minefinder.io.csv`, :mod:`minefinder.io.npz`,
:mod:`minefinder.io.lammps_record` and :mod:`minefinder.io.records`.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..base.errors import SignalError
from ..scene.materials import WINDOWS
from ..scene.schema import UNIT_SYSTEMS as UNITS  # the accepted unit-system labels

#: Largest accepted relative deviation of a sample interval from the median interval.
UNIFORM_RTOL: float = 1e-6
#: Fewest samples a signal may have (one interval is needed to define ``dt``).
MIN_SAMPLES: int = 2
#: Largest magnitude of a time or velocity: the bound of every dimensional scene input. Beyond it squares,
#: sums and residuals of the samples overflow float64 in the inversion and the plots.
MAX_MAGNITUDE: float = WINDOWS["magnitude"][1]
#: Supported sample intervals of a record in program units (the time unit is τ): the window of a scene's
#: ``sensor.sample_interval / τ``. Finer sampling leaves too few time units in a record for its head wave
#: and echoes, and the inversion's fine grid degenerates.
PROGRAM_INTERVALS: tuple[float, float] = WINDOWS["sample"]

RESERVED_EXTRA = frozenset({"t", "v", "units", "comment"})
#: A ``# units: ...`` metadata comment (CSV header block; refused inside a free-text header comment).
UNITS_COMMENT = re.compile(r"#\s*units\s*[:=]\s*(.*?)\s*", re.IGNORECASE)
_MAX_SHOWN = 60


# --------------------------------------------------------------------------------------------------
# helpers for one-line messages
# --------------------------------------------------------------------------------------------------
def printable(text: str, limit: int = _MAX_SHOWN) -> str:
    """`text` with control / non-printable characters escaped and cut to `limit` characters."""
    out = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text[: limit + 1])
    if len(text) > limit:
        out = out[:limit] + "..."
    return out


def quote(text: str, limit: int = _MAX_SHOWN) -> str:
    return "'" + printable(text, limit) + "'"


def fail(name: str, problem: str) -> SignalError:
    """Build the one-line error for signal file `name` (already quoted)."""
    message = f"signal file {name}: {problem}"
    return SignalError(message.replace("\r", "\\r").replace("\n", "\\n"))


class BadSamples(Exception):
    """Internal: a problem with the sample arrays, optionally at a sample index (`row`)."""

    def __init__(self, problem: str, row: int | None = None) -> None:
        super().__init__(problem)
        self.problem = problem
        self.row = row


@contextmanager
def refuse_bad_samples(error: Callable[[str], SignalError],
                       position: Callable[[int], str] = "index {}".format) -> Iterator[None]:
    """Turn a :class:`BadSamples` raised in the ``with`` block into the one-line error that `error` builds.

    Parameters
    ----------
    error : callable
        ``error(text) -> SignalError`` for the problem's `text`: the problem, followed by ``" at <position>"``
        when it names a sample (``functools.partial(fail, name)`` for a file `name`).
    position : callable
        ``position(row) -> str``: where sample `row` (0-based) stands in what was checked, e.g. ``"line 12"``
        of a file; default ``"index <row>"``.
    """
    try:
        yield
    except BadSamples as bad:
        where = "" if bad.row is None else f" at {position(bad.row)}"
        raise error(bad.problem + where) from None


# --------------------------------------------------------------------------------------------------
# validation shared by Signal(), read_signal() and write_signal()
# --------------------------------------------------------------------------------------------------
def check_name(name: Any) -> str:
    """Validate an extra column name (it must survive a CSV header and an NPZ member name)."""
    if not isinstance(name, str):
        raise BadSamples(f"extra column names must be strings, got {type(name).__name__}")
    if not name:
        raise BadSamples("empty column name")
    if name in RESERVED_EXTRA:
        raise BadSamples(f"column name {quote(name)} is reserved and cannot be an extra column")
    if name != name.strip() or any(c in name for c in ",#/\\") or not name.isprintable():
        raise BadSamples(
            f"invalid column name {quote(name)} (no commas, '#', slashes, control characters "
            "or surrounding spaces)"
        )
    return name


def as_column(name: str, values: Any) -> np.ndarray:
    """Copy `values` into a read-only, contiguous 1-D float64 array."""
    arr = np.asarray(values)
    if arr.dtype.kind not in "iuf":
        raise BadSamples(f"column {quote(name)} is not real numeric data (dtype {arr.dtype})")
    if arr.ndim != 1:
        raise BadSamples(f"column {quote(name)} must be 1-D, has shape {arr.shape}")
    out = np.array(arr, dtype=np.float64, copy=True, order="C")
    out.setflags(write=False)
    return out


def check_samples(columns: Mapping[str, np.ndarray]) -> None:
    """Check equal lengths, finiteness and uniform increasing times; raise :class:`BadSamples`.

    `columns` is ordered ``t``, ``v``, extras; all 1-D float64.
    """
    t = columns["t"]
    n = t.shape[0]
    for name, col in columns.items():
        if col.shape[0] != n:
            raise BadSamples(f"column {quote(name)} has {col.shape[0]} samples but 't' has {n}")
    if n < MIN_SAMPLES:
        raise BadSamples(f"only {n} sample{'' if n == 1 else 's'}; need at least {MIN_SAMPLES}")
    for name, col in columns.items():
        finite = np.isfinite(col)
        if not finite.all():
            i = int(np.argmin(finite))
            raise BadSamples(f"non-finite value {float(col[i])!r} in column {quote(name)}", i)
    d = np.diff(t)
    not_increasing = d <= 0
    if not_increasing.any():
        k = int(np.argmax(not_increasing))
        if d[k] == 0:
            raise BadSamples(f"duplicated time t={float(t[k + 1])!r}", k + 1)
        raise BadSamples(
            f"times are not increasing: t={float(t[k + 1])!r} follows t={float(t[k])!r}", k + 1
        )
    if not np.isfinite(d).all():
        raise BadSamples("sample times span too wide a range (an interval overflows)")
    median = float(np.median(d))
    deviation = np.abs(d - median) / median
    k = int(np.argmax(deviation))
    if deviation[k] > UNIFORM_RTOL:
        raise BadSamples(
            f"sample times are not uniform: interval {float(d[k]):.9g} differs from the median "
            f"interval {median:.9g} by a relative {float(deviation[k]):.2g} "
            f"(limit {UNIFORM_RTOL:g})",
            k + 1,
        )


def check_magnitudes(columns: Mapping[str, np.ndarray]) -> None:
    """Refuse values beyond :data:`MAX_MAGNITUDE` (raise :class:`BadSamples` at the first one)."""
    for name, col in columns.items():
        big = np.abs(col) > MAX_MAGNITUDE
        if big.any():
            i = int(np.argmax(big))
            raise BadSamples(f"value {float(col[i]):.4g} in column {quote(name)} is beyond the supported "
                             f"magnitude {MAX_MAGNITUDE:g}", i)


def check_program_interval(t: np.ndarray, units: str) -> None:
    """Refuse a program-unit record whose sample interval leaves :data:`PROGRAM_INTERVALS` (raise
    :class:`BadSamples`); SI records are checked against their medium's τ when they are mapped onto it."""
    if units != "program":
        return
    dt = float((t[-1] - t[0]) / (t.shape[0] - 1))
    lo, hi = PROGRAM_INTERVALS
    if not lo <= dt <= hi:
        raise BadSamples(f"the sample interval {dt:.3g} is outside the supported range [{lo:g}, {hi:g}] of a "
                         f"scene's sensor.sample_interval / τ (program time units; the record spans "
                         f"{float(t[-1] - t[0]):.3g} of them)")


def check_units(units: Any) -> str:
    if not isinstance(units, str) or units not in UNITS:
        raise BadSamples(f"units must be one of {', '.join(map(repr, UNITS))}, got {units!r}")
    return units


def resolve_units(name: str, declared: list[tuple[str, str]], requested: str | None) -> str:
    """Pick the unit system from declarations ``[(where, value), ...]`` and the requested value."""
    found: str | None = None
    for where, value in declared:
        if value not in UNITS:
            raise fail(
                name,
                f"{where} declares units {quote(value)}; expected one of {', '.join(map(repr, UNITS))}",
            )
        if found is not None and value != found:
            raise fail(name, f"conflicting unit declarations {found!r} and {value!r} ({where})")
        found = value
    if found is not None and requested is not None and found != requested:
        raise fail(name, f"file declares units {found!r} but {requested!r} was requested")
    return found or requested or "program"


def exc_text(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else ""
    return printable(f"{type(exc).__name__}: {text}" if text else type(exc).__name__, 120)
