"""The fitted laws of a calibration table, typed.

A table stores its fits as one JSON mapping (``Table.fits``, written by
:func:`minefinder.calibrate.fit_table`). :class:`TableLaws` is that mapping as frozen dataclasses:
:meth:`TableLaws.from_dict` checks every field's type (a malformed mapping is a one-line
:class:`~minefinder.base.errors.TableError` naming the field) and :meth:`TableLaws.to_dict` gives back the exact
mapping, so ``TableLaws.from_dict(d).to_dict() == d`` for every stored table.

Conventions: exponents are of ``y = C · d**(-exponent)`` with d the depth in grains; vᵢ and prefactors are in
program units. A number that could not be computed (a confidence bound with no degree of freedom, a local
slope next to a missing point) is NaN here and ``null`` in the JSON; a whole fit that failed is None.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..base.validate import number, shown
from ..base.errors import TableError

__all__ = ["PowerLawFit", "RPoint", "PerViLaws", "CommonExponentFit", "AlphaEveryGrain", "LocalSlopes",
           "FitSettings", "TableLaws"]

# -- JSON values: read with the field named in any error, written back exactly -------------------------------
def _fail(where: str, what: str, value: Any) -> TableError:
    return TableError(f"table fits: {where} must be {what}, got {shown(value)}")


def _join(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name


def _mapping(d: Any, where: str, keys: tuple) -> dict:
    """``d`` as a dict holding exactly ``keys``."""
    if not isinstance(d, dict):
        raise _fail(where or "the fits", "a mapping", d)
    at = f"{where}: " if where else ""
    for k in keys:
        if k not in d:
            raise TableError(f"table fits: {at}missing key {k!r}")
    extra = sorted(set(d) - set(keys))
    if extra:
        raise TableError(f"table fits: {at}unknown key {extra[0]!r}")
    return d


def _float(v: Any, where: str, *, nan: bool = False) -> float:
    """A number (``null`` → NaN when ``nan``)."""
    if v is None and nan:
        return math.nan
    return number(v, f"table fits: {where}", error=TableError)


def _str(v: Any, where: str) -> str:
    if not isinstance(v, str):
        raise _fail(where, "a string", v)
    return v


def _ci(v: Any, where: str) -> tuple[float, float]:
    """A confidence interval ``[low, high]`` (``null`` bounds → NaN)."""
    if not isinstance(v, list) or len(v) != 2:
        raise _fail(where, "a list of two numbers", v)
    return (_float(v[0], f"{where}[0]", nan=True), _float(v[1], f"{where}[1]", nan=True))


def _array(v: Any, where: str, ndim: int) -> np.ndarray:
    """A read-only float array of ``ndim`` dimensions from nested lists (``null`` → NaN)."""
    def leaves(x, depth, path):
        if depth == 0:
            return _float(x, path, nan=True)
        if not isinstance(x, list):
            raise _fail(path, f"a list{' of lists' * (depth - 1)} of numbers", x)
        return [leaves(y, depth - 1, f"{path}[{i}]") for i, y in enumerate(x)]

    nested = leaves(v, ndim, where)
    try:
        a = np.array(nested, dtype=float)
    except ValueError:      # ragged
        raise _fail(where, "a rectangular array", v) from None
    if a.size == 0:
        a = a.reshape((0,) * ndim)
    if a.ndim != ndim:
        raise _fail(where, "a rectangular array", v)
    a.setflags(write=False)
    return a


def _num(x) -> float | None:
    """A scalar for JSON (NaN → None)."""
    return None if x is None or not math.isfinite(float(x)) else float(x)


def _list(a) -> list:
    """An array as nested JSON lists (NaN → None)."""
    def clean(x):
        return [clean(y) for y in x] if isinstance(x, list) else _num(x)
    return clean(np.asarray(a, dtype=float).tolist())


#: How each kind of field is read from JSON and written back (see :func:`_kind`).
_READ = {
    "float": _float,
    "number": lambda v, w: _float(v, w, nan=True),             # null: could not be computed (NaN)
    "optional": lambda v, w: None if v is None else _float(v, w),  # null: the fit failed
    "int": lambda v, w: int(number(v, f"table fits: {w}", error=TableError, integer=True)),
    "str": _str,
    "ci": _ci,
    "optional ci": lambda v, w: None if v is None else _ci(v, w),
    "array": lambda v, w: _array(v, w, 1),
    "array2": lambda v, w: _array(v, w, 2),
    "floats": lambda v, w: tuple(_array(v, w, 1).tolist()),
}
_WRITE = {
    "float": float, "number": _num, "optional": _num, "int": int, "str": str,
    "ci": lambda c: [_num(c[0]), _num(c[1])], "optional ci": lambda c: None if c is None else [_num(c[0]), _num(c[1])],
    "array": _list, "array2": _list, "floats": _list,
}


def _kind(kind, **kwargs):
    """A dataclass field stored in JSON as ``kind``: a key of :data:`_READ`, a record class, or
    ``("optional", cls)`` / ``("list", cls)``."""
    return field(metadata={"json": kind}, **kwargs)


def _read(kind, v: Any, where: str):
    if isinstance(kind, tuple):
        how, cls = kind
        if how == "optional":
            return None if v is None else cls.from_dict(v, where)
        if not isinstance(v, list):
            raise _fail(where, "a list", v)
        return tuple(cls.from_dict(x, f"{where}[{i}]") for i, x in enumerate(v))
    return kind.from_dict(v, where) if isinstance(kind, type) else _READ[kind](v, where)


def _write(kind, v):
    if isinstance(kind, tuple):
        return (None if v is None else v.to_dict()) if kind[0] == "optional" else [x.to_dict() for x in v]
    return v.to_dict() if isinstance(kind, type) else _WRITE[kind](v)


class _Record:
    """JSON form of a dataclass whose fields are declared with :func:`_kind`."""

    #: Keys stored besides the fields (derived from them; checked as numbers when read).
    _derived: tuple = ()

    def to_dict(self) -> dict:
        """JSON-ready mapping (NaN → None), as stored in a table."""
        return {f.name: _write(f.metadata["json"], getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: Any, where: str = ""):
        """Read :meth:`to_dict`'s mapping; a malformed one raises TableError naming the field."""
        d = _mapping(d, where, tuple(f.name for f in fields(cls)) + cls._derived)
        for key in cls._derived:
            _READ["optional"](d[key], _join(where, key))
        return cls(**{f.name: _read(f.metadata["json"], d[f.name], _join(where, f.name)) for f in fields(cls)})


# -- the laws -------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PowerLawFit(_Record):
    """Least-squares fit of ``y = C · x**(-exponent)`` in log-log, with t-distribution confidence intervals.

    Attributes
    ----------
    prefactor, exponent : float
        C (units of y) and the exponent.
    prefactor_ci, exponent_ci : tuple of float
        Confidence intervals (``confidence``, default 95 %); NaN with fewer than 3 points.
    cov : ndarray, shape (2, 2)
        Covariance of ``(ln C, exponent)``.
    x, y, residuals : ndarray, shape (K,)
        The fitted points and ``ln y - ln ŷ``.
    dof : int
        Degrees of freedom ``K - 2``.
    confidence : float
        Level of the intervals.
    """

    prefactor: float = _kind("number")
    exponent: float = _kind("number")
    prefactor_ci: tuple = _kind("ci")
    exponent_ci: tuple = _kind("ci")
    cov: np.ndarray = _kind("array2")
    x: np.ndarray = _kind("array")
    y: np.ndarray = _kind("array")
    residuals: np.ndarray = _kind("array")
    dof: int = _kind("int")
    confidence: float = _kind("float", default=0.95)

    _derived = ("rms_residual",)

    @property
    def rms_residual(self) -> float | None:
        """Root-mean-square of ``residuals`` (None without points)."""
        return float(np.sqrt(np.mean(np.square(self.residuals)))) if len(self.x) else None

    def to_dict(self) -> dict:
        return {**super().to_dict(), "rms_residual": _num(self.rms_residual)}


@dataclass(frozen=True)
class RPoint(_Record):
    """The prefactor R(vᵢ) of ``v_r / vᵢ = R · d**-(α+β)`` (the common exponent) at one impulse.

    Attributes
    ----------
    vi : float
        Impulse velocity.
    R : float
        Prefactor (dimensionless).
    ci : tuple of float
        Its confidence interval.
    """

    vi: float = _kind("float")
    R: float = _kind("number")
    ci: tuple = _kind("ci")


@dataclass(frozen=True, eq=False)
class PerViLaws(_Record):
    """One impulse's own fits: α of ``v(d)/vᵢ``, β of ``v_b/v(d)`` and α + β of ``v_r/vᵢ``.

    Attributes
    ----------
    vi : float
        Impulse velocity.
    alpha, beta, alpha_plus_beta : float or None
        Exponents (None: too few points to fit).
    alpha_ci, beta_ci, alpha_plus_beta_ci : tuple of float or None
        Their confidence intervals.
    alpha_fit, beta_fit, alpha_plus_beta_fit : PowerLawFit or None
        The full fits.
    """

    vi: float = _kind("float")
    alpha: float | None = _kind("optional")
    alpha_ci: tuple | None = _kind("optional ci")
    beta: float | None = _kind("optional")
    beta_ci: tuple | None = _kind("optional ci")
    alpha_plus_beta: float | None = _kind("optional")
    alpha_plus_beta_ci: tuple | None = _kind("optional ci")
    alpha_fit: PowerLawFit | None = _kind(("optional", PowerLawFit))
    beta_fit: PowerLawFit | None = _kind(("optional", PowerLawFit))
    alpha_plus_beta_fit: PowerLawFit | None = _kind(("optional", PowerLawFit))


@dataclass(frozen=True, eq=False)
class CommonExponentFit(_Record):
    """The α + β shared by every impulse: ``|v_r/vᵢ|_j = R_j · d**(-exponent)`` (prefactors in ``TableLaws.R``).

    Attributes
    ----------
    exponent : float
    exponent_ci : tuple of float
    dof : int
        Degrees of freedom (points minus J + 1 parameters).
    cov : ndarray, shape (J + 1, J + 1)
        Covariance of ``(ln R_1 … ln R_J, exponent)``.
    residuals : ndarray, shape (J, K)
        ``ln|y| - ln ŷ`` per impulse and fitted depth (NaN where a point was dropped).
    """

    exponent: float = _kind("number")
    exponent_ci: tuple = _kind("ci")
    dof: int = _kind("int")
    cov: np.ndarray = _kind("array2")
    residuals: np.ndarray = _kind("array2")


@dataclass(frozen=True)
class AlphaEveryGrain(_Record):
    """α fitted on every grain of the depth range at the reference vᵢ (the paper's Fig. 1b).

    Attributes
    ----------
    alpha : float
    alpha_ci : tuple of float
        Too narrow: neighbouring grains are correlated (``note`` says so).
    A : float
        Prefactor of ``v(d)/vᵢ = A · d**(-alpha)``.
    points : int
        Grains fitted.
    note : str
    """

    alpha: float = _kind("number")
    alpha_ci: tuple = _kind("ci")
    A: float = _kind("number")
    points: int = _kind("int")
    note: str = _kind("str")


@dataclass(frozen=True, eq=False)
class LocalSlopes(_Record):
    """Local log-log slopes ``-Δln|y| / Δln d`` between neighbouring grid depths, per impulse.

    Attributes
    ----------
    depth : ndarray, shape (D-1,)
        Geometric midpoints of neighbouring grid depths (grains).
    vi : ndarray, shape (V,)
    alpha, beta, alpha_plus_beta : ndarray, shape (V, D-1)
        Local slopes of ``v(d)``, ``v_b/v(d)`` and ``v_r`` (NaN next to a missing point).
    """

    depth: np.ndarray = _kind("array")
    vi: np.ndarray = _kind("array")
    alpha: np.ndarray = _kind("array2")
    beta: np.ndarray = _kind("array2")
    alpha_plus_beta: np.ndarray = _kind("array2")


@dataclass(frozen=True)
class FitSettings(_Record):
    """How the laws were fitted.

    Attributes
    ----------
    depth_min, depth_max : float
        Depth range of the fits (grains).
    depths_used : tuple of float
        Grid depths inside it.
    mass_ratio : float
        Mass ratio of the fitted v_b and v_r.
    reference_vi : float
        Impulse of the headline α and β.
    confidence : float
        Level of every interval.
    method : str
        In words.
    """

    depth_min: float = _kind("float")
    depth_max: float = _kind("float")
    depths_used: tuple = _kind("floats")
    mass_ratio: float = _kind("float")
    reference_vi: float = _kind("float")
    confidence: float = _kind("float")
    method: str = _kind("str")


@dataclass(frozen=True, eq=False)
class TableLaws(_Record):
    """Every fitted law of a table (see the module docstring); all None when the table has no fits.

    Attributes
    ----------
    alpha, alpha_ci, beta, beta_ci : float, tuple or None
        α and β at the reference vᵢ (``settings.reference_vi``); None if that fit failed.
    alpha_plus_beta, alpha_plus_beta_ci : float, tuple or None
        The exponent shared by all vᵢ (``alpha_plus_beta_fit``).
    R : tuple of RPoint
        Its prefactor per vᵢ, ascending vᵢ.
    alpha_every_grain : AlphaEveryGrain or None
    per_vi : tuple of PerViLaws
        Each vᵢ's own fits, ascending vᵢ.
    local_slope : LocalSlopes or None
    alpha_plus_beta_fit : CommonExponentFit or None
    settings : FitSettings or None
        None exactly when there are no fits.
    error : str or None
        Why there are no fits (e.g. a grid of one depth).
    """

    alpha: float | None = _kind("optional", default=None)
    alpha_ci: tuple | None = _kind("optional ci", default=None)
    beta: float | None = _kind("optional", default=None)
    beta_ci: tuple | None = _kind("optional ci", default=None)
    alpha_plus_beta: float | None = _kind("optional", default=None)
    alpha_plus_beta_ci: tuple | None = _kind("optional ci", default=None)
    R: tuple = _kind(("list", RPoint), default=())
    alpha_every_grain: AlphaEveryGrain | None = _kind(("optional", AlphaEveryGrain), default=None)
    per_vi: tuple = _kind(("list", PerViLaws), default=())
    local_slope: LocalSlopes | None = _kind(LocalSlopes, default=None)
    alpha_plus_beta_fit: CommonExponentFit | None = _kind(CommonExponentFit, default=None)
    settings: FitSettings | None = _kind(FitSettings, default=None)
    error: str | None = field(default=None)

    @property
    def fitted(self) -> bool:
        """True if the table holds fitted laws."""
        return self.settings is not None

    def to_dict(self) -> dict:
        """The mapping stored as ``Table.fits`` (JSON-ready): the laws if fitted, and ``error`` if set."""
        out = {f.name: _write(f.metadata["json"], getattr(self, f.name)) for f in _law_fields()} \
            if self.fitted else {}
        if self.error is not None:
            out["error"] = self.error
        return out

    @classmethod
    def from_dict(cls, d: Any, where: str = "") -> "TableLaws":
        """Read a table's ``fits`` mapping: all the laws or none, and an optional ``error``.

        Raises
        ------
        TableError
            A missing, unknown or mistyped field (the message names it).
        """
        if not isinstance(d, dict):
            raise _fail("the fits", "a mapping", d)
        error = None if d.get("error") is None else _str(d["error"], "error")
        laws = _law_fields()
        if not set(d) - {"error"}:
            return cls(error=error)
        _mapping(d, "", tuple(f.name for f in laws) + (("error",) if "error" in d else ()))
        return cls(error=error, **{f.name: _read(f.metadata["json"], d[f.name], f.name) for f in laws})


def _law_fields() -> tuple:
    return tuple(f for f in fields(TableLaws) if "json" in f.metadata)
