"""A calibration spec: the medium, the grids and the settings that define a table, with its TOML form.

A spec is read from a TOML file (``[calibration]`` and an optional inline ``[scene]``, see
``calibration/README.md``), validated once, and identified by :meth:`CalibrationSpec.digest` (the checkpoints
of an interrupted calibration belong to one digest). Program units throughout.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..base.toml import read_toml_file, read_toml_text, toml_inline, toml_tables, toml_value
from ..base.limits import MAX_GRID_POINTS, MAX_RUNS, MAX_TABLE_ARRAY_BYTES, MAX_TEMPLATE_SAMPLES, size_text
from ..base.validate import number, positive, positive_int, shown, shown_key
from ..base.errors import CalibrationError, SceneError
from ..scene.schema import Impurity, Scene


def parse_grid(value, name: str, *, integer: bool = False) -> tuple:
    """Parse a grid given as a list, a number or a string.

    Strings: ``"0.01,0.05,0.1"`` (list), ``"50:900:50"`` (start, inclusive stop, step) or ``"20:950:24g"``
    (24 geometrically spaced values; integer grids round them and drop duplicates).

    Returns
    -------
    tuple
        Sorted, duplicate-free values (``int`` for integer grids).

    Raises
    ------
    CalibrationError
        Malformed text, an empty grid, non-finite values or non-integers in an integer grid.
    """
    if isinstance(value, str):
        text = value.strip()
        if not text:
            raise CalibrationError(f"{name}: empty grid")
        try:
            if ":" in text:
                parts = [p.strip() for p in text.split(":")]
                if len(parts) != 3:
                    raise ValueError
                start, stop = float(parts[0]), float(parts[1])
                if not (math.isfinite(start) and math.isfinite(stop)):
                    raise CalibrationError(f"{name}: grid bounds must be finite in {shown(text)}")
                if parts[2].lower().endswith("g"):
                    count = float(parts[2][:-1])
                    if not count.is_integer() or count < 1 or start <= 0 or stop <= 0:
                        raise CalibrationError(f"{name}: a geometric grid {shown(text)} needs positive bounds and "
                                               "a whole count >= 1")
                    _check_count(count, name, text)
                    count = int(count)
                    values = list(np.geomspace(start, stop, count)) if count > 1 else [start]
                    if integer:    # the documented rounding of a geometric integer grid
                        values = [round(v) for v in values]
                else:
                    step = float(parts[2])
                    if not (step > 0 and math.isfinite(step)):
                        raise CalibrationError(f"{name}: grid step must be > 0 in {shown(text)}")
                    if stop < start:
                        raise CalibrationError(f"{name}: empty grid {shown(text)} (stop < start)")
                    count = math.floor((stop - start) / step + 1e-9) + 1
                    _check_count(count, name, text)
                    values = [start + i * step for i in range(int(count))]
            else:
                values = [float(p) for p in text.split(",") if p.strip()]
                _check_count(len(values), name, text)
        except CalibrationError:
            raise
        except (ValueError, OverflowError):
            raise CalibrationError(f"{name}: cannot parse grid {shown(value)} (use a,b,c or start:stop:step or "
                                   "start:stop:Ng)") from None
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        values = [value]
    elif isinstance(value, (list, tuple, np.ndarray)):
        values = list(value)
        _check_count(len(values), name, "the list")
    else:
        raise CalibrationError(f"{name}: expected a list or a grid string, got {shown(value)}")
    if len(values) == 0:
        raise CalibrationError(f"{name}: empty grid")
    out = []
    for v in values:
        v = number(v, f"{name} value", error=CalibrationError)
        if integer:
            if abs(v - round(v)) > 1e-6:
                raise CalibrationError(f"{name}: not an integer: {v:g}")
            v = int(round(v))
        out.append(v)
    return tuple(sorted(set(out)))


def _check_count(count: float, name: str, text: str) -> None:
    """Refuse a grid of more than MAX_GRID_POINTS values before building it."""
    if not count <= MAX_GRID_POINTS:
        raise CalibrationError(f"{name}: {shown(text)} has {count:.3g} values; the limit is {MAX_GRID_POINTS} "
                               "per grid")


@dataclass(frozen=True)
class CalibrationSpec:
    """Everything that defines a calibration table (program units).

    Attributes
    ----------
    base_scene : Scene
        The medium: its ``chain`` (with ``exponent`` set to this spec's) is used as is; impurities, impulse,
        sensor and solver of the base scene are replaced by the grid's.
    vi : tuple of float
        Impulse velocities (> 0), ascending.
    depths : tuple of int
        1-based depth of the shallowest impurity grain, ascending.
    mass_ratios : tuple of float
        Impurity mass / grain mass (> 0, not 1), ascending.
    count : int
        Number of consecutive impurity grains.
    sample_interval : float
        Sample interval of every recorded signal (time units).
    method : str
        Integrator (``"srkn4"``, ``"verlet"`` or ``"gear3"``).
    dt : float or "auto"
        Time step shared by all runs; ``"auto"`` takes the automatic step of the lightest impurity at the
        largest vᵢ, rounded to a divisor (or multiple) of ``sample_interval`` so samples fall on steps.
    template_dt, template_pre, template_length : float
        Template sample interval, the time it starts before the onset, and its total span (time units).
    backscatter_offset : int
        The backscattered peak v_b is measured this many grains above the impurity.
    fit_depth_min, fit_depth_max : float
        Depth range of the power-law fits.
    fit_mass_ratio : float
        Mass ratio whose v_b and v_r are fitted (the paper's 0.5; the nearest grid value is used).
    reference_vi : float
        vᵢ of the headline α and β (the paper's 0.1; the nearest grid value is used).
    """

    base_scene: Scene = field(default_factory=Scene)
    vi: tuple = (0.01, 0.05, 0.1)
    depths: tuple = tuple(range(50, 901, 50))
    mass_ratios: tuple = (0.5,)
    count: int = 5
    sample_interval: float = 0.002
    method: str = "srkn4"
    dt: float | str = "auto"
    template_dt: float = 0.01
    template_pre: float = 0.2
    template_length: float = 1.6
    backscatter_offset: int = 10
    fit_depth_min: float = 40.0
    fit_depth_max: float = 900.0
    fit_mass_ratio: float = 0.5
    reference_vi: float = 0.1
    #: Contact coefficient between two impurity grains, and between an impurity grain and a host grain, as
    #: ratios to the host's ``a`` (None: the host's law — impurities differ in mass only).
    contact_ratio: float | None = None
    host_contact_ratio: float | None = None

    def __post_init__(self):
        if not isinstance(self.base_scene, Scene):
            raise CalibrationError("base_scene must be a Scene")
        # The base scene keeps only its medium: impurities, impulse and sensors belong to the grid.
        base = self.base_scene
        if base.impurities or base.sensor.grains != (1,):
            object.__setattr__(self, "base_scene", base.pristine().with_(sensor={"grains": (1,)}))
        object.__setattr__(self, "vi", parse_grid(self.vi, "vi"))
        object.__setattr__(self, "depths", parse_grid(self.depths, "depths", integer=True))
        object.__setattr__(self, "mass_ratios", parse_grid(self.mass_ratios, "mass_ratios"))
        if self.vi[0] <= 0:
            raise CalibrationError(f"vi must be > 0, got {self.vi[0]:g}")
        if self.mass_ratios[0] <= 0:
            raise CalibrationError(f"mass ratios must be > 0, got {self.mass_ratios[0]:g}")
        if any(abs(m - 1.0) < 1e-12 for m in self.mass_ratios):
            raise CalibrationError("mass ratio 1 is no impurity (its echo is zero)")
        count = positive_int(self.count, "calibration.count (impurity grains)", error=CalibrationError)
        object.__setattr__(self, "count", count)
        n = self.base_scene.chain.grains
        if self.depths[0] < 1:
            raise CalibrationError(f"depths must be >= 1, got {self.depths[0]}")
        if self.depths[-1] + count - 1 > n:
            raise CalibrationError(f"depth {self.depths[-1]} with calibration.count = {count:.6g} impurity grains "
                                   f"lies beyond the chain of {n} grains (deepest allowed depth: "
                                   f"{max(n - count + 1, 0):.6g})")
        for key, toml in (("sample_interval", "sample_interval"), ("template_dt", "template.dt"),
                          ("template_length", "template.length")):
            positive(getattr(self, key), f"calibration.{toml}", error=CalibrationError)
        number(self.template_pre, "calibration.template.pre", error=CalibrationError, minimum=0.0,
               maximum=self.template_length, strict_max=True)
        for key in ("template_dt", "template_pre"):
            ratio = getattr(self, key) / self.sample_interval
            if abs(ratio - round(ratio)) > 1e-6:
                raise CalibrationError(f"{key} = {getattr(self, key):g} must be a multiple of the sample "
                                       f"interval {self.sample_interval:g}")
        if self.method not in ("srkn4", "verlet", "gear3"):
            raise CalibrationError(f"calibration.solver.method must be srkn4, verlet or gear3, got "
                                   f"{shown(self.method)}")
        if self.dt != "auto":
            positive(self.dt, "calibration.solver.dt", error=CalibrationError)
        object.__setattr__(self, "backscatter_offset", positive_int(self.backscatter_offset,
                                                                    "calibration.backscatter_offset",
                                                                    error=CalibrationError))
        for key, toml in (("fit_depth_min", "fit.depth_min"), ("fit_depth_max", "fit.depth_max"),
                          ("fit_mass_ratio", "fit.mass_ratio"), ("reference_vi", "fit.reference_vi")):
            positive(getattr(self, key), f"calibration.{toml}", error=CalibrationError)
        if not (0 < self.fit_depth_min < self.fit_depth_max):
            raise CalibrationError("the fit depth range needs 0 < calibration.fit.depth_min < "
                                   "calibration.fit.depth_max")
        for key in ("contact_ratio", "host_contact_ratio"):
            if getattr(self, key) is not None:
                positive(getattr(self, key), f"calibration.impurity_{key}", error=CalibrationError)
        self._check_size()

    def _check_size(self) -> None:
        """Refuse a sweep above the documented limits, and grid corners the simulator would refuse, before
        any run (or checkpoint directory) exists."""
        if self.n_runs > MAX_RUNS:
            raise CalibrationError(f"the grids ask for {self.n_runs} runs; the limit is {MAX_RUNS}")
        if self.template_samples > MAX_TEMPLATE_SAMPLES:
            raise CalibrationError(f"calibration.template length / dt = {self.template_samples:.3g} samples; the "
                                   f"limit is {MAX_TEMPLATE_SAMPLES}")
        v, d, m = self.grid_shape
        size = 4.0 * v * d * m * self.template_samples
        if size > MAX_TABLE_ARRAY_BYTES:
            raise CalibrationError(f"the table's templates would take {size_text(size)}; the limit is "
                                   f"{size_text(MAX_TABLE_ARRAY_BYTES)}")
        solver = {"method": self.method, "dt": self.dt}
        for vi in (self.vi[0], self.vi[-1]):
            for ratio in (self.mass_ratios[0], self.mass_ratios[-1]):
                try:
                    self.base_scene.with_(impurities=(self.impurity(self.depths[-1], ratio),),
                                          impulse={"velocity": vi}, solver=solver,
                                          sensor={"sample_interval": self.sample_interval, "duration": "auto"}
                                          if self.base_scene.chain.gravity > 0 or self.base_scene.chain.top_load > 0
                                          else {"sample_interval": self.sample_interval})
                except SceneError as exc:
                    raise CalibrationError(f"the run at vi = {vi:g}, mass ratio {ratio:g}: {exc}") from None

    def impurity(self, depth: int, ratio: float) -> Impurity:
        """The grid's impurity at ``depth`` with mass ratio ``ratio`` (and the spec's contact law)."""
        a = self.base_scene.chain.contact_coefficient
        return Impurity(depth=depth, count=self.count, mass=ratio * self.base_scene.chain.mass,
                        contact_coefficient=None if self.contact_ratio is None else self.contact_ratio * a,
                        host_contact_coefficient=None if self.host_contact_ratio is None
                        else self.host_contact_ratio * a)

    # -- derived -----------------------------------------------------------------------------------------
    @property
    def exponent(self) -> float:
        """Contact exponent n of the medium."""
        return self.base_scene.chain.exponent

    @property
    def grid_shape(self) -> tuple[int, int, int]:
        """``(V, D, M)``."""
        return len(self.vi), len(self.depths), len(self.mass_ratios)

    @property
    def n_runs(self) -> int:
        """Number of simulations: V pristine runs plus V·D·M impurity runs."""
        v, d, m = self.grid_shape
        return v + v * d * m

    @property
    def template_samples(self) -> int:
        """Template length L (samples)."""
        return int(round(self.template_length / self.template_dt))

    def probe(self, depth: int) -> int | None:
        """1-based probe grain of the backscatter measurement for an impurity at ``depth`` (None if < 2)."""
        g = int(depth) - self.backscatter_offset
        return g if g >= 2 else None

    def to_dict(self) -> dict:
        """Plain mapping (the TOML layout of :meth:`to_toml`)."""
        out = {
            "calibration": {
                "exponent": self.exponent, "vi": list(self.vi), "depths": list(self.depths),
                "mass_ratios": list(self.mass_ratios), "count": self.count,
                "sample_interval": self.sample_interval, "backscatter_offset": self.backscatter_offset,
                "solver": {"method": self.method, "dt": self.dt},
                "template": {"dt": self.template_dt, "pre": self.template_pre, "length": self.template_length},
                "fit": {"depth_min": self.fit_depth_min, "depth_max": self.fit_depth_max,
                        "mass_ratio": self.fit_mass_ratio, "reference_vi": self.reference_vi},
            },
            "scene": self.base_scene.to_dict(),
        }
        # Only when set, so the specs (and checkpoint digests) of mass-only impurities stay as they were.
        for key in ("contact_ratio", "host_contact_ratio"):
            if getattr(self, key) is not None:
                out["calibration"][f"impurity_{key}"] = getattr(self, key)
        return out

    def digest(self) -> str:
        """SHA-256 of the spec's canonical JSON: identifies the checkpoints that belong to it."""
        text = json.dumps(self.to_dict(), sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()

    def to_toml(self) -> str:
        """The spec as TOML text (round-trips through :meth:`from_toml_string`)."""
        d = self.to_dict()["calibration"]
        lines = ["[calibration]"]
        for key in ("exponent", "vi", "depths", "mass_ratios", "count", "sample_interval", "backscatter_offset",
                    "impurity_contact_ratio", "impurity_host_contact_ratio"):
            if key in d:
                lines.append(f"{key} = {toml_value(d[key])}")
        for sub in ("solver", "template", "fit"):
            lines.append(f"{sub} = {toml_inline(d[sub])}")
        lines.append("")
        lines += toml_tables("scene", self.base_scene.to_dict())
        return "\n".join(lines) + "\n"

    # -- construction --------------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict, *, base_dir: Path | None = None, **overrides) -> "CalibrationSpec":
        """Build a spec from its TOML mapping; keyword ``overrides`` (non-None) win over the file.

        The base scene is ``[scene]`` (an inline scene, same schema as a scene file), or ``scene = "file"``
        inside ``[calibration]`` (relative to ``base_dir``), or the paper's chain.
        Overrides: ``scene`` (Path of a scene file), ``exponent``, ``vi``, ``depths``, ``mass_ratios``,
        ``impurity_mass`` (masses in program units, converted to ratios with the chain's grain mass),
        ``count``.
        """
        if not isinstance(data, dict):
            raise CalibrationError("a calibration spec must be a TOML table")
        unknown = sorted(set(data) - {"calibration", "scene"})
        if unknown:
            raise CalibrationError(f"unknown spec section {shown(unknown[0])} (known: calibration, scene)")
        cal = data.get("calibration", {})
        if not isinstance(cal, dict):
            raise CalibrationError(f"[calibration] must be a table, got {shown(cal)}")
        cal = dict(cal)
        known = {"exponent", "vi", "depths", "mass_ratios", "count", "sample_interval", "backscatter_offset",
                 "solver", "template", "fit", "scene", "impurity_contact_ratio", "impurity_host_contact_ratio"}
        bad = sorted(set(cal) - known)
        if bad:
            raise CalibrationError(f"unknown key calibration.{shown_key(bad[0])} (known: {', '.join(sorted(known))})")
        scene_path = overrides.pop("scene", None)
        try:
            if scene_path is not None:
                base = Scene.from_toml(scene_path)
            elif "scene" in cal:
                if not isinstance(cal["scene"], str):
                    raise CalibrationError(f"calibration.scene must be a scene file name, got {shown(cal['scene'])}")
                p = Path(cal["scene"])
                base = Scene.from_toml(p if p.is_absolute() or base_dir is None else base_dir / p)
            elif "scene" in data:
                if not isinstance(data["scene"], dict):
                    raise CalibrationError(f"[scene] must be a table (an inline scene), got {shown(data['scene'])}")
                base = Scene.from_dict(data["scene"])
            else:
                base = Scene()
        except SceneError as exc:
            raise CalibrationError(f"base scene: {exc}") from None
        exponent = overrides.get("exponent")
        if exponent is None:
            exponent = cal.get("exponent", base.chain.exponent)
        try:
            base = base.with_(chain={"exponent": exponent})
        except SceneError as exc:
            raise CalibrationError(str(exc)) from None
        kwargs: dict = {"base_scene": base}
        for key in ("vi", "depths", "mass_ratios", "count", "sample_interval", "backscatter_offset"):
            if key in cal:
                kwargs[key] = cal[key]
        for key in ("contact_ratio", "host_contact_ratio"):
            if f"impurity_{key}" in cal:
                kwargs[key] = cal[f"impurity_{key}"]
        for sub, mapping in (("solver", {"method": "method", "dt": "dt"}),
                             ("template", {"dt": "template_dt", "pre": "template_pre",
                                           "length": "template_length"}),
                             ("fit", {"depth_min": "fit_depth_min", "depth_max": "fit_depth_max",
                                      "mass_ratio": "fit_mass_ratio", "reference_vi": "reference_vi"})):
            table = cal.get(sub, {})
            if not isinstance(table, dict):
                raise CalibrationError(f"calibration.{sub} must be a table, got {shown(table)}")
            bad = sorted(set(table) - set(mapping))
            if bad:
                raise CalibrationError(f"unknown key calibration.{sub}.{shown_key(bad[0])} (known: "
                                       f"{', '.join(mapping)})")
            for k, attr in mapping.items():
                if k in table:
                    kwargs[attr] = table[k]
        for key in ("vi", "depths", "mass_ratios", "count"):
            if overrides.get(key) is not None:
                kwargs[key] = overrides[key]
        if overrides.get("impurity_mass") is not None:     # masses in program units -> ratios
            masses = parse_grid(overrides["impurity_mass"], "impurity mass")
            kwargs["mass_ratios"] = tuple(m / base.chain.mass for m in masses)
        try:
            return cls(**kwargs)
        except SceneError as exc:
            raise CalibrationError(str(exc)) from None
        except TypeError as exc:
            raise CalibrationError(f"invalid spec: {exc}") from None

    @classmethod
    def from_toml(cls, path, **overrides) -> "CalibrationSpec":
        """Read a spec file (see :meth:`from_dict`); a missing or malformed file is a CalibrationError."""
        data = read_toml_file(path, "spec", CalibrationError)
        return cls.from_dict(data, base_dir=Path(path).parent, **overrides)

    @classmethod
    def from_toml_string(cls, text: str, **overrides) -> "CalibrationSpec":
        """Read a spec from TOML text (see :meth:`from_dict`)."""
        return cls.from_dict(read_toml_text(text, "spec", CalibrationError), **overrides)
