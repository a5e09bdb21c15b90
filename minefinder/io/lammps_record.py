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

import re

import numpy as np

from ..base.limits import MAX_SIGNAL_SAMPLES
from .checks import BadSamples, check_samples, fail, quote, resolve_units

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
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    if text.strip() and not text.endswith("\n"):
        # LAMMPS ends every line it prints: a last line without its end was cut, maybe inside a number
        raise fail(name, f"the last line (line {text.count(chr(10)) + 1}) has no line end: a truncated file")
    lines = text.split("\n")
    if len(lines) > 64 * MAX_SIGNAL_SAMPLES:
        raise fail(name, f"{len(lines)} lines: more than a record of {MAX_SIGNAL_SAMPLES} samples can hold")
    first = next((line.strip() for line in lines if line.strip()), "")
    if not first:
        raise fail(name, "file is empty (only whitespace)")
    reader = _read_dump if first.startswith("ITEM:") else _read_print
    columns, declared, rows = reader(lines, name)
    resolved = resolve_units(name, declared, units)
    try:
        check_samples(columns)
    except BadSamples as bad:
        where = "" if bad.row is None else f" at line {rows[bad.row]}"
        raise fail(name, bad.problem + where) from None
    return columns, resolved


def _style(name: str, style: str, where: str) -> list[tuple[str, str]]:
    """The minefinder units of LAMMPS unit ``style`` as a declaration, refusing a style without one."""
    key = style.lower()
    if key in _UNIT_STYLES:
        return [(where, _UNIT_STYLES[key])]
    what = "a LAMMPS unit style" if key in _KNOWN_STYLES else "not a LAMMPS unit style"
    raise fail(name, f"{where} declares units {quote(style)} ({what}); minefinder reads units lj (its program "
                     "units) and si")


def _read_print(lines: list[str], name: str):
    """Columns of a fix print file, its unit declarations and the line number of every data row."""
    comments, rows, numbers = [], [], []
    for k, line in enumerate(lines, start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            if not rows:
                comments.append((k, s))
            continue
        rows.append(k)
        numbers.append(s)
    if not rows:
        raise fail(name, "no data lines after the title (a fix print file that LAMMPS never printed into)")
    width = len(numbers[0].split())
    data = _numbers(numbers, rows, width, name)
    declared: list[tuple[str, str]] = []
    names = None
    for k, c in comments:
        body = c.lstrip("#").strip()
        match = _UNITS_IN_TITLE.search(body)
        if match:
            declared += _style(name, match.group(1), f"title line {k}")
        if ":" in body:
            body = body.split(":", 1)[1]
        words = body.split(";", 1)[0].split()
        if len(words) == width and not any(_is_number(w) for w in words):
            names = words
    if names is None:
        if width not in (2, 3):
            raise fail(name, f"{width} unnamed columns: name them in the fix print title (title \"# step time "
                             "vz1\"), or print time and vz1 (2 columns) or step, time and vz1 (3)")
        names = ["time", "vz1"] if width == 2 else ["step", "time", "vz1"]
    return _columns(names, data, name), declared, rows


def _numbers(numbers: list[str], rows: list[int], width: int, name: str) -> np.ndarray:
    """The data lines as an array of shape (n, width), or the first bad line named."""
    try:
        data = np.array([s.split() for s in numbers], dtype=np.float64)
        if data.ndim == 2 and data.shape[1] == width:
            return data
    except ValueError:
        pass
    for k, s in zip(rows, numbers):
        fields = s.split()
        if len(fields) != width:
            raise fail(name, f"line {k} has {len(fields)} values, the first data line {width} (a truncated or "
                             "mixed file)")
        bad = next((f for f in fields if not _is_number(f)), None)
        if bad is not None:
            raise fail(name, f"line {k}: {quote(bad)} is not a number")
    raise fail(name, "unreadable data lines")  # pragma: no cover - every failure above names its line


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


def _read_dump(lines: list[str], name: str):
    """Atom 1's ``vz`` and the frame times of a text dump, the units its frames declare and each frame's line."""
    times, values, declared, rows = [], [], [], []
    k, n = 0, len(lines)
    frame: dict = {}

    def value_after(item: str) -> str:
        nonlocal k
        while k < n and not lines[k].strip():
            k += 1
        if k >= n:
            raise fail(name, f"the file ends after 'ITEM: {item}' (a truncated dump)")
        k += 1
        return lines[k - 1].strip()

    while k < n:
        line = lines[k].strip()
        k += 1
        if not line:
            continue
        if not line.startswith("ITEM:"):
            raise fail(name, f"line {k}: expected an 'ITEM:' line of a dump, got {quote(line)}")
        item = line[5:].strip()
        head = item.split()[0].upper() if item.split() else ""
        if head == "UNITS":
            declared += _style(name, value_after(item), f"line {k}")
        elif head == "TIME":
            frame["time"] = _dump_number(value_after(item), k + 1, name)
        elif head == "TIMESTEP":
            frame["step"] = _dump_number(value_after(item), k + 1, name)
        elif head == "NUMBER" and item.upper().startswith("NUMBER OF ATOMS"):
            frame["atoms"] = int(_dump_number(value_after(item), k + 1, name))
        elif head == "BOX":
            k += 3
            if k > n:
                raise fail(name, "the file ends inside 'ITEM: BOX BOUNDS' (a truncated dump)")
        elif head == "ATOMS":
            rows.append(k)
            k = _dump_atoms(lines, k, item.split()[1:], frame, name)
            if "time" not in frame:
                raise fail(name, f"the dump frame before line {k} has no 'ITEM: TIME': write the time with "
                                 "dump_modify ID time yes")
            times.append(frame["time"])
            values.append(frame.pop("vz"))
            frame = {}
        else:
            raise fail(name, f"line {k}: unknown dump item {quote(line)}")
    if not times:
        raise fail(name, "no 'ITEM: ATOMS' frame (an empty or truncated dump)")
    return {"t": np.array(times, dtype=np.float64), "v": np.array(values, dtype=np.float64)}, declared, rows


def _dump_number(text: str, line: int, name: str) -> float:
    try:
        return float(text.split()[0])
    except (ValueError, IndexError):
        raise fail(name, f"line {line}: {quote(text)} is not a number") from None


def _dump_atoms(lines: list[str], k: int, fields: list[str], frame: dict, name: str) -> int:
    """Read one frame's atom rows from line index ``k``; store atom 1's vz in ``frame``; the next index."""
    lowered = [f.lower() for f in fields]
    if "id" not in lowered or "vz" not in lowered:
        raise fail(name, f"line {k}: the dump's atoms have no 'id' and 'vz' columns ({quote(' '.join(fields))})")
    if "atoms" not in frame:
        raise fail(name, f"line {k}: 'ITEM: ATOMS' without 'ITEM: NUMBER OF ATOMS' before it")
    count = frame["atoms"]
    if count < 1 or k + count > len(lines):
        raise fail(name, f"line {k}: the frame announces {count} atoms but the file ends before them (a "
                         "truncated dump)")
    i_id, i_vz = lowered.index("id"), lowered.index("vz")
    for j in range(k, k + count):
        row = lines[j].split()
        if len(row) != len(fields):
            raise fail(name, f"line {j + 1} has {len(row)} values, the dump's atoms {len(fields)} (a truncated "
                             "frame)")
        if row[i_id] == "1":
            frame["vz"] = _dump_number(row[i_vz], j + 1, name)
    if "vz" not in frame:
        raise fail(name, f"the dump frame ending at line {k + count} has no atom 1 (grain 1)")
    return k + count
