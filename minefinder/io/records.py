"""Records the way lab instruments write them: WAV files and oscilloscope CSV exports.

LAMMPS output (a ``fix print`` file or a text dump, :mod:`minefinder.io.lammps_record`) is read as a record too.

A bench recording differs from a :func:`minefinder.io.signal.read_signal` file in four ways, each handled here:

* **format** — a WAV file (16-, 24- or 32-bit PCM, 8-bit unsigned or 32/64-bit float; time from the sample
  rate) or a CSV export with any named time and value columns, optional comment and preamble lines before the
  header and optional unit rows after it (``(ms),(V)``, ``second,Volt``), delimiter ``,``, ``;`` or tab;
* **units of the value** — the sensor writes volts (or PCM samples, normalised to ±1 full scale); ``scale``
  converts them to velocity in the record's units (program units or m/s);
* **offset** — a DC offset of the sensor, measured on the samples before the impulse and removed;
* **trigger** — the record starts before the impulse. ``trigger="auto"`` finds the impulse (the first sample
  whose deviation from the pre-trigger level reaches half the impulse's), ``trigger=TIME`` takes the sample
  at that time; the record is then cut there and its time re-based so t = 0 is the impulse, which is what
  the inversion assumes. Without ``trigger`` a record whose first sample is not the impulse is refused.

:func:`read_record` returns the :class:`~minefinder.io.signal.Signal` and a :class:`RecordInfo` saying what
was found and done (sample rate, columns, trigger time and index, offset removed).
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import os
import re
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .checks import UNITS, check_samples, quote, refuse_bad_samples
from ..base.limits import MAX_SIGNAL_BYTES, MAX_SIGNAL_SAMPLES, read_regular
from ..base.validate import number
from ..base.errors import SignalError
from ..echo.noise import mad_sigma, robust_sigma
from .lammps_record import is_lammps_output, read_lammps
from .signal import Signal
from .wav import read_wav

__all__ = ["RecordInfo", "read_record", "IMPULSE_FRACTION", "MIN_PRE_TRIGGER", "TRIGGER_SNR"]

#: A sample belongs to the impulse when its deviation from the pre-trigger level reaches this fraction of
#: the impulse's (the largest deviation of the record: the top grain is fastest when it is struck).
IMPULSE_FRACTION = 0.5
#: The impulse must exceed the pre-trigger noise by this many standard deviations to be found.
TRIGGER_SNR = 10.0
#: Fewest pre-trigger samples from which an offset and a noise level are measured.
MIN_PRE_TRIGGER = 16
#: Largest deviation of printed times from a uniform grid, relative to the interval, that is taken as the
#: rounding of a uniform grid (scopes print times with few digits); beyond it the times are refused.
TIME_ROUNDING = 1e-2

_TIME_UNITS = {"s": 1.0, "sec": 1.0, "second": 1.0, "seconds": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6,
               "μs": 1e-6, "ns": 1e-9}
_VALUE_UNITS = {"v": 1.0, "volt": 1.0, "volts": 1.0, "mv": 1e-3, "uv": 1e-6, "µv": 1e-6, "μv": 1e-6,
                "m/s": 1.0, "m_per_s": 1.0}
_UNIT_IN_NAME = re.compile(r"^(.*?)\s*[(\[]\s*([^()\[\]]*?)\s*[)\]]\s*$")
_COMMENT_START = ("#", "%", "//")
#: Rows above a CSV record's numeric block searched for its header and unit rows.
_MAX_HEAD_ROWS = 100


@dataclass(frozen=True)
class RecordInfo:
    """What :func:`read_record` found in a record and did to it.

    Attributes
    ----------
    path : str
        The file read.
    kind : {"wav", "csv", "lammps"}
        Its format.
    encoding : str
        How the values were stored, e.g. ``"16-bit PCM"``, ``"32-bit float"``, ``"CSV volts"``.
    units : {"program", "si"}
        Units of the returned signal (time and velocity).
    sample_rate : float
        Samples per time unit (Hz in SI).
    samples : int
        Samples of the returned signal (from the impulse on).
    time_column, value_column : str
        The columns read (WAV: ``"sample rate"`` and ``"channel K"``).
    scale : float
        Factor from the stored value (volts, or PCM normalised to ±1) to velocity.
    offset : float
        DC offset removed, velocity units (0 when none was measured).
    trigger : {"none", "auto", "time"}
        How the impulse was located.
    trigger_index : int
        Index of the impulse sample in the file's samples (0: the record started at it).
    trigger_time : float
        Its time in the file's own time base (record's time units).
    impulse_velocity : float
        The velocity of the impulse sample after scaling and offset removal (≈ −vᵢ).
    pre_trigger_noise : float or None
        Standard deviation of the pre-trigger samples (robust, velocity units), when there are enough.
    times_regularised : bool
        The printed times were rounded versions of a uniform grid and were replaced by it.
    notes : tuple of str
        What was irregular in the file but did not stop the reading (a WAV chunk skipped, a file shorter
        than its header says).
    """

    path: str
    kind: str
    encoding: str
    units: str
    sample_rate: float
    samples: int
    time_column: str
    value_column: str
    scale: float
    offset: float
    trigger: str
    trigger_index: int
    trigger_time: float
    impulse_velocity: float
    pre_trigger_noise: float | None = None
    times_regularised: bool = False
    notes: tuple[str, ...] = ()

    def describe(self) -> str:
        """One line for a terminal: where the impulse was found and what was removed."""
        tu = "s" if self.units == "si" else "time units"
        parts = [f"record {self.path}: {self.encoding}, {self.sample_rate:.6g} samples per {tu.rstrip('s')}"
                 if self.units != "si" else f"record {self.path}: {self.encoding}, {self.sample_rate:.6g} Hz"]
        where = f"t = {self.trigger_time:.6g} {tu} (sample {self.trigger_index})"
        if self.trigger == "none":
            parts.append(f"starts at the impulse (v = {self.impulse_velocity:.4g})")
        else:
            found = "found automatically" if self.trigger == "auto" else "at the given trigger time"
            parts.append(f"impulse at {where}, {found}, v = {self.impulse_velocity:.4g}")
            if self.pre_trigger_noise is not None:
                parts.append(f"pre-trigger noise σ {self.pre_trigger_noise:.3g}")
            parts.append(f"offset {self.offset:.4g} removed; time re-based to the impulse")
        parts += [f"note: {note}" for note in self.notes]
        return "; ".join(parts)


def read_record(path: str | os.PathLike[str], *, time_column: str | int | None = None,
                value_column: str | int | None = None,
                scale: float | None = None, trigger: str | float | None = None, units: str = "program",
                remove_offset: bool = True) -> tuple[Signal, RecordInfo]:
    """Read an instrument record (WAV or oscilloscope CSV) as a surface signal that starts at the impulse.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.wav`` file, or a CSV text file (any other name).
    time_column, value_column : str or int, optional
        CSV header names of the time and the value columns (matched without case and without a unit in
        parentheses, so ``time`` finds ``Time (ms)``), or their 0-based column numbers. Default: the first column, and ``v`` if there is one,
        else the second column. For a multi-channel WAV, ``value_column`` is the channel number (default 0).
    scale : float, optional
        Velocity per stored unit (per volt, or per PCM full scale), in the record's units; negative for a
        sensor of inverted polarity. Default 1: the values are velocities already.
    trigger : "auto", float or None
        ``"auto"``: find the impulse; a number: the time of the impulse in the file's time base (record's
        units). The samples before it give the offset and the noise level and are dropped. ``None``: the
        record must start at the impulse.
    units : {"program", "si"}
        Units of the returned signal, of ``scale`` and of a ``trigger`` time. CSV times given in ``s``,
        ``ms``, ``us`` or ``ns`` (in the header or a unit row) are converted to seconds and need ``"si"``;
        a WAV's sample rate is per second in SI, per program time unit otherwise.
    remove_offset : bool
        Subtract the median of the pre-trigger samples (with a trigger and at least
        :data:`MIN_PRE_TRIGGER` samples before it).

    Returns
    -------
    signal : Signal
        The record from the impulse on: ``t`` shape (n,) starting at 0, ``v`` shape (n,) in ``units``.
    info : RecordInfo
        What was found (trigger time and index, offset, sample rate, columns).

    Raises
    ------
    SignalError
        For an unreadable or malformed file, a missing column, an unknown unit, an impulse that cannot be
        told from the pre-trigger noise, or a record that does not start at the impulse without ``trigger``;
        the error's ``parameter`` names the argument at fault where there is one.
    """
    p = Path(os.fspath(path))
    name = quote(os.fspath(p), 200)
    if units not in UNITS:
        raise SignalError(f"units must be one of {', '.join(map(repr, UNITS))}, got {units!r}", parameter="units")
    gain = 1.0 if scale is None else number(scale, "scale", error=SignalError, parameter="scale")
    if gain == 0.0:
        raise SignalError("scale must not be 0", parameter="scale")
    if not p.is_file():
        raise SignalError(f"record {name}: {'is a directory' if p.is_dir() else 'no such file'}")
    if p.suffix.lower() == ".wav":
        t, raw, meta = _read_wav(p, name, value_column, units)
    else:
        content = read_regular(p, MAX_SIGNAL_BYTES, "record", SignalError)
        if is_lammps_output(content, p.suffix):
            t, raw, meta = _read_lammps(content, name, units)
        else:
            t, raw, meta = _read_scope_csv(content, name, time_column, value_column, units)
    t, regular = _uniform_times(t, name)
    with np.errstate(over="ignore"):    # an overflow is refused by name just below
        v = raw * gain
    with refuse_bad_samples(lambda text: SignalError(f"record {name}: {text}"), "sample {}".format):
        check_samples({"t": t, "v": v})
    return _locate_impulse(t, v, trigger, remove_offset, name,
                           dict(meta, path=os.fspath(p), units=units, scale=gain, times_regularised=regular))


def _read_wav(p: Path, name: str, channel: str | None, units: str):
    rate, data, header = read_wav(p, name)
    k = 0
    if channel is not None:
        try:
            k = int(channel)
        except (ValueError, TypeError):
            raise SignalError(f"a WAV record's value column is a channel number, got {channel!r}",
                              parameter="value_column") from None
    channels = 1 if data.ndim == 1 else data.shape[1]
    if not 0 <= k < channels:
        raise SignalError(f"record {name} has {channels} channel(s); channel {k} does not exist",
                          parameter="value_column")
    x = data if data.ndim == 1 else data[:, k]
    kind = x.dtype.kind
    if kind == "f":
        values, encoding = x.astype(np.float64), f"{8 * x.dtype.itemsize}-bit float WAV"
    elif kind == "u" and x.dtype.itemsize == 1:
        values, encoding = (x.astype(np.float64) - 128.0) / 128.0, "8-bit PCM WAV"
    elif kind == "i":
        # scipy returns 24-bit samples left-aligned in int32, so one full scale serves 24 and 32 bits.
        bits = 8 * x.dtype.itemsize
        values = x.astype(np.float64) / float(2 ** (bits - 1))
        encoding = f"{header.bits or bits}-bit PCM WAV"
    else:  # pragma: no cover - scipy returns only the kinds above
        raise SignalError(f"record {name}: unsupported WAV sample type {x.dtype}")
    if rate <= 0 or values.size < 2:
        raise SignalError(f"record {name}: WAV file has no samples or no sample rate")
    t = np.arange(values.size, dtype=np.float64) / float(rate)
    return t, values, dict(kind="wav", encoding=encoding, sample_rate=float(rate), time_column="sample rate",
                           value_column=f"channel {k}", notes=header.notes)


def _read_lammps(content: bytes, name: str, units: str):
    """A LAMMPS fix print or dump file (:mod:`minefinder.io.lammps_record`): grain 1's vz and its times."""
    columns, _ = read_lammps(content, name, units)
    kind = "dump" if content.lstrip(b"\xef\xbb\xbf").lstrip().startswith(b"ITEM:") else "fix print"
    return columns["t"], columns["v"], dict(kind="lammps", encoding=f"LAMMPS {kind} vz of grain 1",
                                            sample_rate=float("nan"), time_column="time", value_column="vz1")


def _decode(raw: bytes, name: str) -> str:
    if b"\x00" in raw[:65536]:
        raise SignalError(f"record {name}: binary file; expected a CSV export or a .wav file")
    lines = max(raw.count(b"\n"), raw.count(b"\r"))
    if lines > 2 * MAX_SIGNAL_SAMPLES:      # comments and blank lines aside; the rows are counted exactly later
        raise SignalError(f"record {name} has {lines} lines; a record holds at most {MAX_SIGNAL_SAMPLES} samples")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:   # scope software often writes Latin-1 (µs)
        return raw.decode("latin-1")


def _content_lines(text: str):
    """``(line number, line)`` of the lines that are neither blank nor comments, split lazily."""
    for k, line in enumerate(io.StringIO(text, newline=None)):
        line = line.rstrip("\n")
        if line.strip() and not line.lstrip().lstrip('"').startswith(_COMMENT_START):
            yield k + 1, line


def _is_number(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False


def _split_unit(field: str) -> tuple[str, str | None]:
    """``"Time (ms)"`` → ``("time", "ms")``; ``"CH1"`` → ``("ch1", None)``."""
    text = field.strip().strip('"').strip()
    m = _UNIT_IN_NAME.match(text)
    if m:
        return m.group(1).strip().lower(), m.group(2).strip()
    return text.lower(), None


def _unit_of(text: str | None) -> str | None:
    if text is None:
        return None
    u = text.strip().strip("()[]").strip().lower()
    return u if (u in _TIME_UNITS or u in _VALUE_UNITS) else None


def _read_scope_csv(content: bytes, name: str, time_column: str | int | None, value_column: str | int | None,
                    units: str):
    text = _decode(content, name)
    # First pass: the row count (bounded before anything is stored per row) and the last rows, whose
    # field count decides the delimiter.
    count, tail = 0, deque(maxlen=20)
    for _, line in _content_lines(text):
        count += 1
        tail.append(line)
    if not count:
        raise SignalError(f"record {name}: no data (empty or only comments)")
    if count > MAX_SIGNAL_SAMPLES:
        raise SignalError(f"record {name} has {count} rows; a record holds at most {MAX_SIGNAL_SAMPLES} samples")
    delimiter = max((",", ";", "\t"), key=lambda d: (min(len(x.split(d)) for x in tail), d == ","))
    # Second pass: rows are parsed one at a time; only the few above the numeric block are kept (for the
    # header and unit rows), and the block's values go straight into arrays.
    line_no = [0]

    def content():
        for no, line in _content_lines(text):
            line_no[0] = no
            yield line

    reader = csv.reader(content(), delimiter=delimiter)
    rows = deque(maxlen=_MAX_HEAD_ROWS + 3)
    start, seen = None, 0
    for fields in reader:
        rows.append((line_no[0], [f.strip() for f in fields]))
        seen += 1
        if len(rows) >= 3 and all(len(r) >= 2 and _is_number(r[0]) and _is_number(r[1])
                                  for _, r in list(rows)[-3:]):
            start = len(rows) - 3
            break
    if start is None:
        raise SignalError(f"record {name}: no block of numeric rows (time, value) found")
    rows = list(rows)
    # Header: the last row above the data that is not a row of units; rows of units between it and the data.
    header, unit_row = None, None
    for _, fields in reversed(rows[:start]):
        if all(not f or _unit_of(f) for f in fields):
            unit_row = unit_row or fields
            continue
        header = fields
        break
    ncol = len(rows[start][1])
    names = header if header is not None else [f"column {j + 1}" for j in range(ncol)]
    keys = [_split_unit(f)[0] for f in names]
    ti = _column(keys, time_column, 0, names, name, "time_column")
    default_v = keys.index("v") if "v" in keys else 1
    vi = _column(keys, value_column, default_v, names, name, "value_column")
    t_unit = _unit_of(_split_unit(names[ti])[1]) or (_unit_of(unit_row[ti]) if unit_row and ti < len(unit_row)
                                                       else None)
    v_unit = _unit_of(_split_unit(names[vi])[1]) or (_unit_of(unit_row[vi]) if unit_row and vi < len(unit_row)
                                                       else None)
    data = np.empty((count - seen + 3, 2), dtype=np.float64)
    j = 0
    for no, r in itertools.chain(rows[start:], ((line_no[0], [f.strip() for f in fields]) for fields in reader)):
        try:
            data[j] = float(r[ti]), float(r[vi])
        except (ValueError, IndexError):
            raise SignalError(f"record {name}: line {no} is not a row of numbers in columns "
                              f"{quote(names[ti])} and {quote(names[vi])}") from None
        j += 1
    t, values = data[:j, 0], data[:j, 1]
    if t_unit is not None and t_unit in _TIME_UNITS:
        if units != "si":
            raise SignalError(f"record {name}: the time column {quote(names[ti])} is in {t_unit}, a physical "
                              "unit; read it with units='si'", parameter="units")
        t = t * _TIME_UNITS[t_unit]
    if v_unit is not None and v_unit in _VALUE_UNITS:
        values = values * _VALUE_UNITS[v_unit]
    encoding = f"CSV column {quote(names[vi])}" + (f" in {v_unit}" if v_unit else "")
    return t, values, dict(kind="csv", encoding=encoding, sample_rate=float("nan"),
                           time_column=names[ti], value_column=names[vi])


def _column(keys: list[str], wanted: str | int | None, default: int, names: list[str], name: str,
            parameter: str) -> int:
    if wanted is None:
        if default >= len(keys):
            raise SignalError(f"record {name} has only {len(keys)} column(s)", parameter=parameter)
        return default
    if isinstance(wanted, (int, np.integer)) and not isinstance(wanted, bool):
        if not 0 <= wanted < len(keys):
            raise SignalError(f"{parameter} {int(wanted)} does not exist: record {name} has {len(keys)} "
                              f"column(s), numbered from 0", parameter=parameter)
        return int(wanted)
    if not isinstance(wanted, str):
        raise SignalError(f"{parameter} must be a column name or a 0-based column number, got "
                          f"{type(wanted).__name__}", parameter=parameter)
    key = _split_unit(wanted)[0]
    for j, k in enumerate(keys):
        if k == key or names[j].strip().lower() == wanted.strip().lower():
            return j
    shown = ", ".join(quote(n) for n in names[:12])
    raise SignalError(f"record {name} has no column {quote(wanted)} (columns: {shown})", parameter=parameter)


def _uniform_times(t: np.ndarray, name: str) -> tuple[np.ndarray, bool]:
    """The times, or the uniform grid they round (scopes print times with few digits)."""
    n = t.size
    if n < 2:
        raise SignalError(f"record {name}: only {n} sample(s)")
    d = np.diff(t)
    if np.all(d > 0) and np.max(np.abs(d - np.median(d))) <= 1e-7 * np.median(d):
        return t, False
    k = np.arange(n, dtype=np.float64)
    slope, intercept = np.polyfit(k, t, 1)
    grid = intercept + slope * k
    if slope > 0 and np.max(np.abs(t - grid)) <= TIME_ROUNDING * slope:
        return grid, True
    k = int(np.argmax(np.abs(d - np.median(d)))) + 1
    raise SignalError(f"record {name}: sample times are not uniform: sample {k} is at t = {t[k]:.9g}, "
                      f"{(t[k] - t[k - 1]):.6g} after the previous one (median interval {np.median(d):.6g})")


def _locate_impulse(t: np.ndarray, v: np.ndarray, trigger, remove_offset: bool, name: str, meta: dict):
    n = v.size
    if trigger is None:
        k, mode = 0, "none"
    elif isinstance(trigger, str) and trigger.strip().lower() == "auto":
        k, mode = _auto_trigger(v, name), "auto"
    else:
        at = number(trigger, "trigger", error=SignalError, parameter="trigger")
        dt = (t[-1] - t[0]) / (n - 1)
        if not t[0] - dt / 2 <= at <= t[-1]:
            raise SignalError(f"trigger time {at:g} is outside the record ({t[0]:g} .. {t[-1]:g})",
                              parameter="trigger")
        k, mode = int(np.clip(np.rint((at - t[0]) / dt), 0, n - 2)), "time"
    pre = v[:max(k - 1, 0)]           # one guard sample: the impulse may rise between two samples
    offset, noise = 0.0, None
    if pre.size >= MIN_PRE_TRIGGER:
        level = float(np.median(pre))
        noise = mad_sigma(pre, centre=level)
        if remove_offset:
            offset = level
    v = v - offset
    if mode == "none":
        _require_impulse_first(v, name)
    if n - k < 2:
        raise SignalError(f"record {name}: the impulse is at the last sample", parameter="trigger")
    info = RecordInfo(samples=n - k, offset=offset, trigger=mode, trigger_index=k, trigger_time=float(t[k]),
                      impulse_velocity=float(v[k]), pre_trigger_noise=noise, **meta)
    if math.isnan(info.sample_rate):
        object.__setattr__(info, "sample_rate", float((n - 1) / (t[-1] - t[0])))
    sig = Signal(t[k:] - t[k], v[k:], units=meta["units"])
    return sig, info


def _auto_trigger(v: np.ndarray, name: str) -> int:
    """Index of the first sample whose deviation from the pre-trigger level reaches the impulse's level.

    A first pass takes the first sample with |v| at half the largest |v| (an offset below half the
    impulse cannot hide it); the samples before it give the pre-trigger level and noise, and the second
    pass repeats the search on the deviation from that level.
    """
    peak = int(np.argmax(np.abs(v)))
    k0 = int(np.argmax(np.abs(v) >= IMPULSE_FRACTION * abs(float(v[peak]))))
    pre = v[:max(k0 - 1, 0)]           # one guard sample: the impulse may rise between two samples
    if pre.size >= MIN_PRE_TRIGGER:
        level = float(np.median(pre))
        sigma = mad_sigma(pre, centre=level)
    else:   # no quiet stretch to measure: the noise of the first differences (white noise: σ·√2)
        level = 0.0
        sigma = robust_sigma(v, centred=False, min_differences=1)
    deviation = np.abs(v - level)
    peak = k0 + int(np.argmax(deviation[k0:]))
    height = float(deviation[peak])
    if height == 0.0 or height < TRIGGER_SNR * sigma:
        raise SignalError(f"record {name}: no impulse stands out of the pre-trigger noise (largest deviation "
                          f"{height:.3g}, noise σ {sigma:.3g}; need {TRIGGER_SNR:g} σ); give the impulse's "
                          "time as the trigger", parameter="trigger")
    return int(np.argmax(deviation[:peak + 1] >= IMPULSE_FRACTION * height))


def _require_impulse_first(v: np.ndarray, name: str) -> None:
    """Refuse a record whose first sample is not the impulse (|v| there below half the largest |v|)."""
    peak = int(np.argmax(np.abs(v)))
    if abs(v[0]) < IMPULSE_FRACTION * abs(v[peak]):
        raise SignalError(
            f"record {name} does not start at the impulse: |v| at the first sample is {abs(v[0]):.3g}, less "
            f"than half the largest |v| {abs(v[peak]):.3g} (sample {peak}); the inversion needs t = 0 at the "
            "impulse: give the trigger ('auto' finds it, or its time)", parameter="trigger")
