"""The CSV layout of a surface signal (see :mod:`minefinder.io.signal` for the format).

The header is the first line and carries the units in its names (``t,v`` program units, ``t_s,v_m_per_s``
SI), so standard CSV readers need no options; files with a ``# units: ...`` comment before the header are
still read. Reading parses with :func:`numpy.loadtxt` and diagnoses the first bad line only when that
fails; writing formats whole blocks of rows at once into an atomically renamed file.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from functools import partial
from pathlib import Path

import numpy as np

from ..base.atomic import atomic_path
from .checks import (UNITS_COMMENT, check_name, check_samples, fail, printable, quote, refuse_bad_samples,
                     resolve_units)
from ..base.errors import SignalError


_CSV_CHUNK_ROWS = 4096
#: Suffixes of the SI column names: ``t_s`` (seconds) and ``v_m_per_s``, ``v60_m_per_s`` (metres per second).
SI_TIME_SUFFIX = "_s"
SI_VELOCITY_SUFFIX = "_m_per_s"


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


def read_csv(raw: bytes, name: str, units: str | None) -> tuple[dict[str, np.ndarray], str]:
    """Parse CSV bytes into checked columns ``{"t": .., "v": .., **extra}`` (shape (n,) each) and units.

    ``name`` is the quoted file name for messages; ``units`` the requested unit system, if any.
    """
    if b"\x00" in raw:
        raise fail(name, "binary file (contains NUL bytes); expected CSV text or an .npz archive")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise fail(
            name,
            f"binary or non-UTF-8 file (undecodable byte at offset {exc.start}); "
            "expected CSV text or an .npz archive",
        ) from None
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    if not text.strip():
        raise fail(name, "file is empty (only whitespace)")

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
            match = UNITS_COMMENT.fullmatch(line)
            if match:
                declared.append((f"line {lineno}", match.group(1)))
            continue
        header = line
        break
    if header is None:
        raise fail(name, "no header line 't,v' (the file contains only comments)")
    header_lineno = lineno
    names, header_units = _parse_header(name, header, header_lineno)
    if header_units is not None:
        declared.append((f"header {quote(header)}", header_units))
    resolved_units = resolve_units(name, declared, units)

    body = text[pos:] if pos < size else ""
    first = next(_data_lines(body, header_lineno), None)
    if first is None:
        raise fail(name, f"no data rows after the header {quote(header)} (line {header_lineno})")

    try:
        data = np.loadtxt(io.StringIO(body), dtype=np.float64, delimiter=",", comments="#", ndmin=2)
    except ValueError as exc:
        raise _diagnose_rows(name, body, header_lineno, names, exc) from None
    if data.shape[1] != len(names):
        raise _diagnose_rows(name, body, header_lineno, names, None)

    columns = {col: data[:, j] for j, col in enumerate(names)}
    with refuse_bad_samples(partial(fail, name), lambda row: f"line {_row_to_line(body, header_lineno, row)}"):
        check_samples(columns)
    return columns, resolved_units


def _parse_header(name: str, header: str, lineno: int) -> tuple[list[str], str | None]:
    """Column names of `header` without unit suffixes, and the units the names declare (or None).

    ``t,v[,x...]`` declares nothing (program units unless told otherwise); ``t_s,v_m_per_s[,x_m_per_s...]``
    declares SI, and every velocity column must then carry the ``_m_per_s`` suffix.
    """
    raw_names = [c.strip() for c in header.split(",")]
    shown = quote(header)
    if _looks_numeric(raw_names[0]):
        raise fail(
            name, f"no header line: line {lineno} {shown} is data; expected a header such as 't,v'"
        )
    si_time = "t" + SI_TIME_SUFFIX
    if "t" not in raw_names and si_time not in raw_names:
        raise fail(name, f"header {shown} (line {lineno}) has no column 't'; expected 't,v[,...]' "
                         "(or 't_s,v_m_per_s[,...]' in SI)")
    if raw_names[0] not in ("t", si_time):
        raise fail(name, f"column 't' must be the first column; header is {shown} (line {lineno})")
    header_units = None
    names = raw_names
    if raw_names[0] == si_time:
        header_units = "si"
        names = ["t"]
        for col in raw_names[1:]:
            if not col.endswith(SI_VELOCITY_SUFFIX) or col == SI_VELOCITY_SUFFIX:
                raise fail(name, f"column {quote(col)} has no unit suffix {SI_VELOCITY_SUFFIX!r} in the SI "
                                 f"header {shown} (line {lineno}); name SI columns e.g. 'v_m_per_s'")
            names.append(col[: -len(SI_VELOCITY_SUFFIX)])
    elif "v" + SI_VELOCITY_SUFFIX in raw_names:
        raise fail(name, f"header {shown} (line {lineno}) mixes units: 't' is in program units but "
                         "'v_m_per_s' in SI; use 't,v' or 't_s,v_m_per_s'")
    if "v" not in names:
        raise fail(name, f"header {shown} (line {lineno}) has no column 'v'; expected 't,v[,...]'")
    seen: set[str] = set()
    for col in names:
        if col in seen:
            raise fail(name, f"duplicated column name {quote(col)} in header {shown}")
        seen.add(col)
        if col not in ("t", "v"):
            with refuse_bad_samples(lambda text: fail(name, f"{text} in header {shown} (line {lineno})")):
                check_name(col)
    return names, header_units


def header_names(signal) -> list[str]:
    """The CSV header names of `signal`: ``t,v,...`` in program units, ``t_s,v_m_per_s,...`` in SI."""
    if signal.units != "si":
        return list(signal.columns)
    return ["t" + SI_TIME_SUFFIX] + [col + SI_VELOCITY_SUFFIX for col in list(signal.columns)[1:]]


def _diagnose_rows(
    name: str, body: str, header_lineno: int, names: list[str], exc: Exception | None
) -> SignalError:
    """Find the first bad data line (slow path, only after the fast parser failed)."""
    ncols = len(names)
    for lineno, content in _data_lines(body, header_lineno):
        fields = content.split(",")
        if len(fields) != ncols:
            return fail(
                name,
                f"ragged rows: line {lineno} has {len(fields)} field{'' if len(fields) == 1 else 's'} "
                f"but the header has {ncols} ({','.join(names)})",
            )
        for col, value in zip(names, fields):
            value = value.strip()
            if not value:
                return fail(name, f"empty value in column {quote(col)} at line {lineno}")
            if "_" in value or not _looks_numeric(value):
                return fail(
                    name, f"cannot parse {quote(value)} as a number in column {quote(col)} at line {lineno}"
                )
    detail = str(exc).splitlines()[0] if exc is not None and str(exc) else "unknown error"
    return fail(name, f"cannot parse the data rows ({printable(detail, 120)})")


def _row_to_line(body: str, header_lineno: int, row: int) -> int:
    for k, (lineno, _) in enumerate(_data_lines(body, header_lineno)):
        if k == row:
            return lineno
    return header_lineno + 1 + row  # not reached for consistent input


def header_comment_lines(header_comment: str | None) -> list[str]:
    if header_comment is None:
        return []
    if not isinstance(header_comment, str):
        raise TypeError(f"header_comment must be a str, got {type(header_comment).__name__}")
    lines = header_comment.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    for line in lines:
        if not line.replace("\t", " ").isprintable():
            raise SignalError(f"header_comment contains control characters: {quote(line)}")
        if UNITS_COMMENT.fullmatch(("# " + line).strip()):
            raise SignalError(
                f"header_comment must not declare units ({quote(line)}); pass units= instead"
            )
    return lines


def csv_chunks(signal) -> Iterator[str]:
    """Yield the CSV data rows in blocks of text.

    Each value is written as ``repr(float)``, the shortest decimal string that parses back to the same
    float64, so :func:`numpy.loadtxt` returns the data bit for bit. A whole block is formatted by one
    ``%`` operation on a row template (no Python loop over rows or cells).
    """
    table = np.column_stack(list(signal.columns.values()))
    row = ",".join(["%r"] * table.shape[1]) + "\n"
    for start in range(0, table.shape[0], _CSV_CHUNK_ROWS):
        block = table[start:start + _CSV_CHUNK_ROWS]
        yield (row * block.shape[0]) % tuple(block.ravel().tolist())


def write_csv(target: Path, signal, comment_lines: list[str]) -> None:
    """Write the header line first, then `comment_lines` as ``#`` lines, then the data rows."""
    head = [",".join(header_names(signal)) + "\n"]
    head += [("#" + (" " + line if line else "")) + "\n" for line in comment_lines]
    with atomic_path(target) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("".join(head))
        for chunk in csv_chunks(signal):
            fh.write(chunk)
