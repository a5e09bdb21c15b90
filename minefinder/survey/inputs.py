"""What a survey is given: its records, their probe positions, the estimate options (global and per record).

Everything here is checked before any estimate runs: a record without a position, a record given twice (the
same name or the same bytes), an unknown option or a bad value is refused with one line.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..base.errors import EstimateError, SignalError
from ..base.limits import read_regular
from ..base.validate import number, shown
from ..inversion.detection import FALSE_ALARM

#: Largest positions or manifest CSV read (bytes).
MAX_TABLE_BYTES = 16 * 2**20
#: Estimate options a survey accepts (globally or per record in a manifest), with their kinds.
OPTIONS = {"vi": float, "exponent": float, "noise": float, "false_alarm": float, "scale": float,
           "units": str, "medium": str, "trigger": str, "time_column": str, "value_column": str}
#: Options whose value is a file; they enter a record's key by the file's content digest.
FILE_OPTIONS = ("table", "scene")
_CHUNK = 2**20


@dataclass(frozen=True)
class SurveyRecord:
    """One probe of a survey: its record file, position, content digest and effective estimate options.

    Attributes
    ----------
    name : str
        The record's file name (unique within a survey; the ``record`` column of every output).
    path : str
        The file as given.
    x, y : float
        Probe position (any length unit, the same for every probe).
    digest : str
        sha256 of the file's bytes (hex).
    options : dict
        The estimate options of this record (global ones overridden by its manifest row).
    key : str
        Identifies the result: the content digest, the options (files by their digest) and the minefinder
        version.
    unreadable : str
        Why the file could not be read (then ``digest`` is empty and the record becomes a row with this error).
    """

    name: str
    path: str
    x: float
    y: float
    digest: str
    options: dict = field(default_factory=dict)
    key: str = ""
    unreadable: str = ""


def file_digest(path, what: str = "record", error: type[Exception] = SignalError) -> str:
    """sha256 (hex) of a regular file's bytes, read in chunks."""
    p = Path(os.fspath(path))
    if not p.is_file():
        why = "is a directory" if p.is_dir() else "is not a regular file" if p.exists() else "no such file"
        raise error(f"{what} {shown(str(p), 200)}: {why}")
    h = hashlib.sha256()
    try:
        with open(p, "rb") as fh:
            while chunk := fh.read(_CHUNK):
                h.update(chunk)
    except OSError as exc:
        raise error(f"{what} {shown(str(p), 200)}: {exc.strerror or exc}") from None
    return h.hexdigest()


def check_options(options: dict | None, where: str = "estimate_options") -> dict:
    """The options as a clean dict (numbers checked, words among their choices); unknown names refused.

    Raises
    ------
    EstimateError
        ``parameter`` is ``where`` for an unknown name, the option's own name for a bad value.
    """
    out = {}
    for name, value in (options or {}).items():
        if value is None:
            continue
        if name in FILE_OPTIONS:
            out[name] = os.fspath(value)
            continue
        kind = OPTIONS.get(name)
        if kind is None:
            known = ", ".join(sorted((*OPTIONS, *FILE_OPTIONS)))
            raise EstimateError(f"{where}: unknown option {shown(name)} (known: {known})", parameter=where)
        if kind is float:
            lo = {"vi": 0.0, "noise": 0.0, "exponent": 1.0, "false_alarm": 1e-12}.get(name, -1e100)
            value = number(value, name, error=EstimateError, minimum=lo, maximum=1e100,
                           strict_min=name in ("vi", "exponent"), parameter=name)
            if name == "false_alarm" and value >= 1.0:
                raise EstimateError(f"false_alarm must be < 1, got {shown(value)}", parameter=name)
            if name == "scale" and value == 0.0:
                raise EstimateError("scale must not be 0", parameter=name)
        else:
            value = str(value)
            choices = {"units": ("program", "si"), "medium": ("fit", "table")}.get(name)
            if choices and value not in choices:
                raise EstimateError(f"{name} must be one of {', '.join(choices)}, got {shown(value)}",
                                    parameter=name)
        out[name] = value
    return out


def read_csv_table(path, what: str, parameter: str) -> list[dict]:
    """Rows of a small CSV file with a header (``#`` lines skipped), keys lower-cased and stripped."""
    try:
        raw = read_regular(Path(os.fspath(path)), MAX_TABLE_BYTES, f"{what} file", EstimateError)
    except EstimateError as exc:
        raise EstimateError(str(exc), parameter=parameter) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise EstimateError(f"{what} file {shown(str(path), 200)} is not UTF-8 text", parameter=parameter) from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    rows = list(csv.DictReader(io.StringIO("\n".join(lines))))
    if not lines or not rows:
        raise EstimateError(f"{what} file {shown(str(path), 200)} has no rows under a header", parameter=parameter)
    out = []
    for i, row in enumerate(rows, start=2):
        if None in row:
            raise EstimateError(f"{what} file {shown(str(path), 200)}, row {i}: more fields than the header",
                                parameter=parameter)
        out.append({(k or "").strip().lower().replace("-", "_"): (v or "").strip() for k, v in row.items()})
    if "record" not in out[0]:
        raise EstimateError(f"{what} file {shown(str(path), 200)} needs a 'record' column", parameter=parameter)
    return out


def _lookup(rows: list[dict], what: str, path, parameter: str) -> dict[str, dict]:
    by_name: dict[str, dict] = {}
    for row in rows:
        name = row["record"]
        if not name:
            raise EstimateError(f"{what} file {shown(str(path), 200)}: a row without a record name",
                                parameter=parameter)
        if name in by_name:
            raise EstimateError(f"{what} file {shown(str(path), 200)} lists record {shown(name)} twice",
                                parameter=parameter)
        by_name[name] = row
    return by_name


def _match(lookup: dict[str, dict], path: str) -> dict | None:
    """The row naming a record by its path as given, its file name or its stem."""
    p = Path(path)
    for name in (path, p.name, p.stem):
        if name in lookup:
            return lookup[name]
    return None


def read_positions(path) -> dict[str, tuple[float, float]]:
    """``record → (x, y)`` from a CSV with columns ``record``, ``x`` and optionally ``y`` (default 0)."""
    rows = read_csv_table(path, "positions", "positions")
    if "x" not in rows[0]:
        raise EstimateError(f"positions file {shown(str(path), 200)} needs an 'x' column", parameter="positions")
    out = {}
    for name, row in _lookup(rows, "positions", path, "positions").items():
        xy = []
        for axis in ("x", "y"):
            text = row.get(axis, "") or ("0" if axis == "y" else "")
            try:
                value = float(text)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise EstimateError(f"positions file {shown(str(path), 200)}: record {shown(name)} has {axis} = "
                                    f"{shown(text)}, not a finite number", parameter="positions")
            xy.append(value)
        out[name] = (xy[0], xy[1])
    return out


def read_manifest(path) -> dict[str, dict]:
    """``record → options`` from a CSV with a ``record`` column and one column per option (blank: the global)."""
    rows = read_csv_table(path, "manifest", "manifest")
    unknown = sorted(set(rows[0]) - {"record", *OPTIONS})
    if unknown:
        raise EstimateError(f"manifest file {shown(str(path), 200)}: unknown column(s) {', '.join(unknown)} "
                            f"(known: record, {', '.join(sorted(OPTIONS))})", parameter="manifest")
    out = {}
    for name, row in _lookup(rows, "manifest", path, "manifest").items():
        opts = {}
        for k, v in row.items():
            if k == "record" or v == "":
                continue
            if OPTIONS[k] is float:
                try:
                    opts[k] = float(v)
                except ValueError:
                    raise EstimateError(f"manifest file {shown(str(path), 200)}: record {shown(name)} has {k} = "
                                        f"{shown(v)}, not a number", parameter="manifest") from None
            else:
                opts[k] = v
        out[name] = check_options(opts, "manifest")
    return out


def record_key(digest: str, options: dict, file_digests: dict[str, str]) -> str:
    """The key of a record's result: its bytes, its options (files by content) and the minefinder version."""
    from .. import __version__

    opts = {k: (file_digests[k] if k in FILE_OPTIONS else v) for k, v in sorted(options.items())}
    text = json.dumps({"record": digest, "options": opts, "minefinder": __version__}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def plan_records(records, positions: dict, options: dict, per_record: dict | None = None) -> list[SurveyRecord]:
    """The survey's records in the order given, each with its position, digest, options and key.

    Parameters
    ----------
    records : sequence of path
        Record files (CSV/NPZ signals, WAV, scope CSV).
    positions : dict
        ``name → (x, y)``; a name may be the path as given, the file name or its stem.
    options : dict
        Global estimate options (checked by :func:`check_options`).
    per_record : dict, optional
        ``name → options`` overriding the global ones (a manifest).

    Raises
    ------
    SignalError
        A record given twice (the same file name, or the same bytes under two names). A file that cannot be
        read is not refused: its ``unreadable`` says why.
    EstimateError
        A record without a position (``parameter="positions"``), a manifest row naming no record.
    """
    paths = [os.fspath(r) for r in records]
    if not paths:
        raise SignalError("a survey needs at least one record", parameter="records")
    per_record = per_record or {}
    # the default made explicit, so the same survey keys alike whether or not the default was spelled out
    options = {"false_alarm": FALSE_ALARM, **check_options(options)}
    file_digests = {k: file_digest(options[k], k, EstimateError) for k in FILE_OPTIONS if k in options}
    names: dict[str, str] = {}
    digests: dict[str, str] = {}
    out = []
    used_manifest = set()
    for path in paths:
        name = Path(path).name
        if name in names:
            raise SignalError(f"record {shown(name)} is given twice ({shown(names[name], 120)} and "
                              f"{shown(path, 120)}): every probe needs its own record file", parameter="records")
        names[name] = path
        try:
            digest = file_digest(path)
        except SignalError as exc:      # it becomes a row with its error, like any record that cannot be read
            digest, unreadable = "", str(exc)
        else:
            unreadable = ""
        if digest and digest in digests:
            raise SignalError(f"records {shown(digests[digest], 120)} and {shown(path, 120)} hold the same bytes: "
                              "a duplicated record", parameter="records")
        digests[digest] = path
        xy = _match(positions, path)
        if xy is None:
            raise EstimateError(f"no position for record {shown(name)} in the positions file", parameter="positions")
        own = _match(per_record, path)
        if own is not None:
            used_manifest.add(id(own))
        opts = {**options, **(own or {})}
        out.append(SurveyRecord(name=name, path=path, x=float(xy[0]), y=float(xy[1]), digest=digest,
                                options=opts, key=record_key(digest, opts, file_digests), unreadable=unreadable))
    stray = [n for n, row in per_record.items() if id(row) not in used_manifest]
    if stray:
        raise EstimateError(f"the manifest names record(s) not in the survey: {', '.join(map(shown, stray[:5]))}",
                            parameter="manifest")
    return out


def survey_identity(records: list[SurveyRecord]) -> str:
    """A survey is its probes: the digest of its record names and their positions (not their contents, so a
    record measured again at the same probe belongs to the same survey)."""
    probes = sorted((r.name, repr(r.x), repr(r.y)) for r in records)
    return hashlib.sha256(json.dumps(probes).encode()).hexdigest()
