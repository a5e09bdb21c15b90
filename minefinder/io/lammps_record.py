"""LAMMPS output as a surface record: a ``fix print`` file or a text ``dump`` with grain 1's ``vz``.

:func:`minefinder.io.read_signal` (and so ``estimate``, ``plot`` and ``survey``) and
:func:`minefinder.io.read_record` hand a file here when :func:`is_lammps_output` recognises it:

* **fix print** — the record a deck of :mod:`minefinder.io.lammps_deck` writes, or any ``fix print`` file: ``#``
  title/comment lines, then one line of whitespace-separated numbers per print. The columns are named by the
  title: the part after a ``:`` and before a ``;`` if there is one (the deck's ``# LAMMPS fix print (minefinder
  deck): step time vz1; units lj``), else the title's words (``# step time vz1``); the time column is ``time``
  (or ``t``), grain 1's velocity ``vz1`` (or ``vz``), grain K's ``vzK`` (an extra column ``vK``); other columns
  are ignored. An unnamed file with two columns is ``time vz1``, with three ``step time vz1``. A title ``units
  lj`` or ``units si`` declares the units. Recognised by LAMMPS's default title (``# Fix print output for
  fix``) or a title that names LAMMPS.
* **dump** — ``dump custom`` text frames (``ITEM: TIMESTEP``, ``ITEM: NUMBER OF ATOMS``, ``ITEM: BOX BOUNDS``,
  ``ITEM: ATOMS id ... vz ...``) with the time of each frame (``dump_modify ... time yes``: ``ITEM: TIME``) and
  optionally its units (``dump_modify ... units yes``: ``ITEM: UNITS``). The record is atom 1's ``vz``; the
  other atoms are not kept. Recognised by a first line ``ITEM:``.

LAMMPS ``units lj`` are minefinder's program units (the deck writes the scene's numbers unchanged), ``units
si`` its SI; other LAMMPS unit styles are refused. ``vz`` is positive upward, the sign of minefinder's records.
Every malformed or truncated file raises :class:`~minefinder.base.errors.SignalError` with one line naming the
file and, where it applies, the line.
"""

from __future__ import annotations

import io
import itertools
import re
from functools import partial

import numpy as np

from ..base.limits import MAX_SIGNAL_SAMPLES
from .checks import check_samples, fail, quote, refuse_bad_samples, resolve_units

__all__ = ["LAMMPS_SUFFIXES", "is_lammps_output", "read_lammps"]

#: File names always read as LAMMPS output (a dump's customary suffixes).
LAMMPS_SUFFIXES = (".lammpstrj", ".lammpsdump")
#: A fix print file's first line: LAMMPS's default title, or a title that names LAMMPS.
_PRINT_TITLE = re.compile(rb"#\s*(Fix print output for fix|.*\bLAMMPS\b)")
_UNITS_IN_TITLE = re.compile(r"\bunits\s*[:=]?\s*([A-Za-z]+)")
#: LAMMPS unit styles and the minefinder unit system of each that has one.
_UNIT_STYLES = {"lj": "program", "si": "si"}
_KNOWN_STYLES = ("real", "metal", "cgs", "electron", "micro", "nano")
_TIME_NAMES = ("time", "t")
_VZ1_NAMES = ("vz1", "vz", "v_vz1")
_VZ_GRAIN = re.compile(r"^(?:v_)?vz(\d+)$")


def is_lammps_output(raw: bytes, suffix: str = "") -> bool:
    """Whether the bytes of a file (and its name's suffix) are LAMMPS output this module reads."""
    if suffix.lower() in LAMMPS_SUFFIXES:
        return True
    head = raw[:512].removeprefix(b"\xef\xbb\xbf").lstrip()
    return head.startswith(b"ITEM:") or bool(_PRINT_TITLE.match(head.split(b"\n", 1)[0]))


def read_lammps(raw: bytes, name: str, units: str | None) -> tuple[dict[str, np.ndarray], str]:
    """Checked columns ``{"t": .., "v": .., "vK": ..}`` (shape (n,) each) of LAMMPS output, and their units.

    Parameters
    ----------
    raw : bytes
        The file's content.
    name : str
        The quoted file name, for messages.
    units : {"program", "si"} or None
        The requested units; a declaration in the file must agree.

    Raises
    ------
    SignalError
        For undecodable text, unnamed or missing columns, a ragged or truncated line or frame, a unit style with
        no minefinder counterpart, or samples that do not form a record (see :func:`~minefinder.io.checks.check_samples`).
    """
    if b"\x00" in raw:
        raise fail(name, "binary file (contains NUL bytes); expected LAMMPS text output")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise fail(name, f"not UTF-8 text (undecodable byte at offset {exc.start}); expected LAMMPS text "
                         "output") from None
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    if not text.strip():
        raise fail(name, "file is empty (only whitespace)")
    if not text.endswith("\n"):
        # LAMMPS ends every line it prints: a last line without its end was cut, maybe inside a number
        raise fail(name, f"the last line (line {text.count(chr(10)) + 1}) has no line end: a truncated file")
    lines = text.count("\n")
    if lines > 64 * MAX_SIGNAL_SAMPLES:
        raise fail(name, f"{lines} lines: more than a record of {MAX_SIGNAL_SAMPLES} samples can hold")
    reader = _read_dump if text.lstrip().startswith("ITEM:") else _read_print
    columns, declared, line_of = reader(text, name)
    resolved = resolve_units(name, declared, units)
    with refuse_bad_samples(partial(fail, name), lambda row: f"line {line_of(row)}"):
        check_samples(columns)
    return columns, resolved


def _lines(text: str, start: int = 0, lineno: int = 0):
    """``(line number, position of the line, stripped line)`` from position ``start``, split lazily (a file's
    lines are never all held at once)."""
    pos, size = start, len(text)
    while pos < size:
        end = text.find("\n", pos)
        end = size if end < 0 else end
        lineno += 1
        yield lineno, pos, text[pos:end].strip()
        pos = end + 1


def _style(name: str, style: str, where: str) -> list[tuple[str, str]]:
    """The minefinder units of LAMMPS unit ``style`` as a declaration, refusing a style without one."""
    key = style.lower()
    if key in _UNIT_STYLES:
        return [(where, _UNIT_STYLES[key])]
    what = "a LAMMPS unit style" if key in _KNOWN_STYLES else "not a LAMMPS unit style"
    raise fail(name, f"{where} declares units {quote(style)} ({what}); minefinder reads units lj (its program "
                     "units) and si")


def _read_print(text: str, name: str):
    """Columns of a fix print file, its unit declarations and the line number of a data row (a function)."""
    comments, body, first = [], None, None
    for lineno, pos, line in _lines(text):
        if line and not line.startswith("#"):
            body, first = pos, (lineno, line)
            break
        if line:
            comments.append((lineno, line))
    if body is None:
        raise fail(name, "no data lines after the title (a fix print file that LAMMPS never printed into)")
    width = len(first[1].split())

    def line_of(row: int) -> int:
        data_rows = (k for k, _, line in _lines(text, body, first[0] - 1) if line and not line.startswith("#"))
        return next(itertools.islice(data_rows, row, None), first[0])

    try:
        data = np.loadtxt(io.StringIO(text[body:]), dtype=np.float64, comments="#", ndmin=2)
    except ValueError:
        raise _bad_line(text, body, first[0] - 1, width, name) from None
    if data.shape[0] > MAX_SIGNAL_SAMPLES:
        raise fail(name, f"{data.shape[0]} samples; a record holds at most {MAX_SIGNAL_SAMPLES}")
    declared: list[tuple[str, str]] = []
    names = None
    for k, c in comments:
        body_text = c.lstrip("#").strip()
        match = _UNITS_IN_TITLE.search(body_text)
        if match and match.group(1).lower() in (*_UNIT_STYLES, *_KNOWN_STYLES):
            declared += _style(name, match.group(1), f"title line {k}")
        if ":" in body_text:
            body_text = body_text.split(":", 1)[1]
        words = body_text.split(";", 1)[0].split()
        if len(words) == width and not any(_is_number(w) for w in words):
            names = words
    if names is None:
        if width not in (2, 3):
            raise fail(name, f"{width} unnamed columns: name them in the fix print title (title \"# step time "
                             "vz1\"), or print time and vz1 (2 columns) or step, time and vz1 (3)")
        names = ["time", "vz1"] if width == 2 else ["step", "time", "vz1"]
    return _columns(names, data, name), declared, line_of


def _bad_line(text: str, start: int, lineno: int, width: int, name: str):
    """The error naming the first data line that is not ``width`` numbers."""
    for k, _, line in _lines(text, start, lineno):
        if not line or line.startswith("#"):
            continue
        fields = line.split("#", 1)[0].split()
        if len(fields) != width:
            return fail(name, f"line {k} has {len(fields)} values, the first data line {width} (a truncated or "
                              "mixed file)")
        bad = next((f for f in fields if not _is_number(f)), None)
        if bad is not None:
            return fail(name, f"line {k}: {quote(bad)} is not a number")
    return fail(name, "unreadable data lines")  # pragma: no cover - every failure above names its line


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _columns(names: list[str], data: np.ndarray, name: str) -> dict[str, np.ndarray]:
    """``{"t", "v", "vK"...}`` from named columns (``data`` shape (n, len(names)))."""
    lowered = [n.lower() for n in names]
    t = next((lowered.index(n) for n in _TIME_NAMES if n in lowered), None)
    v = next((lowered.index(n) for n in _VZ1_NAMES if n in lowered), None)
    if t is None or v is None:
        missing = "time" if t is None else "vz1"
        raise fail(name, f"no column {missing!r} among {' '.join(names)!r} (the time and grain 1's vz are needed)")
    out = {"t": data[:, t].copy(), "v": data[:, v].copy()}
    for j, n in enumerate(lowered):
        match = _VZ_GRAIN.match(n)
        if match and j != v and match.group(1) != "1":
            out[f"v{int(match.group(1))}"] = data[:, j].copy()
    return out


def _read_dump(text: str, name: str):
    """Atom 1's ``vz`` and the frame times of a text dump, the units its frames declare and each frame's line."""
    times, values, declared, rows = [], [], [], []
    lines = _lines(text)
    frame: dict = {}

    def value_after(item: str) -> tuple[int, str]:
        for k, _, line in lines:
            if line:
                return k, line
        raise fail(name, f"the file ends after 'ITEM: {item}' (a truncated dump)")

    for k, _, line in lines:
        if not line:
            continue
        if not line.startswith("ITEM:"):
            raise fail(name, f"line {k}: expected an 'ITEM:' line of a dump, got {quote(line)}")
        item = line[5:].strip()
        head = item.split()[0].upper() if item.split() else ""
        if head == "UNITS":
            declared += _style(name, value_after(item)[1], f"line {k}")
        elif head in ("TIME", "TIMESTEP"):
            frame[head] = _dump_number(*value_after(item), name)
        elif head == "NUMBER" and item.upper().startswith("NUMBER OF ATOMS"):
            frame["atoms"] = int(_dump_number(*value_after(item), name))
        elif head == "BOX":
            for _ in range(3):
                value_after(item)
        elif head == "ATOMS":
            rows.append(k)
            _dump_atoms(lines, k, item.split()[1:], frame, name)
            if "TIME" not in frame:
                raise fail(name, f"the dump frame at line {k} has no 'ITEM: TIME': write the time with "
                                 "dump_modify ID time yes")
            if len(times) >= MAX_SIGNAL_SAMPLES:
                raise fail(name, f"more than {MAX_SIGNAL_SAMPLES} frames; a record holds at most that many samples")
            times.append(frame["TIME"])
            values.append(frame.pop("vz"))
            frame = {}
        else:
            raise fail(name, f"line {k}: unknown dump item {quote(line)}")
    if not times:
        raise fail(name, "no 'ITEM: ATOMS' frame (an empty or truncated dump)")
    columns = {"t": np.array(times, dtype=np.float64), "v": np.array(values, dtype=np.float64)}
    return columns, declared, rows.__getitem__


def _dump_number(line: int, text: str, name: str) -> float:
    try:
        return float(text.split()[0])
    except (ValueError, IndexError):
        raise fail(name, f"line {line}: {quote(text)} is not a number") from None


def _dump_atoms(lines, k: int, fields: list[str], frame: dict, name: str) -> None:
    """Read one frame's atom rows from the line iterator ``lines`` (its header at line ``k``); store atom 1's vz."""
    lowered = [f.lower() for f in fields]
    if "id" not in lowered or "vz" not in lowered:
        raise fail(name, f"line {k}: the dump's atoms have no 'id' and 'vz' columns ({quote(' '.join(fields))})")
    if "atoms" not in frame:
        raise fail(name, f"line {k}: 'ITEM: ATOMS' without 'ITEM: NUMBER OF ATOMS' before it")
    count = frame["atoms"]
    i_id, i_vz = lowered.index("id"), lowered.index("vz")
    seen = 0
    for j, _, line in lines:
        row = line.split()
        if len(row) != len(fields):
            raise fail(name, f"line {j} has {len(row)} values, the dump's atoms {len(fields)} (a truncated frame)")
        if row[i_id] == "1":
            frame["vz"] = _dump_number(j, row[i_vz], name)
        seen += 1
        if seen == count:
            break
    if seen < count:
        raise fail(name, f"line {k}: the frame announces {count} atoms but the file ends before them (a "
                         "truncated dump)")
    if "vz" not in frame:
        raise fail(name, f"the dump frame at line {k} has no atom 1 (grain 1)")
