"""Calibration tables: versioned lookup tables of echo features over (vᵢ, depth, mass ratio).

A table is one ``.npz`` archive (no pickles) holding the arrays below plus two JSON strings, ``meta`` and
``fits``. It is written atomically and read with ``allow_pickle=False``; a file that is not a table, a
corrupt one, or one of an unknown schema raises :class:`~minefinder.base.errors.TableError` with a one-line message.
This module imports neither numba nor the simulator, so loading is fast (a few ms for a shipped table).

Arrays (program units, velocity positive upward; V vᵢ values, D depths, M mass ratios, N grains)
---------------------------------------------------------------------------------------------
``vi`` (V,), ``depth`` (D,) int, ``mass_ratio`` (M,)
    Ascending grids; depth is the 1-based index of the shallowest impurity grain, mass ratio is impurity mass /
    grain mass.
``pristine_v`` (V, P)
    Pristine top-grain velocity sampled at ``sample_interval`` from t = 0 past the bottom echo (by >= 3 time
    units). Stored as float32 (≈ 1e-7·vᵢ, far below any echo), returned as float64.
``wall_echo_time`` (V,)
    Onset of the bottom (wall) echo in the pristine signal.
``leading_peak``, ``leading_peak_time`` (V, N)
    Per grain, the first-pass leading peak v(d) (> 0) of the pristine down-going pulse and its time.
``onset_time``, ``peak_time``, ``peak_velocity``, ``max_abs`` (V, D, M)
    :func:`minefinder.echo.echo_features` of the echo (impurity minus pristine top velocity).
``backscatter_ratio``, ``backscatter_velocity``, ``backscatter_time`` (V, D, M)
    v_b / v(dᵢ), v_b and its time, ``backscatter_offset`` grains above the impurity (see
    :mod:`minefinder.calibrate`).
``template`` (V, D, M, L) float32, ``template_valid`` (V, D, M) int
    The echo every ``template_dt`` from ``onset_time - template_pre``; zero beyond ``template_valid`` samples
    (where the search window ended before the bottom echo).
``grain_steps`` (V, D, M) int
    Cost of each impurity run (grains integrated, summed over steps).
"""

from __future__ import annotations

import json
import math
import os
import zipfile
import zlib
from dataclasses import dataclass, field, fields
from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np

from ..base.atomic import atomic_path
from ..base.limits import (MAX_TABLE_ARRAY_BYTES, MAX_TABLE_FILE_BYTES, members_bytes, npz_members, open_regular,
                           size_text)
from .checks import FEATURES, MAX_JSON_CHARS, check_contents, check_headers, check_meta
from ..base.validate import shown
from ..base.errors import SceneError, TableError
from ..scene.schema import Scene
from .laws import TableLaws

SCHEMA_VERSION = 1
FORMAT = "minefinder-table"
#: Arrays of the archive and their dtypes on disk.
_ARRAYS = {
    "vi": np.float64, "depth": np.int64, "mass_ratio": np.float64, "pristine_v": np.float32,
    "wall_echo_time": np.float64, "leading_peak": np.float64, "leading_peak_time": np.float64,
    **{k: np.float64 for k in FEATURES}, "template": np.float32, "template_valid": np.int64,
    "grain_steps": np.int64,
}
#: Name pattern of the shipped tables of the paper's medium.
DEFAULT_NAME = "paper-n{exponent}.npz"


def _fmt_exponent(exponent: float) -> str:
    return f"{float(exponent):g}"


@dataclass(frozen=True, eq=False)
class Table:
    """A calibration table (see the module docstring for every array's meaning and shape).

    Arrays are read-only. Scalars: ``exponent``, ``count``, ``sample_interval``, ``template_dt``,
    ``template_pre``, ``backscatter_offset``, ``dt``, ``method``; ``base_scene`` is the medium (a pristine
    :class:`~minefinder.scene.Scene`); ``meta`` and ``fits`` are JSON-ready dicts.
    """

    meta: dict
    fits: dict
    base_scene: Scene
    vi: np.ndarray
    depth: np.ndarray
    mass_ratio: np.ndarray
    pristine_v: np.ndarray
    wall_echo_time: np.ndarray
    leading_peak: np.ndarray
    leading_peak_time: np.ndarray
    onset_time: np.ndarray
    peak_time: np.ndarray
    peak_velocity: np.ndarray
    max_abs: np.ndarray
    backscatter_ratio: np.ndarray
    backscatter_velocity: np.ndarray
    backscatter_time: np.ndarray
    template: np.ndarray
    template_valid: np.ndarray
    grain_steps: np.ndarray
    pristine_t: np.ndarray = field(init=False)

    def __post_init__(self):
        for f in fields(self):
            if not f.init:
                continue
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                v.setflags(write=False)
        t = np.arange(self.pristine_v.shape[1]) * self.sample_interval
        t.setflags(write=False)
        object.__setattr__(self, "pristine_t", t)
        _check_shapes(self)

    # -- scalars from the metadata ----------------------------------------------------------------------
    @property
    def exponent(self) -> float:
        """Contact exponent n."""
        return float(self.meta["exponent"])

    @property
    def count(self) -> int:
        """Impurity grains per impurity."""
        return int(self.meta["grids"]["count"])

    @property
    def impurity_contact_ratios(self) -> tuple[float | None, float | None]:
        """The calibrated impurities' contact law: ``a`` between impurity grains and between an impurity grain
        and the host, as ratios to the host's ``a`` (None: the host's own), from the table's spec."""
        import tomllib

        try:
            spec = tomllib.loads(str(self.meta.get("spec", ""))).get("calibration", {})
        except tomllib.TOMLDecodeError:
            return (None, None)
        out = []
        for key in ("impurity_contact_ratio", "impurity_host_contact_ratio"):
            value = spec.get(key)
            out.append(float(value) if isinstance(value, (int, float)) and not isinstance(value, bool)
                       and math.isfinite(value) and value > 0 else None)
        return tuple(out)

    @property
    def sample_interval(self) -> float:
        return float(self.meta["sample_interval"])

    @property
    def template_dt(self) -> float:
        return float(self.meta["template"]["dt"])

    @property
    def template_pre(self) -> float:
        return float(self.meta["template"]["pre"])

    @property
    def backscatter_offset(self) -> int:
        return int(self.meta["backscatter_offset"])

    @property
    def dt(self) -> float:
        """The integrator step shared by every run of the table."""
        return float(self.meta["solver"]["dt"])

    @property
    def method(self) -> str:
        return str(self.meta["solver"]["method"])

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(V, D, M)``."""
        return self.vi.size, self.depth.size, self.mass_ratio.size

    @cached_property
    def laws(self) -> TableLaws:
        """The fitted laws, typed (:class:`~minefinder.tables.laws.TableLaws` of ``fits``).

        Raises
        ------
        TableError
            The stored fits are malformed (the message names the field).
        """
        return TableLaws.from_dict(self.fits)

    def template_time(self) -> np.ndarray:
        """Time of each template sample relative to the onset, shape (L,): ``-template_pre + k·template_dt``."""
        return -self.template_pre + self.template_dt * np.arange(self.template.shape[-1])

    def arrays(self) -> dict[str, np.ndarray]:
        """Every stored array by name (what :func:`save_table` writes besides the JSON strings)."""
        return {name: getattr(self, name) for name in _ARRAYS}

    def summary(self) -> dict:
        """JSON-ready summary: the fitted laws, the grids' ranges and the metadata (``table show --json``)."""
        f = self.fits
        return {
            "exponent": self.exponent,
            "alpha": f.get("alpha"), "alpha_ci": f.get("alpha_ci"),
            "beta": f.get("beta"), "beta_ci": f.get("beta_ci"),
            "alpha_plus_beta": f.get("alpha_plus_beta"), "alpha_plus_beta_ci": f.get("alpha_plus_beta_ci"),
            "R": f.get("R"),
            "fit_settings": f.get("settings"),
            "grids": {
                "vi": {"min": float(self.vi[0]), "max": float(self.vi[-1]), "count": int(self.vi.size)},
                "depth": {"min": int(self.depth[0]), "max": int(self.depth[-1]), "count": int(self.depth.size)},
                "mass_ratio": {"min": float(self.mass_ratio[0]), "max": float(self.mass_ratio[-1]),
                               "count": int(self.mass_ratio.size), "values": self.mass_ratio.tolist()},
                "count": self.count,
            },
            "metadata": self.meta,
        }


def _check_shapes(t: Table) -> None:
    """Raise TableError if the arrays do not fit the grids."""
    V, D, M = t.vi.size, t.depth.size, t.mass_ratio.size
    N = t.base_scene.chain.grains
    expect = {"vi": (V,), "depth": (D,), "mass_ratio": (M,), "wall_echo_time": (V,), "leading_peak": (V, N),
              "leading_peak_time": (V, N), "template_valid": (V, D, M), "grain_steps": (V, D, M),
              **{k: (V, D, M) for k in FEATURES}}
    for name, shape in expect.items():
        if getattr(t, name).shape != shape:
            raise TableError(f"table array {name!r} has shape {getattr(t, name).shape}, expected {shape}")
    if t.pristine_v.ndim != 2 or t.pristine_v.shape[0] != V:
        raise TableError(f"table array 'pristine_v' has shape {t.pristine_v.shape}, expected ({V}, P)")
    if t.template.ndim != 4 or t.template.shape[:3] != (V, D, M):
        raise TableError(f"table array 'template' has shape {t.template.shape}, expected ({V}, {D}, {M}, L)")
    for name in ("vi", "depth", "mass_ratio"):
        g = getattr(t, name)
        if g.size == 0 or np.any(np.diff(g) <= 0):
            raise TableError(f"table grid {name!r} is empty or not strictly ascending")


def _jsonable(obj):
    """Replace NaN/inf by None and numpy scalars/arrays by Python objects (strict JSON)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def make_table(meta: dict, fits: dict, arrays: dict, *, name: str = "") -> Table:
    """Build a :class:`Table` from metadata (must hold ``base_scene`` TOML text), fits and arrays.

    Arrays are converted to the on-disk dtypes (float32 for ``pristine_v`` and ``template``) so a table in
    memory equals the same table after a save/load round trip. The metadata schema, the shapes and the
    contents are validated (``name`` is the file, for messages).
    """
    name = shown(name, 200) if name else "(in memory)"
    if not isinstance(meta, dict):
        raise TableError(f"table {name} metadata must be an object")
    if not isinstance(fits, dict):
        raise TableError(f"table {name} fits must be an object, got {shown(fits)}")
    sizes = check_meta(meta, name)
    missing = [k for k in _ARRAYS if k not in arrays]
    if missing:
        raise TableError(f"table {name} is missing array {missing[0]!r}")
    try:
        scene = Scene.from_toml_string(meta["base_scene"])
    except (KeyError, TypeError, SceneError) as exc:
        raise TableError(f"table {name} metadata has no valid base scene: {exc}") from None
    check_headers({k: (np.shape(a), np.asarray(a).dtype) for k, a in arrays.items()}, sizes, scene.chain.grains,
                  _ARRAYS, name)
    conv = {}
    for key, dtype in _ARRAYS.items():
        a = np.array(arrays[key], dtype=dtype, copy=True)
        if key == "pristine_v":     # float32 on disk, float64 for arithmetic
            a = a.astype(np.float64)
        conv[key] = a
    table = Table(meta=_jsonable(meta), fits=_jsonable(fits), base_scene=scene, **conv)
    check_contents(table, name)
    return table


def save_table(table: Table, path) -> Path:
    """Write ``table`` to ``path`` (``.npz``, compressed) atomically; returns the path.

    Raises
    ------
    TableError
        The file cannot be written (the message names it); an existing file is then left unchanged.
    """
    path = Path(path)
    arrays = {name: np.asarray(a, dtype=_ARRAYS[name]) for name, a in table.arrays().items()}
    meta = json.dumps(_jsonable(table.meta), sort_keys=True, allow_nan=False)
    fits = json.dumps(_jsonable(table.fits), sort_keys=True, allow_nan=False)
    try:
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, meta=np.array(meta), fits=np.array(fits), **arrays)
    except OSError as exc:
        raise TableError(f"cannot write table {str(path)!r}: {exc.strerror or exc}") from None
    return path


def load_table(path) -> Table:
    """Read a table written by :func:`save_table`.

    The file must be a regular file of at most :data:`~minefinder.base.limits.MAX_TABLE_FILE_BYTES`; its array
    headers are checked against the metadata, and their total size against
    :data:`~minefinder.base.limits.MAX_TABLE_ARRAY_BYTES`, before any array is read.

    Raises
    ------
    TableError
        Missing or non-regular file, a file that is not a minefinder table, a corrupt archive, an unknown
        schema version, metadata or arrays that break the schema (the message names the field).
    """
    name = shown(str(path), 200)
    fh = open_regular(path, MAX_TABLE_FILE_BYTES, "table file", TableError)
    try:
        with fh:
            members = npz_members(fh, f"table {name}", TableError)
            total = members_bytes(members)
            if total > MAX_TABLE_ARRAY_BYTES:
                raise TableError(f"table {name} holds {size_text(total)} of arrays once decompressed; the limit "
                                 f"is {size_text(MAX_TABLE_ARRAY_BYTES)}")
            for key in ("meta", "fits"):
                if key in members and members[key][1].itemsize > 4 * MAX_JSON_CHARS:
                    raise TableError(f"table {name} has a {key} entry of {size_text(members[key][1].itemsize)}")
            z = np.load(fh, allow_pickle=False)
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise TableError(f"{name} is not a calibration table (a single .npy array, not an .npz)")
            with z:
                if "meta" not in z.files:
                    raise TableError(f"{name} is not a minefinder calibration table (no 'meta' entry)")
                meta = _parse_json(z["meta"], name, "meta")
                if not isinstance(meta, dict) or meta.get("format") != FORMAT:
                    raise TableError(f"{name} is not a minefinder calibration table (unknown format)")
                version = meta.get("schema_version")
                if version != SCHEMA_VERSION:
                    raise TableError(f"table {name} has schema version {shown(version)}; this minefinder reads "
                                     f"version {SCHEMA_VERSION} (rebuild it with `minefinder calibrate`)")
                fits = _parse_json(z["fits"], name, "fits") if "fits" in z.files else {}
                sizes = check_meta(meta, name)
                try:
                    grains = Scene.from_toml_string(meta["base_scene"]).chain.grains
                except SceneError as exc:
                    raise TableError(f"table {name} metadata has no valid base scene: {exc}") from None
                check_headers(members, sizes, grains, _ARRAYS, name)
                arrays = {k: z[k] for k in _ARRAYS}
    except TableError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if "pickle" in msg.lower():   # numpy's guess for a file that is neither an .npz nor an .npy
            raise TableError(f"{name} is not a minefinder table (not an .npz archive of arrays)") from None
        raise TableError(f"{name} is not a readable calibration table ({shown(msg, 120)[1:-1]})") from None
    return make_table(meta, fits, arrays, name=str(path))


def _parse_json(entry, name, what):
    if entry.dtype.kind != "U" or entry.ndim != 0:
        raise TableError(f"{name} is not a minefinder calibration table ({what!r} is not a string)")
    try:
        return json.loads(str(entry[()]))
    except ValueError:
        raise TableError(f"table {name} has corrupt {what} (not JSON)") from None


# -- shipped defaults ---------------------------------------------------------------------------------------
def shipped_table_dir() -> Path:
    """Folder of the shipped tables.

    Installed, they are the package data ``minefinder/calibration/``; in a source checkout (where the
    repository's ``minefinder/`` is imported) they are the repository's top-level ``calibration/``, the
    folder the package data is built from.
    """
    here = Path(__file__).resolve().parents[1]  # the package folder (this file is in minefinder/tables/)
    for folder in (here / "calibration", here.parent / "calibration"):
        if any(folder.glob("paper-n*.npz")):
            return folder
    raise TableError(f"no shipped calibration tables found (looked in {str(here / 'calibration')!r} and "
                     f"{str(here.parent / 'calibration')!r})")


def available_default_tables() -> dict[float, Path]:
    """Exponent → path of every shipped table of the paper's medium."""
    out = {}
    for p in sorted(shipped_table_dir().glob("paper-n*.npz")):
        try:
            out[float(p.stem[len("paper-n"):])] = p
        except ValueError:
            continue
    return dict(sorted(out.items()))


def default_table_path(exponent: float = 2.5) -> Path:
    """Path of the shipped table of the paper's medium for contact exponent ``exponent``.

    Raises
    ------
    TableError
        No table ships for that exponent (the message lists those that do).
    """
    try:
        exponent = float(exponent)
    except (TypeError, ValueError):
        raise TableError(f"exponent must be a number, got {exponent!r}", parameter="exponent") from None
    for n, p in available_default_tables().items():
        if math.isclose(n, exponent, rel_tol=0, abs_tol=1e-9):
            return p
    have = ", ".join(_fmt_exponent(n) for n in available_default_tables()) or "none"
    raise TableError(f"no shipped calibration table for exponent {_fmt_exponent(exponent)} (available: {have}); "
                     "calibrate one for it", parameter="exponent")


def load_default_table(exponent: float = 2.5) -> Table:
    """Load the shipped table of the paper's medium for ``exponent`` (see :func:`default_table_path`)."""
    return load_table(default_table_path(exponent))


def shipped_table(exponent: float = 2.5) -> Table:
    """The shipped table for ``exponent``, loaded once per process and shared by every caller.

    A :class:`Table`'s arrays are read-only, so one instance (and the interpolants cached on it,
    :func:`~minefinder.tables.model.table_model`) serves every estimate; the file is read again only when it
    changes on disk (its size or modification time). :func:`load_default_table` reads a fresh copy.

    Raises
    ------
    TableError
        No table ships for ``exponent`` (as :func:`default_table_path`), or it cannot be loaded.
    """
    path = default_table_path(exponent)
    try:
        st = os.stat(path)
        stamp = (st.st_size, st.st_mtime_ns)
    except OSError:
        stamp = None           # load_table names the problem
    return _shipped_table(os.fspath(path), stamp)


@lru_cache(maxsize=16)
def _shipped_table(path: str, stamp) -> Table:
    return load_table(path)


def resolve_table(table=None, exponent: float | None = 2.5) -> Table:
    """The table to use, given a table, a path or nothing.

    Parameters
    ----------
    table : Table, path or None
        A :class:`Table` is used as is; a path (``str``, ``bytes`` or path-like) is loaded with
        :func:`load_table`; None takes the shipped table of the paper's medium for ``exponent`` (the one
        instance :func:`shipped_table` shares).
    exponent : float or None
        The contact exponent asked for; None means not given (then a shipped table is that of n = 2.5, and a
        given table is not checked).

    Returns
    -------
    Table

    Raises
    ------
    TableError
        ``table`` is of another type, cannot be loaded, or no shipped table exists for ``exponent``; or a
        given table's exponent differs from an ``exponent`` that was given.
    """
    if table is None:
        return shipped_table(2.5 if exponent is None else exponent)
    if isinstance(table, (str, bytes)) or hasattr(table, "__fspath__"):
        table = load_table(os.fsdecode(table))
    elif not isinstance(table, Table):
        raise TableError(f"table must be a Table, a path or None, got {type(table).__name__}", parameter="table")
    if exponent is not None:
        try:
            asked = float(exponent)
        except (TypeError, ValueError):
            raise TableError(f"exponent must be a number, got {exponent!r}", parameter="exponent") from None
        if not math.isclose(table.exponent, asked, rel_tol=0, abs_tol=1e-9):
            raise TableError(f"the table is for exponent {_fmt_exponent(table.exponent)}, not "
                             f"{_fmt_exponent(asked)}", parameter="exponent")
    return table


def tables_equal(a: Table, b: Table) -> bool:
    """True if two tables hold identical arrays (bit for bit, NaN equal to NaN), fits and grids.

    ``meta["created"]`` and ``meta["build"]`` (when and how fast it was built) are not compared.
    """
    for name in _ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        if x.shape != y.shape or x.dtype != y.dtype or not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
            return False
    strip = lambda m: {k: v for k, v in m.items() if k not in ("created", "build")}  # noqa: E731
    return a.fits == b.fits and strip(a.meta) == strip(b.meta)
