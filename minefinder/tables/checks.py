"""Checks of a calibration table before it is used: the metadata schema, the array shapes the metadata
implies (checked on the ``.npy`` headers, before numpy allocates anything) and the arrays' contents.

Every failure is a :class:`~minefinder.base.errors.TableError` with one line naming the table and the field.
"""

from __future__ import annotations

import math

import numpy as np

from ..base.validate import number, shown
from ..base.errors import TableError
from ..scene.schema import INTEGRATORS

#: The features a table holds per grid point (vᵢ, depth, mass ratio): the top-grain echo's, the backscatter
#: ratio and the backscatter's leading-peak velocity and time at the probe grain.
FEATURES = ("onset_time", "peak_time", "peak_velocity", "max_abs", "backscatter_ratio", "backscatter_velocity",
            "backscatter_time")
#: Features that are NaN together where a grid point has no echo (``meta["missing_echoes"]``).
ECHO_FEATURES = ("onset_time", "peak_time", "peak_velocity", "max_abs")
#: Largest JSON string (metadata or fits) a table may hold, in characters.
MAX_JSON_CHARS = 4_000_000


def _num(value, where, name, **kw):
    return number(value, f"table {name} metadata {where}", error=TableError, **kw)


def _section(meta, key, name) -> dict:
    sec = meta.get(key)
    if not isinstance(sec, dict):
        raise TableError(f"table {name} metadata {key} must be an object, got {shown(sec)}")
    return sec


def _grid(values, where, name, *, integer=False, minimum=None, strict_min=False) -> list:
    if not isinstance(values, list) or not values:
        raise TableError(f"table {name} metadata {where} must be a non-empty list, got {shown(values)}")
    if len(values) > 100_000:
        raise TableError(f"table {name} metadata {where} has {len(values)} values")
    return [_num(v, where, name, integer=integer, minimum=minimum, strict_min=strict_min) for v in values]


def check_meta(meta: dict, name: str) -> dict:
    """Validate the version-1 metadata schema; returns the sizes it implies (``V, D, M, L, count, P_max``).

    Parameters
    ----------
    meta : dict
        The parsed ``meta`` JSON.
    name : str
        The table as messages quote it.
    """
    if not isinstance(meta.get("base_scene"), str):
        raise TableError(f"table {name} metadata base_scene must be the scene's TOML text, got "
                         f"{shown(meta.get('base_scene'))}")
    _num(meta.get("exponent"), "exponent", name, minimum=2.0, maximum=20.0)
    si = _num(meta.get("sample_interval"), "sample_interval", name, minimum=0.0, strict_min=True)
    _num(meta.get("backscatter_offset"), "backscatter_offset", name, minimum=1, integer=True)
    pd = _num(meta.get("pristine_duration"), "pristine_duration", name, minimum=0.0, strict_min=True)
    if "missing_echoes" in meta:
        _num(meta["missing_echoes"], "missing_echoes", name, minimum=0, integer=True)
    tpl = _section(meta, "template", name)
    _num(tpl.get("dt"), "template.dt", name, minimum=0.0, strict_min=True)
    _num(tpl.get("pre"), "template.pre", name, minimum=0.0)
    length = _num(tpl.get("length"), "template.length", name, minimum=1, maximum=100_000, integer=True)
    grids = _section(meta, "grids", name)
    vi = _grid(grids.get("vi"), "grids.vi", name, minimum=0.0, strict_min=True)
    depth = _grid(grids.get("depth"), "grids.depth", name, integer=True, minimum=1)
    mass = _grid(grids.get("mass_ratio"), "grids.mass_ratio", name, minimum=0.0, strict_min=True)
    count = _num(grids.get("count"), "grids.count", name, minimum=1, integer=True)
    solver = _section(meta, "solver", name)
    if solver.get("method") not in INTEGRATORS:
        raise TableError(f"table {name} metadata solver.method must be one of {', '.join(INTEGRATORS)}, got "
                         f"{shown(solver.get('method'))}")
    _num(solver.get("dt"), "solver.dt", name, minimum=0.0, strict_min=True)
    ratio = pd / si
    if ratio > 1e8:
        raise TableError(f"table {name} metadata: pristine_duration / sample_interval = {ratio:.3g} samples")
    return {"V": len(vi), "D": len(depth), "M": len(mass), "L": length, "count": count,
            "P_max": int(math.floor(ratio + 1e-9)) + 2, "grids": {"vi": vi, "depth": depth, "mass_ratio": mass}}


def expected_shapes(sizes: dict, grains: int) -> dict:
    """Shape of every array of a table of these sizes (``pristine_v``: ``(V, None)``, at most ``P_max``)."""
    V, D, M, L = sizes["V"], sizes["D"], sizes["M"], sizes["L"]
    return {"vi": (V,), "depth": (D,), "mass_ratio": (M,), "pristine_v": (V, None), "wall_echo_time": (V,),
            "leading_peak": (V, grains), "leading_peak_time": (V, grains), "template": (V, D, M, L),
            "template_valid": (V, D, M), "grain_steps": (V, D, M), **{k: (V, D, M) for k in FEATURES}}


def check_headers(members: dict, sizes: dict, grains: int, dtypes: dict, name: str) -> None:
    """Compare the ``.npy`` headers of the archive with the shapes and dtypes the metadata implies."""
    for key, want in expected_shapes(sizes, grains).items():
        if key not in members:
            raise TableError(f"table {name} is incomplete: no array {key!r}")
        shape, dtype = members[key]
        ok = len(shape) == len(want) and all(w is None or s == w for s, w in zip(shape, want))
        if key == "pristine_v" and ok and not 2 <= shape[1] <= sizes["P_max"]:
            ok = False
            want = (sizes["V"], f"2..{sizes['P_max']}")
        if not ok:
            raise TableError(f"table {name} array {key!r} has shape {shape}; its metadata implies {want}")
        if dtype.kind not in "fiu" or (np.dtype(dtypes[key]).kind == "i" and dtype.kind == "f"):
            raise TableError(f"table {name} array {key!r} has dtype {dtype}, expected {np.dtype(dtypes[key])}")


def check_contents(t, name: str) -> None:
    """Refuse non-finite, out-of-range or inconsistent contents of a built :class:`~minefinder.tables.Table`."""
    meta, N = t.meta, t.base_scene.chain.grains
    for g in ("vi", "depth", "mass_ratio"):
        if not np.array_equal(getattr(t, g), np.asarray(meta["grids"][g], dtype=getattr(t, g).dtype)):
            raise TableError(f"table {name} grid {g!r} differs from its metadata grids.{g}")
    if np.any(t.vi <= 0) or np.any(t.mass_ratio <= 0) or np.any(np.abs(t.mass_ratio - 1.0) < 1e-12):
        raise TableError(f"table {name}: vi and mass ratios must be > 0 and mass ratios not 1")
    if t.depth[0] < 1 or t.depth[-1] + t.count - 1 > N:
        raise TableError(f"table {name}: depths {t.depth[0]}..{t.depth[-1]} with {t.count} impurity grains lie "
                         f"beyond its chain of {N} grains")
    for key in ("pristine_v", "template", "wall_echo_time", "leading_peak_time", "leading_peak"):
        a = getattr(t, key)
        if key.startswith("leading_peak"):
            a = a[:, :int(t.depth[-1]) + t.count - 1]      # grains below the deepest impurity may be unreached
        if not np.all(np.isfinite(a)):
            raise TableError(f"table {name} array {key!r} has non-finite values")
    if np.any(t.wall_echo_time <= 0):
        raise TableError(f"table {name} array 'wall_echo_time' has values <= 0")
    if (t.pristine_v.shape[1] - 1) * t.sample_interval < t.wall_echo_time.max():
        raise TableError(f"table {name}: pristine_v ({t.pristine_v.shape[1]} samples) ends before its wall echo "
                         f"at t = {t.wall_echo_time.max():g} (truncated)")
    missing = np.isnan(t.peak_time)
    for key in FEATURES:
        a = getattr(t, key)
        if np.any(np.isinf(a)):
            raise TableError(f"table {name} array {key!r} has infinite values")
        if key in ECHO_FEATURES and not np.array_equal(np.isnan(a), missing):
            raise TableError(f"table {name} array {key!r} has NaN where the echo is not missing")
    if "missing_echoes" in meta and int(missing.sum()) != int(meta["missing_echoes"]):
        raise TableError(f"table {name}: {int(missing.sum())} grid points without an echo, its metadata says "
                         f"{meta['missing_echoes']}")
    if np.any(t.template_valid < 0) or np.any(t.template_valid > t.template.shape[-1]):
        raise TableError(f"table {name} array 'template_valid' lies outside 0..{t.template.shape[-1]}")
    if np.any(t.grain_steps < 0):
        raise TableError(f"table {name} array 'grain_steps' has negative values")
    check_physics(t, name)


def _spec_exponent(spec) -> float | None:
    """The exponent the table's calibration spec (TOML text) asked for, if it says."""
    import tomllib

    if not isinstance(spec, str):
        return None
    try:
        value = tomllib.loads(spec).get("calibration", {}).get("exponent")
    except (tomllib.TOMLDecodeError, AttributeError):
        return None
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def check_physics(t, name: str) -> None:
    """Refuse a table whose contents contradict the physics of the chain it claims to describe.

    * one contact exponent: the metadata's ``exponent``, that of its base scene (the chain simulated) and that
      of its calibration spec agree;
    * a pulse goes down: the leading peak reaches every grain later than the one above it, and every echo
      (``onset_time``, ``peak_time``) comes later from a deeper object, and before the bottom's echo;
    * an echo is something: where the table has an echo, its peak velocity is not 0 and its template is not
      all zeros over its valid samples.
    """
    n = float(t.meta["exponent"])
    claimed = {"its base scene's chain.exponent": float(t.base_scene.chain.exponent),
               "its calibration spec's exponent": _spec_exponent(t.meta.get("spec"))}
    for where, value in claimed.items():
        if value is not None and not math.isclose(value, n, rel_tol=0.0, abs_tol=1e-9):
            raise TableError(f"table {name}: metadata exponent {n:g} disagrees with {where} {value:g} (the "
                             "arrays and fits are those of the chain simulated)")
    reached = t.leading_peak_time[:, :int(t.depth[-1]) + t.count - 1]
    bad = np.argwhere(np.diff(reached, axis=1) <= 0)
    if bad.size:
        i, g = bad[0]
        raise TableError(f"table {name} array 'leading_peak_time': the pulse reaches grain {g + 2} at "
                         f"{reached[i, g + 1]:g}, not after grain {g + 1} ({reached[i, g]:g}; vi = {t.vi[i]:g}): "
                         "arrival times must increase with depth")
    for key in ("onset_time", "peak_time"):
        a = getattr(t, key)
        for i, k in np.ndindex(a.shape[0], a.shape[2]):
            series = a[i, :, k]
            have = np.flatnonzero(np.isfinite(series))
            drop = np.flatnonzero(np.diff(series[have]) <= 0)
            if drop.size:
                j0, j1 = have[drop[0]], have[drop[0] + 1]
                raise TableError(f"table {name} array {key!r}: the echo from depth {t.depth[j1]} arrives at "
                                 f"{series[j1]:g}, not after that from depth {t.depth[j0]} ({series[j0]:g}; "
                                 f"vi = {t.vi[i]:g}, mass ratio {t.mass_ratio[k]:g}): echo times must increase "
                                 "with depth")
        late = np.isfinite(a) & (a >= t.wall_echo_time[:, None, None])
        if key == "onset_time" and late.any():
            i, j, k = np.argwhere(late)[0]
            raise TableError(f"table {name} array 'onset_time': the echo from depth {t.depth[j]} starts at "
                             f"{a[i, j, k]:g}, after the bottom's echo ({t.wall_echo_time[i]:g})")
    echo = np.isfinite(t.peak_time)
    if np.any(echo & (t.peak_velocity == 0)):
        raise TableError(f"table {name} array 'peak_velocity' is 0 where the table has an echo (degenerate)")
    valid = np.arange(t.template.shape[-1]) < t.template_valid[..., None]
    flat = echo & (t.template_valid > 0) & ~np.any(valid & (t.template != 0), axis=-1)
    if flat.any():
        i, j, k = np.argwhere(flat)[0]
        raise TableError(f"table {name} array 'template': {int(flat.sum())} of its echo templates are all zeros "
                         f"(first at vi = {t.vi[i]:g}, depth {t.depth[j]}, mass ratio {t.mass_ratio[k]:g}); "
                         "a template is the echo's shape")
