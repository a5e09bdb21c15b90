"""Recorded surface signals: the :class:`Signal` container and its CSV / NPZ files.

A *surface signal* is the velocity of grain 1 (the top grain of the chain, positive upward) sampled at
uniform times.  It is stored either as

* **CSV** (UTF-8 text), header first, so standard tools read it without options
  (``numpy.genfromtxt(path, names=True, delimiter=",")``, ``csv.DictReader``)::

      t,v,v60                     <- header: ``t`` first, ``v`` required, more sensor columns optional
      0.0,-0.1
      0.002,-0.0999876543210123
      ...

  The header names carry the units: ``t,v,v60`` are program units, ``t_s,v_m_per_s,v60_m_per_s`` are
  seconds and metres per second (SI); the suffixes are stripped on reading, so the columns are ``t``,
  ``v``, ``v60`` either way.  Lines starting with ``#`` are comments anywhere in the file (a free-text
  comment is written after the header).  Files of earlier versions, with a ``# units: si`` (or
  ``program``) comment line before a ``t,v`` header, are still read; a declaration that contradicts the
  header is an error.  Blank lines are ignored.

* **NPZ** (``numpy.savez`` archive) with 1-D arrays ``t`` and ``v``, optionally more 1-D arrays (extra
  sensor columns), a 0-d string array ``units`` and a 0-d string array ``comment``.  Pickled (object)
  arrays are refused.

Times must be finite, strictly increasing and uniform: every interval must agree with the median
interval to a relative :data:`UNIFORM_RTOL`.  At least :data:`MIN_SAMPLES` samples are required.

Every malformed input raises :class:`~minefinder.base.errors.SignalError` with a one-line message naming the
file and the problem (and the line, column or index where it applies).

Units: ``"program"`` means the simulator's program units (:data:`minefinder.physics.units.PROGRAM`), ``"si"``
means seconds and metres per second.  A signal carries the label; :meth:`Signal.converted` rescales.

The CSV and NPZ details live in :mod:`minefinder.io.csv` and :mod:`minefinder.io.npz`, the
checks shared by the container and both formats in :mod:`minefinder.io.checks`. LAMMPS output (a ``fix print``
file or a text dump) is read as a signal too (:mod:`minefinder.io.lammps_record`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from .checks import (MIN_SAMPLES, UNIFORM_RTOL, UNITS, BadSamples, as_column, check_magnitudes, check_name,
                     check_program_interval, check_samples, check_units, fail, printable, quote, refuse_bad_samples)
from .csv import header_comment_lines, read_csv, write_csv
from .lammps_record import is_lammps_output, read_lammps
from .npz import EMPTY_ZIP_MAGIC, ZIP_MAGIC, read_npz, write_npz
from ..base.limits import MAX_SIGNAL_BYTES, read_regular
from ..base.errors import SignalError
from ..forward.result import SimulationResult

__all__ = ["MIN_SAMPLES", "UNIFORM_RTOL", "UNITS", "Signal", "as_signal", "read_signal", "write_signal"]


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
        with refuse_bad_samples(lambda text: SignalError(f"invalid signal: {text}")):
            units = check_units(self.units)
            extra_in = {} if self.extra is None else self.extra
            if not isinstance(extra_in, Mapping):
                raise BadSamples(f"extra must be a mapping of name to array, got {type(extra_in).__name__}")
            columns = {"t": as_column("t", self.t), "v": as_column("v", self.v)}
            for name, values in extra_in.items():
                columns[check_name(name)] = as_column(name, values)
            check_samples(columns)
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

        The program units are the paper's (:data:`minefinder.physics.units.PROGRAM`); conversion is exact up to
        rounding and leaves a signal already in ``units`` unchanged (the same object).
        """
        from ..physics.units import PROGRAM, SI

        if units not in UNITS:
            raise SignalError(f"units must be one of {', '.join(map(repr, UNITS))}, got {units!r}")
        if units == self.units:
            return self
        src, dst = (PROGRAM, SI) if self.units == "program" else (SI, PROGRAM)
        ft = src.time_s / dst.time_s
        fv = src.velocity_m_s / dst.velocity_m_s
        return Signal(self.t * ft, self.v * fv, {k: c * fv for k, c in self.extra.items()}, units)


def as_signal(obj: Any) -> Signal:
    """The one conversion of a record to a :class:`Signal`.

    Parameters
    ----------
    obj : Signal, SimulationResult or (t, v)
        A :class:`Signal` is returned as is; a :class:`~minefinder.forward.SimulationResult` becomes its
        top-grain signal ``Signal(result.t, result.v, units=result.scene.units)``; a pair ``(t, v)`` of
        array_like of shape (n,) becomes ``Signal(t, v)`` (program units).

    Returns
    -------
    Signal

    Raises
    ------
    SignalError
        If ``obj`` is none of these (the message names its type), or its arrays do not form a valid
        :class:`Signal` (uniform, finite, at least :data:`MIN_SAMPLES` samples), or do not form a record the
        inversion can compute with: a value beyond :data:`~minefinder.io.checks.MAX_MAGNITUDE` (its squares
        and residuals overflow), or in program units a sample interval outside
        :data:`~minefinder.io.checks.PROGRAM_INTERVALS`.

    Notes
    -----
    A :class:`Signal` itself holds any finite values (files round-trip them); the bounds are those of a
    record to invert, checked here because every inversion entry point converts its record here.
    """
    if isinstance(obj, Signal):
        sig = obj
    elif isinstance(obj, SimulationResult):
        sig = Signal(obj.t, obj.v, units=obj.scene.units)
    elif isinstance(obj, (tuple, list)) and len(obj) == 2:
        sig = Signal(obj[0], obj[1])
    else:
        raise SignalError(f"expected a Signal, a SimulationResult or a (t, v) pair, got {type(obj).__name__}")
    with refuse_bad_samples(lambda text: SignalError(f"the record cannot be inverted: {text}")):
        check_magnitudes({"t": sig.t, "v": sig.v})
        check_program_interval(sig.t, sig.units)
    return sig


def read_signal(path: str | os.PathLike[str], *, units: str | None = None) -> Signal:
    """Read a surface signal from a CSV or NPZ file.

    The format is NPZ if the name ends with ``.npz`` (any case) or the content is a zip archive, LAMMPS output
    if :func:`~minefinder.io.lammps_record.is_lammps_output` recognises it (a ``fix print`` file or a text dump
    with grain 1's ``vz``, :mod:`minefinder.io.lammps_record`), otherwise CSV (see the module docstring).

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    units : {"program", "si"}, optional
        Expected unit system.  If the file declares units (CSV header ``t_s,v_m_per_s``, an older
        CSV's comment ``# units: si`` or NPZ array ``units``) they must agree; if it does not, this value is used.  Default: the file's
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
    name = quote(os.fspath(p), 200)
    if units is not None:
        with refuse_bad_samples(lambda text: SignalError(f"read_signal: {text}")):
            check_units(units)
    raw = _read_bytes(p, name)
    if not raw:
        raise fail(name, "file is empty")
    is_npz = raw.startswith((ZIP_MAGIC, EMPTY_ZIP_MAGIC)) or p.suffix.lower() == ".npz"
    reader = read_npz if is_npz else read_lammps if is_lammps_output(raw, p.suffix) else read_csv
    columns, file_units = reader(raw, name, units)
    extra = {k: c for k, c in columns.items() if k not in ("t", "v")}
    return Signal(columns["t"], columns["v"], extra, file_units)


def _read_bytes(p: Path, name: str) -> bytes:
    # Refuse devices, FIFOs (opened without blocking) and files above MAX_SIGNAL_BYTES before reading.
    return read_regular(p, MAX_SIGNAL_BYTES, "signal file", SignalError)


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
    is flushed, fsync-ed and renamed onto `path` (see :func:`minefinder.base.atomic.atomic_path`).  Values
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
        Free text stored as ``#`` comment lines right after the CSV header (NPZ: array ``comment``).
        It must not contain control characters (other than newlines and tabs) or a ``units:`` line.
        numpy and pandas (``comment="#"``) skip such lines; ``csv.DictReader`` does not, so leave it
        out for files meant for tools without comment support.
    units : {"program", "si"}, optional
        Unit system when `signal_or_t` is the time array (default ``"program"``).  Recorded in the
        CSV header names (``t,v`` or ``t_s,v_m_per_s``) or as array ``units`` (NPZ).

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
    lines = header_comment_lines(header_comment)

    target = Path(os.fspath(path))
    name = quote(os.fspath(target), 200)
    try:
        if target.suffix.lower() == ".npz":
            write_npz(target, signal, header_comment)
        else:
            write_csv(target, signal, lines)
    except OSError as exc:
        reason = printable(exc.strerror or str(exc), 120)
        raise SignalError(f"cannot write signal file {name}: {reason}") from None
    return target
