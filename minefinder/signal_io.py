"""Recorded surface signals: the :class:`Signal` container and its CSV / NPZ files.

A *surface signal* is the velocity of grain 1 (the top grain of the chain, positive upward) sampled at
uniform times.  It is stored either as

* **CSV** (UTF-8 text)::

      # units: program            <- optional metadata comments before the header
      # any other comment
      t,v,v2                      <- header: ``t`` first, ``v`` required, more sensor columns optional
      0,0.0
      0.001,1.2345678901234567e-05
      ...

  Lines starting with ``#`` are comments anywhere in the file; a comment ``# units: si`` (or
  ``program``) before the header declares the unit system.  Blank lines are ignored.

* **NPZ** (``numpy.savez`` archive) with 1-D arrays ``t`` and ``v``, optionally more 1-D arrays (extra
  sensor columns), a 0-d string array ``units`` and a 0-d string array ``comment``.  Pickled (object)
  arrays are refused.

Times must be finite, strictly increasing and uniform: every interval must agree with the median
interval to a relative :data:`UNIFORM_RTOL`.  At least :data:`MIN_SAMPLES` samples are required.

Every malformed input raises :class:`~minefinder.errors.SignalError` with a one-line message naming the
file and the problem (and the line, column or index where it applies).

Units: ``"program"`` means the dimensionless units of the simulator (see the physics module),
``"si"`` means seconds and metres per second.  This module only carries the label.
"""

from __future__ import annotations

import io
import os
import re
import zipfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.lib import format as _npy_format

from ._atomic import atomic_path, atomic_write_bytes, atomic_write_text
from .errors import SignalError

__all__ = [
    "MIN_SAMPLES",
    "UNIFORM_RTOL",
    "UNITS",
    "Signal",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "read_signal",
    "write_signal",
]

#: Accepted unit-system labels.
UNITS: tuple[str, ...] = ("program", "si")
#: Largest accepted relative deviation of a sample interval from the median interval.
UNIFORM_RTOL: float = 1e-6
#: Fewest samples a signal may have (one interval is needed to define ``dt``).
MIN_SAMPLES: int = 2

_RESERVED_EXTRA = frozenset({"t", "v", "units", "comment"})
_UNITS_COMMENT = re.compile(r"#\s*units\s*[:=]\s*(.*?)\s*", re.IGNORECASE)
_ZIP_MAGIC = b"PK\x03\x04"
_EMPTY_ZIP_MAGIC = b"PK\x05\x06"
_CSV_CHUNK_ROWS = 4096
_MAX_SHOWN = 60


# --------------------------------------------------------------------------------------------------
# helpers for one-line messages
# --------------------------------------------------------------------------------------------------
def _printable(text: str, limit: int = _MAX_SHOWN) -> str:
    """`text` with control / non-printable characters escaped and cut to `limit` characters."""
    out = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text[: limit + 1])
    if len(text) > limit:
        out = out[:limit] + "..."
    return out


def _quote(text: str, limit: int = _MAX_SHOWN) -> str:
    return "'" + _printable(text, limit) + "'"


def _fail(name: str, problem: str) -> SignalError:
    """Build the one-line error for signal file `name` (already quoted)."""
    message = f"signal file {name}: {problem}"
    return SignalError(message.replace("\r", "\\r").replace("\n", "\\n"))


class _Bad(Exception):
    """Internal: a problem with the sample arrays, optionally at a sample index (`row`)."""

    def __init__(self, problem: str, row: int | None = None) -> None:
        super().__init__(problem)
        self.problem = problem
        self.row = row


# --------------------------------------------------------------------------------------------------
# validation shared by Signal(), read_signal() and write_signal()
# --------------------------------------------------------------------------------------------------
def _check_name(name: Any) -> str:
    """Validate an extra column name (it must survive a CSV header and an NPZ member name)."""
    if not isinstance(name, str):
        raise _Bad(f"extra column names must be strings, got {type(name).__name__}")
    if not name:
        raise _Bad("empty column name")
    if name in _RESERVED_EXTRA:
        raise _Bad(f"column name {_quote(name)} is reserved and cannot be an extra column")
    if name != name.strip() or any(c in name for c in ",#/\\") or not name.isprintable():
        raise _Bad(
            f"invalid column name {_quote(name)} (no commas, '#', slashes, control characters "
            "or surrounding spaces)"
        )
    return name


def _as_column(name: str, values: Any) -> np.ndarray:
    """Copy `values` into a read-only, contiguous 1-D float64 array."""
    arr = np.asarray(values)
    if arr.dtype.kind not in "iuf":
        raise _Bad(f"column {_quote(name)} is not real numeric data (dtype {arr.dtype})")
    if arr.ndim != 1:
        raise _Bad(f"column {_quote(name)} must be 1-D, has shape {arr.shape}")
    out = np.array(arr, dtype=np.float64, copy=True, order="C")
    out.setflags(write=False)
    return out


def _check_samples(columns: Mapping[str, np.ndarray]) -> None:
    """Check equal lengths, finiteness and uniform increasing times; raise :class:`_Bad`.

    `columns` is ordered ``t``, ``v``, extras; all 1-D float64.
    """
    t = columns["t"]
    n = t.shape[0]
    for name, col in columns.items():
        if col.shape[0] != n:
            raise _Bad(f"column {_quote(name)} has {col.shape[0]} samples but 't' has {n}")
    if n < MIN_SAMPLES:
        raise _Bad(f"only {n} sample{'' if n == 1 else 's'}; need at least {MIN_SAMPLES}")
    for name, col in columns.items():
        finite = np.isfinite(col)
        if not finite.all():
            i = int(np.argmin(finite))
            raise _Bad(f"non-finite value {float(col[i])!r} in column {_quote(name)}", i)
    d = np.diff(t)
    not_increasing = d <= 0
    if not_increasing.any():
        k = int(np.argmax(not_increasing))
        if d[k] == 0:
            raise _Bad(f"duplicated time t={float(t[k + 1])!r}", k + 1)
        raise _Bad(
            f"times are not increasing: t={float(t[k + 1])!r} follows t={float(t[k])!r}", k + 1
        )
    if not np.isfinite(d).all():
        raise _Bad("sample times span too wide a range (an interval overflows)")
    median = float(np.median(d))
    deviation = np.abs(d - median) / median
    k = int(np.argmax(deviation))
    if deviation[k] > UNIFORM_RTOL:
        raise _Bad(
            f"sample times are not uniform: interval {float(d[k]):.9g} differs from the median "
            f"interval {median:.9g} by a relative {float(deviation[k]):.2g} "
            f"(limit {UNIFORM_RTOL:g})",
            k + 1,
        )


def _check_units(units: Any) -> str:
    if not isinstance(units, str) or units not in UNITS:
        raise _Bad(f"units must be one of {', '.join(map(repr, UNITS))}, got {units!r}")
    return units


# --------------------------------------------------------------------------------------------------
# the container
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False, repr=False)
class Signal:
    """A uniformly sampled surface signal.

    Construction validates and copies the data: every column becomes a read-only, C-contiguous 1-D
    ``float64`` array, so a ``Signal`` never aliases (or lets anyone modify) the caller's arrays.  Use
    :func:`dataclasses.replace` to derive a modified signal.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, strictly increasing and uniform (see :data:`UNIFORM_RTOL`), ``n >= 2``.
        Program time units, or seconds if ``units == "si"``.
    v : array_like, shape (n,)
        Velocity of grain 1 (the top grain), positive upward.  Program velocity units, or m/s.
    extra : mapping of str to array_like, shape (n,) each, optional
        Further sensor columns (e.g. ``"v2"`` for grain 2), in order.  Names must be non-empty, must
        not be ``t``, ``v``, ``units`` or ``comment``, and may not contain commas, ``#``, slashes or
        control characters.  Stored as a read-only mapping.
    units : {"program", "si"}, optional
        Unit system of `t`, `v` and the extra columns (default ``"program"``).

    Raises
    ------
    SignalError
        If the arrays are not 1-D real numbers of one length, contain NaN or inf, have fewer than two
        samples, or the times are not strictly increasing and uniform; or `units` / a name is invalid.

    Notes
    -----
    Two signals compare equal when units, column names and all values are equal.  A ``Signal`` is not
    hashable (it holds arrays).  It pickles (joblib, dask) and is re-validated on unpickling.
    """

    t: np.ndarray
    v: np.ndarray
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)
    units: str = "program"

    def __post_init__(self) -> None:
        try:
            units = _check_units(self.units)
            extra_in = {} if self.extra is None else self.extra
            if not isinstance(extra_in, Mapping):
                raise _Bad(f"extra must be a mapping of name to array, got {type(extra_in).__name__}")
            columns = {"t": _as_column("t", self.t), "v": _as_column("v", self.v)}
            for name, values in extra_in.items():
                columns[_check_name(name)] = _as_column(name, values)
            _check_samples(columns)
        except _Bad as bad:
            where = "" if bad.row is None else f" at index {bad.row}"
            raise SignalError(f"invalid signal: {bad.problem}{where}") from None
        extra = {k: c for k, c in columns.items() if k not in ("t", "v")}
        object.__setattr__(self, "t", columns["t"])
        object.__setattr__(self, "v", columns["v"])
        object.__setattr__(self, "extra", MappingProxyType(extra))
        object.__setattr__(self, "units", units)

    @property
    def dt(self) -> float:
        """Uniform sample interval, ``(t[-1] - t[0]) / (n - 1)`` (time units of `t`)."""
        return float((self.t[-1] - self.t[0]) / (self.t.shape[0] - 1))

    @property
    def columns(self) -> dict[str, np.ndarray]:
        """All columns in file order: ``{"t": t, "v": v, **extra}`` (read-only arrays, shape (n,))."""
        return {"t": self.t, "v": self.v, **self.extra}

    def __len__(self) -> int:
        """Number of samples ``n``."""
        return int(self.t.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Signal):
            return NotImplemented
        return (
            self.units == other.units
            and list(self.extra) == list(other.extra)
            and all(np.array_equal(a, b) for a, b in zip(self.columns.values(), other.columns.values()))
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"Signal(n={len(self)}, t=[{self.t[0]:.6g} .. {self.t[-1]:.6g}], dt={self.dt:.6g}, "
            f"units={self.units!r}, extra={list(self.extra)!r})"
        )

    def __reduce__(self) -> tuple[Any, ...]:
        return (Signal, (self.t, self.v, dict(self.extra), self.units))

    def converted(self, units: str) -> "Signal":
        """This signal in ``units`` ("program" or "si"): times and every velocity column rescaled.

        The program units are the paper's (:data:`minefinder.units.PROGRAM`); conversion is exact up to
        rounding and leaves a signal already in ``units`` unchanged (the same object).
        """
        from .units import PROGRAM, SI

        if units not in UNITS:
            raise SignalError(f"units must be one of {', '.join(map(repr, UNITS))}, got {units!r}")
        if units == self.units:
            return self
        src, dst = (PROGRAM, SI) if self.units == "program" else (SI, PROGRAM)
        ft = src.time_s / dst.time_s
        fv = src.velocity_m_s / dst.velocity_m_s
        return Signal(self.t * ft, self.v * fv, {k: c * fv for k, c in self.extra.items()}, units)


# --------------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------------
def read_signal(path: str | os.PathLike[str], *, units: str | None = None) -> Signal:
    """Read a surface signal from a CSV or NPZ file.

    The format is NPZ if the name ends with ``.npz`` (any case) or the content is a zip archive,
    otherwise CSV (see the module docstring for both layouts).

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    units : {"program", "si"}, optional
        Expected unit system.  If the file declares units (CSV comment ``# units: si`` or NPZ array
        ``units``) they must agree; if it does not, this value is used.  Default: the file's
        declaration, else ``"program"``.

    Returns
    -------
    Signal
        Columns ``t`` and ``v`` of shape (n,), other columns in ``extra`` in file order.

    Raises
    ------
    SignalError
        For any unreadable or malformed file (missing, a directory, empty, binary, not UTF-8, no
        header, missing or misplaced ``t`` / ``v`` columns, ragged rows, unparsable numbers, NaN or
        inf, fewer than 2 samples, non-increasing or non-uniform times, a corrupt or pickled NPZ,
        ...).  The message is one line naming the file and the problem.

    Notes
    -----
    CSV parsing uses :func:`numpy.loadtxt`; a 15 000-row, two-column file loads in about 5 ms.
    Exact row diagnostics are computed only when the fast path fails.
    """
    p = Path(os.fspath(path))
    name = _quote(os.fspath(p), 200)
    if units is not None:
        try:
            _check_units(units)
        except _Bad as bad:
            raise SignalError(f"read_signal: {bad.problem}") from None
    raw = _read_bytes(p, name)
    if not raw:
        raise _fail(name, "file is empty")
    if raw.startswith((_ZIP_MAGIC, _EMPTY_ZIP_MAGIC)) or p.suffix.lower() == ".npz":
        return _read_npz(raw, name, units)
    return _read_csv(raw, name, units)


def _read_bytes(p: Path, name: str) -> bytes:
    if p.is_dir():
        raise _fail(name, "is a directory, not a signal file")
    try:
        return p.read_bytes()
    except FileNotFoundError:
        raise _fail(name, "no such file") from None
    except PermissionError:
        raise _fail(name, "permission denied") from None
    except OSError as exc:
        raise _fail(name, f"cannot read file ({_printable(exc.strerror or str(exc))})") from None


def _resolve_units(name: str, declared: list[tuple[str, str]], requested: str | None) -> str:
    """Pick the unit system from declarations ``[(where, value), ...]`` and the requested value."""
    found: str | None = None
    for where, value in declared:
        if value not in UNITS:
            raise _fail(
                name,
                f"{where} declares units {_quote(value)}; expected one of {', '.join(map(repr, UNITS))}",
            )
        if found is not None and value != found:
            raise _fail(name, f"conflicting unit declarations {found!r} and {value!r} ({where})")
        found = value
    if found is not None and requested is not None and found != requested:
        raise _fail(name, f"file declares units {found!r} but {requested!r} was requested")
    return found or requested or "program"


def _data_lines(body: str, first_lineno: int) -> Iterator[tuple[int, str]]:
    """Yield ``(line number, content)`` of the non-empty data lines of `body` (comments removed).

    Line ``first_lineno + 1`` is the first line of `body`.  Mirrors how :func:`numpy.loadtxt` with
    ``comments="#"`` skips lines, so the k-th yielded line is data row k.
    """
    lineno = first_lineno
    pos = 0
    size = len(body)
    while pos < size:  # lazy line splitting: finding the first data line must not scan the file
        end = body.find("\n", pos)
        if end < 0:
            end = size
        lineno += 1
        content = body[pos:end].split("#", 1)[0].strip()
        pos = end + 1
        if content:
            yield lineno, content


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _read_csv(raw: bytes, name: str, units: str | None) -> Signal:
    if b"\x00" in raw:
        raise _fail(name, "binary file (contains NUL bytes); expected CSV text or an .npz archive")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise _fail(
            name,
            f"binary or non-UTF-8 file (undecodable byte at offset {exc.start}); "
            "expected CSV text or an .npz archive",
        ) from None
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    if not text.strip():
        raise _fail(name, "file is empty (only whitespace)")

    # Header: the first line that is neither blank nor a comment; collect '# units:' metadata.
    declared: list[tuple[str, str]] = []
    header: str | None = None
    lineno = 0
    pos = 0
    size = len(text)
    while pos < size:
        end = text.find("\n", pos)
        if end < 0:
            end = size
        line = text[pos:end].strip()
        lineno += 1
        pos = end + 1
        if not line:
            continue
        if line.startswith("#"):
            match = _UNITS_COMMENT.fullmatch(line)
            if match:
                declared.append((f"line {lineno}", match.group(1)))
            continue
        header = line
        break
    if header is None:
        raise _fail(name, "no header line 't,v' (the file contains only comments)")
    header_lineno = lineno
    names = _parse_header(name, header, header_lineno)
    resolved_units = _resolve_units(name, declared, units)

    body = text[pos:] if pos < size else ""
    first = next(_data_lines(body, header_lineno), None)
    if first is None:
        raise _fail(name, f"no data rows after the header {_quote(header)} (line {header_lineno})")

    try:
        data = np.loadtxt(io.StringIO(body), dtype=np.float64, delimiter=",", comments="#", ndmin=2)
    except ValueError as exc:
        raise _diagnose_rows(name, body, header_lineno, names, exc) from None
    if data.shape[1] != len(names):
        raise _diagnose_rows(name, body, header_lineno, names, None)

    columns = {col: data[:, j] for j, col in enumerate(names)}
    try:
        _check_samples(columns)
    except _Bad as bad:
        where = "" if bad.row is None else f" at line {_row_to_line(body, header_lineno, bad.row)}"
        raise _fail(name, bad.problem + where) from None
    extra = {col: columns[col] for col in names if col not in ("t", "v")}
    return Signal(columns["t"], columns["v"], extra, resolved_units)


def _parse_header(name: str, header: str, lineno: int) -> list[str]:
    names = [c.strip() for c in header.split(",")]
    shown = _quote(header)
    if _looks_numeric(names[0]):
        raise _fail(
            name, f"no header line: line {lineno} {shown} is data; expected a header such as 't,v'"
        )
    if "t" not in names:
        raise _fail(name, f"header {shown} (line {lineno}) has no column 't'; expected 't,v[,...]'")
    if names[0] != "t":
        raise _fail(name, f"column 't' must be the first column; header is {shown} (line {lineno})")
    if "v" not in names:
        raise _fail(name, f"header {shown} (line {lineno}) has no column 'v'; expected 't,v[,...]'")
    seen: set[str] = set()
    for col in names:
        if col in seen:
            raise _fail(name, f"duplicated column name {_quote(col)} in header {shown}")
        seen.add(col)
        if col not in ("t", "v"):
            try:
                _check_name(col)
            except _Bad as bad:
                raise _fail(name, f"{bad.problem} in header {shown} (line {lineno})") from None
    return names


def _diagnose_rows(
    name: str, body: str, header_lineno: int, names: list[str], exc: Exception | None
) -> SignalError:
    """Find the first bad data line (slow path, only after the fast parser failed)."""
    ncols = len(names)
    for lineno, content in _data_lines(body, header_lineno):
        fields = content.split(",")
        if len(fields) != ncols:
            return _fail(
                name,
                f"ragged rows: line {lineno} has {len(fields)} field{'' if len(fields) == 1 else 's'} "
                f"but the header has {ncols} ({','.join(names)})",
            )
        for col, value in zip(names, fields):
            value = value.strip()
            if not value:
                return _fail(name, f"empty value in column {_quote(col)} at line {lineno}")
            if "_" in value or not _looks_numeric(value):
                return _fail(
                    name, f"cannot parse {_quote(value)} as a number in column {_quote(col)} at line {lineno}"
                )
    detail = str(exc).splitlines()[0] if exc is not None and str(exc) else "unknown error"
    return _fail(name, f"cannot parse the data rows ({_printable(detail, 120)})")


def _row_to_line(body: str, header_lineno: int, row: int) -> int:
    for k, (lineno, _) in enumerate(_data_lines(body, header_lineno)):
        if k == row:
            return lineno
    return header_lineno + 1 + row  # not reached for consistent input


def _read_npz(raw: bytes, name: str, units: str | None) -> Signal:
    if not raw.startswith((_ZIP_MAGIC, _EMPTY_ZIP_MAGIC)):
        raise _fail(name, "not a valid .npz archive (no zip signature)")
    try:
        archive = np.load(io.BytesIO(raw), allow_pickle=False)
    except MemoryError:
        raise
    except Exception as exc:  # zipfile.BadZipFile, ValueError, OSError, EOFError, ...
        raise _fail(name, f"corrupt .npz archive ({_exc_text(exc)})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):  # pragma: no cover - zip magic checked above
        raise _fail(name, "not a valid .npz archive")
    with archive:
        keys = list(archive.files)
        for required in ("t", "v"):
            if required not in keys:
                shown = ", ".join(map(repr, keys[:10])) or "none"
                raise _fail(name, f".npz archive has no array {required!r} (arrays: {shown})")
        arrays: dict[str, np.ndarray] = {}
        for key in keys:
            try:
                arrays[key] = archive[key]
            except MemoryError:
                raise
            except ValueError as exc:
                if "pickle" in str(exc).lower():
                    raise _fail(
                        name,
                        f"array {_quote(key)} is a pickled object array, which is refused for safety",
                    ) from None
                raise _fail(name, f"corrupt array {_quote(key)} in .npz archive ({_exc_text(exc)})") from None
            except Exception as exc:  # zlib.error, BadZipFile (CRC), EOFError, ...
                raise _fail(name, f"corrupt array {_quote(key)} in .npz archive ({_exc_text(exc)})") from None

    declared: list[tuple[str, str]] = []
    for meta in ("units", "comment"):
        if meta in arrays:
            value = arrays.pop(meta)
            if value.ndim != 0 or value.dtype.kind != "U":
                raise _fail(name, f"array {meta!r} must be a 0-d string array, has dtype {value.dtype} "
                                  f"and shape {value.shape}")
            if meta == "units":
                declared.append(("array 'units'", str(value[()])))
    resolved_units = _resolve_units(name, declared, units)

    try:
        columns = {"t": _as_column("t", arrays.pop("t")), "v": _as_column("v", arrays.pop("v"))}
        for key, value in arrays.items():
            columns[_check_name(key)] = _as_column(key, value)
        _check_samples(columns)
    except _Bad as bad:
        where = "" if bad.row is None else f" at index {bad.row}"
        raise _fail(name, bad.problem + where) from None
    extra = {k: c for k, c in columns.items() if k not in ("t", "v")}
    return Signal(columns["t"], columns["v"], extra, resolved_units)


def _exc_text(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else ""
    return _printable(f"{type(exc).__name__}: {text}" if text else type(exc).__name__, 120)


# --------------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------------
def write_signal(
    path: str | os.PathLike[str],
    signal_or_t: Signal | Any,
    v: Any = None,
    extra: Mapping[str, Any] | None = None,
    header_comment: str | None = None,
    *,
    units: str | None = None,
) -> Path:
    """Write a surface signal atomically as CSV, or as NPZ if `path` ends with ``.npz``.

    The file appears complete or not at all: data go to a temporary file in the same directory, which
    is flushed, fsync-ed and renamed onto `path` (see :func:`minefinder._atomic.atomic_path`).  Values
    are written so that :func:`read_signal` returns them bit for bit (CSV uses the shortest
    round-tripping decimal form, ``repr(float)``; NPZ stores the float64 arrays).

    Parameters
    ----------
    path : str or os.PathLike
        Destination; ``.npz`` (any case) selects NPZ, anything else CSV.  An existing file is replaced.
        No suffix is ever appended.
    signal_or_t : Signal or array_like, shape (n,)
        A :class:`Signal`, or the sample times (then `v` is required).
    v : array_like, shape (n,), optional
        Velocity of grain 1 when `signal_or_t` is the time array.
    extra : mapping of str to array_like, shape (n,) each, optional
        Extra sensor columns when `signal_or_t` is the time array.
    header_comment : str, optional
        Free text stored as ``#`` comment lines before the CSV header (NPZ: array ``comment``).  It
        must not contain control characters (other than newlines and tabs) or a ``units:`` line.
    units : {"program", "si"}, optional
        Unit system when `signal_or_t` is the time array (default ``"program"``).  Recorded as
        ``# units: ...`` (CSV) or array ``units`` (NPZ).

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    SignalError
        If the data do not form a valid :class:`Signal`, `header_comment` is invalid, or the file
        cannot be written (missing directory, permission, `path` is a directory, ...).  The target
        is then unchanged and no temporary file remains.
    TypeError
        If a :class:`Signal` is combined with `v`, `extra` or `units`, or `v` is missing.
    """
    if isinstance(signal_or_t, Signal):
        if v is not None or extra is not None or units is not None:
            raise TypeError("write_signal: pass either a Signal, or t and v (with extra / units), not both")
        signal = signal_or_t
    else:
        if v is None:
            raise TypeError("write_signal: v is required when t is given as an array")
        signal = Signal(signal_or_t, v, {} if extra is None else extra, "program" if units is None else units)
    comment_lines = _comment_lines(header_comment)

    target = Path(os.fspath(path))
    name = _quote(os.fspath(target), 200)
    try:
        if target.suffix.lower() == ".npz":
            _write_npz(target, signal, header_comment)
        else:
            _write_csv(target, signal, comment_lines)
    except OSError as exc:
        reason = _printable(exc.strerror or str(exc), 120)
        raise SignalError(f"cannot write signal file {name}: {reason}") from None
    return target


def _comment_lines(header_comment: str | None) -> list[str]:
    if header_comment is None:
        return []
    if not isinstance(header_comment, str):
        raise TypeError(f"header_comment must be a str, got {type(header_comment).__name__}")
    lines = header_comment.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    for line in lines:
        if not line.replace("\t", " ").isprintable():
            raise SignalError(f"header_comment contains control characters: {_quote(line)}")
        if _UNITS_COMMENT.fullmatch(("# " + line).strip()):
            raise SignalError(
                f"header_comment must not declare units ({_quote(line)}); pass units= instead"
            )
    return lines


def _csv_chunks(signal: Signal) -> Iterator[str]:
    """Yield the CSV data rows in blocks of text (shortest round-tripping ``repr`` of each float)."""
    columns = list(signal.columns.values())
    n = len(signal)
    for start in range(0, n, _CSV_CHUNK_ROWS):
        stop = min(start + _CSV_CHUNK_ROWS, n)
        cells = [list(map(float.__repr__, col[start:stop].tolist())) for col in columns]
        yield "".join(",".join(row) + "\n" for row in zip(*cells))


def _write_csv(target: Path, signal: Signal, comment_lines: list[str]) -> None:
    head = [f"# units: {signal.units}\n"]
    head += [("#" + (" " + line if line else "")) + "\n" for line in comment_lines]
    head.append(",".join(signal.columns) + "\n")
    with atomic_path(target) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("".join(head))
        for chunk in _csv_chunks(signal):
            fh.write(chunk)


def _write_npz(target: Path, signal: Signal, header_comment: str | None) -> None:
    arrays: dict[str, np.ndarray] = dict(signal.columns)
    arrays["units"] = np.array(signal.units)
    if header_comment is not None:
        arrays["comment"] = np.array(header_comment)
    # Written member by member (as numpy.savez does) into an open file: no '.npz' is appended to the
    # temporary name, member names cannot clash with savez keyword arguments, and no pickling happens.
    with atomic_path(target) as tmp, open(tmp, "wb") as fh:
        with zipfile.ZipFile(fh, mode="w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            for key, value in arrays.items():
                with zf.open(key + ".npy", mode="w", force_zip64=True) as member:
                    _npy_format.write_array(member, value, allow_pickle=False)
