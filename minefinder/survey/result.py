"""A survey's results: one row per echo (``results.csv``), the full estimate per record (``results.jsonl``), the
objects (``objects.csv``), and :class:`SurveyResult`, which holds them in Python."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..base.atomic import atomic_write_text
from ..base.errors import EstimateError, MissingDependencyError, OutputError
from .objects import OBJECT_COLUMNS, join_objects, layout

RESULT_COLUMNS = ("record", "x", "y", "status", "echo", "depth", "depth_low", "depth_high", "depth_m", "reflector",
                  "mass_ratio", "mass_ratio_low", "mass_ratio_high", "snr", "bottom", "searched_low",
                  "searched_high", "severity", "warnings", "error")
#: Severities, lowest first: nothing to say; notes only (the answer stands as reported); warnings (a number may
#: be wrong); the record could not be read or estimated.
SEVERITIES = ("none", "note", "warning", "error")


def severity(estimate: dict | None, error: dict | None) -> str:
    """The highest severity of what a record's result says: its warnings' ``severity`` fields (a warning in the
    older form, a bare string, counts as a warning), then whether any warning or note is there; never their
    words."""
    if error is not None or estimate is None:
        return "error"
    items = estimate.get("warnings") or ()
    if any(not isinstance(w, dict) or w.get("severity") != "note" for w in items):
        return "warning"
    return "note" if items or estimate.get("notes") else "none"


def record_rows(name: str, x: float, y: float, estimate: dict | None, error: dict | None) -> list[dict]:
    """The ``results.csv`` rows of one record: one per echo, or one saying nothing was found or what failed."""
    base = {"record": name, "x": x, "y": y, "severity": severity(estimate, error)}
    if estimate is None:
        msg = f"{error['type']}: {error['message']}" if error else "no result"
        return [dict(base, status="failed", error=msg)]
    bottom = (estimate.get("bottom") or {}).get("depth")
    searched = estimate.get("searched_depths") or (None, None)
    base.update(bottom=bottom, searched_low=searched[0], searched_high=searched[1],
                warnings=len(estimate.get("warnings") or ()))
    echoes = estimate.get("echoes") or []
    if not estimate.get("detected") or not echoes:
        status = "detected" if estimate.get("detected") else "none"     # detected without a trustworthy depth
        return [dict(base, status=status, snr=estimate.get("snr"))]
    rows = []
    for i, e in enumerate(echoes, start=1):
        lo, hi = e.get("depth_interval") or (None, None)
        mlo, mhi = e.get("mass_ratio_interval") or (None, None)
        rows.append(dict(base, status="detected", echo=i, depth=e.get("depth"), depth_low=lo, depth_high=hi,
                         depth_m=e.get("depth_m"), reflector=e.get("reflector"), mass_ratio=e.get("mass_ratio"),
                         mass_ratio_low=mlo, mass_ratio_high=mhi, snr=e.get("snr")))
    return rows


@dataclass
class SurveyResult:
    """What a survey found, record by record, and the objects its detections make.

    Attributes
    ----------
    folder : Path
        The output folder.
    records : list of dict
        Per record, in the survey's order: ``record``, ``x``, ``y``, ``key``, ``digest``, ``options``,
        ``estimate`` (the ``minefinder estimate --json`` object, or None) and ``error`` (None or ``type``,
        ``message``, ``final``).
    rows : list of dict
        The rows of ``results.csv`` (keys :data:`RESULT_COLUMNS`; missing values None).
    objects : list of dict
        The rows of ``objects.csv`` (keys :data:`~minefinder.survey.objects.OBJECT_COLUMNS`).
    fresh : int
        Records estimated in this call (the others were finished before).
    missing : int
        Records without a result (an interrupted survey).
    seconds : float
        Wall time of this call.
    """

    folder: Path
    records: list = field(default_factory=list)
    rows: list = field(default_factory=list)
    objects: list = field(default_factory=list)
    fresh: int = 0
    missing: int = 0
    seconds: float = 0.0

    @property
    def layout(self):
        """The probes' geometry (:class:`~minefinder.survey.objects.Layout`)."""
        return layout([r["x"] for r in self.records], [r["y"] for r in self.records])

    def columns(self) -> dict[str, np.ndarray]:
        """``results.csv`` as plain arrays, one per column (numbers as float with NaN for blanks)."""
        out = {}
        for c in RESULT_COLUMNS:
            values = [r.get(c) for r in self.rows]
            if all(v is None or isinstance(v, (int, float)) for v in values):
                out[c] = np.array([np.nan if v is None else float(v) for v in values])
            else:
                out[c] = np.array(["" if v is None else str(v) for v in values], dtype=object)
        return out

    def to_dataframe(self, what: str = "results"):
        """``results.csv`` (``what="results"``) or ``objects.csv`` (``"objects"``) as a pandas DataFrame.

        Raises
        ------
        MissingDependencyError
            pandas is not installed (use :attr:`rows`, :attr:`objects` or :meth:`columns`); an ImportError.
        EstimateError
            ``what`` is neither.
        """
        if what not in ("results", "objects"):
            raise EstimateError(f"what must be 'results' or 'objects', got {what!r}", parameter="what")
        try:
            import pandas as pd
        except ImportError:
            raise MissingDependencyError("to_dataframe needs pandas (pip install pandas); without it use "
                                         ".rows, .objects or .columns()") from None
        if what == "objects":
            return pd.DataFrame(self.objects, columns=list(OBJECT_COLUMNS))
        return pd.DataFrame(self.rows, columns=list(RESULT_COLUMNS))

    def summary(self) -> str:
        """A few lines: records, detections, failures, objects."""
        status = [r["status"] for r in self.rows]
        n_failed = sum(s == "failed" for s in status)
        n_found = len({r["record"] for r in self.rows if r["status"] == "detected"})
        lines = [f"{len(self.records)} records ({self.fresh} estimated now, {self.missing} unfinished): "
                 f"{n_found} with a detection, {n_failed} failed; {len(self.objects)} objects"]
        for o in self.objects:
            where = f"x {o['x_min']:g}..{o['x_max']:g}" + (f", y {o['y_min']:g}..{o['y_max']:g}"
                                                             if o["y_min"] != o["y_max"] else "")
            lines.append(f"  object {o['object']}: {o['reflector']}, depth {o['depth']:.2f} "
                         f"[{o['depth_low']:.2f}, {o['depth_high']:.2f}] grains, {where} ({o['probes']} probes)")
        return "\n".join(lines)


def build_result(folder, records: list[dict], *, depth_tolerance: float, fresh: int = 0, seconds: float = 0.0
                 ) -> SurveyResult:
    """Rows and objects of the finished ``records`` (entries with ``estimate``/``error``; None: unfinished)."""
    rows, detections, done = [], [], []
    for r in records:
        if r.get("estimate") is None and r.get("error") is None:
            continue
        done.append(r)
        probe = len(done) - 1
        for row in record_rows(r["record"], r["x"], r["y"], r.get("estimate"), r.get("error")):
            rows.append(row)
            if row.get("depth") is not None and row.get("depth_low") is not None:
                detections.append({"probe": probe, **{k: row[k] for k in ("record", "depth", "depth_low",
                                                                         "depth_high", "reflector", "mass_ratio")}})
    objects = join_objects(detections, [r["x"] for r in done], [r["y"] for r in done], depth_tolerance)
    return SurveyResult(Path(folder), done, rows, objects, fresh, len(records) - len(done), seconds)


def _csv_text(rows: list[dict], columns) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else _cell(row[k])) for k in columns})
    return buf.getvalue()


def _cell(value):
    return repr(value) if isinstance(value, float) else value


def write_results(result: SurveyResult) -> None:
    """Write ``results.csv``, ``results.jsonl`` and ``objects.csv`` into the folder, each atomically."""
    folder = result.folder
    atomic_write_text(folder / "results.csv", _csv_text(result.rows, RESULT_COLUMNS))
    lines = [json.dumps({k: r.get(k) for k in ("record", "x", "y", "key", "digest", "options", "estimate", "error")},
                        allow_nan=False) for r in result.records]
    atomic_write_text(folder / "results.jsonl", "".join(line + "\n" for line in lines))
    atomic_write_text(folder / "objects.csv", _csv_text(result.objects, OBJECT_COLUMNS))


def read_results(folder) -> list[dict]:
    """The records of a survey folder's ``results.jsonl`` (for figures of a finished survey)."""
    path = Path(folder) / "results.jsonl"
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"cannot read {str(path)!r}: {exc.strerror or exc} (not a survey folder?)",
                          parameter="folder") from None
    out = []
    for i, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
        except ValueError:
            raise OutputError(f"{str(path)!r}, line {i}: not JSON", parameter="folder") from None
        if not isinstance(entry, dict) or "record" not in entry:
            raise OutputError(f"{str(path)!r}, line {i}: not a survey record", parameter="folder")
        out.append(entry)
    return out
