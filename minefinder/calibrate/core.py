"""Calibration: what one grid point of a sweep computes, and the power-law fits of a finished table.

A calibration of one medium (a base scene: grain, contact law, gravity, chain length) and one contact exponent n
runs, for every impulse vᵢ of its grid,

* one **pristine** run (no impurity) from t = 0 to past the bottom (wall) echo: the surface signal used for
  background subtraction, the per-grain first-pass leading peak ``v(d)`` of the down-going pulse, and the
  pristine velocity of every *probe* grain (``depth - backscatter_offset``, see below);
* one **impurity** run per (depth, mass ratio), stopped once its echo (and the template after it) is recorded.

All runs of a table share one integrator and one time step (the stable step of the *lightest* impurity, made a
divisor or multiple of the sample interval): the echo is a difference of two runs, and with a common step the
integrator's error cancels in it to far below either run's own error.

Feature definitions (program units, velocity positive upward; see :mod:`minefinder.signals`)
-----------------------------------------------------------------------------------------
echo
    Top-grain velocity of the impurity run minus the pristine run's, searched in ``[0, t_max]`` with
    ``t_max = min(end of the run, bottom-echo onset - BOTTOM_GUARD)`` so the impurity's change of the wall
    echo never enters.
onset_time, peak_time, peak_velocity, max_abs
    :func:`minefinder.signals.echo_features` of that echo — the very function the inversion calls. The onset
    is the first *sample* above the threshold (it is quantised to the sample interval, up to 0.09 grain of
    depth at 0.002); ``peak_time`` is located to sub-sample precision and is the arrival time to interpolate.
template
    The echo sampled every ``template_dt`` from ``onset_time - template_pre``; zero past ``t_max``
    (``template_valid`` counts the valid samples).
backscatter (v_b)
    The paper's β quantity: the leading peak of the wave reflected by the impurity, measured
    ``backscatter_offset`` (default 10) grains above the shallowest impurity grain as the first extremum
    (:func:`~minefinder.signals.echo_features`) of the *difference* between the impurity and pristine velocity
    of that grain. Subtracting the pristine run removes the incident pulse and its oscillating tail exactly,
    which is what the paper approximated by waiting until the reflected peak "separates from the tail of the
    incident signal". ``backscatter_ratio = v_b / v(dᵢ)`` with ``v(dᵢ) > 0`` the pristine leading peak at the
    impurity's depth; it carries the sign of ``v_b`` (negative for a light impurity, like ``peak_velocity``).
    The ratio moves by < 0.5 % between 1 and 10 grains above the impurity at depths >= 100 (≈ 3 % at depth 60);
    it decreases slowly as the reflected wave climbs (≈ 5 % over 100 grains), so the offset is part of the
    definition and is stored in the table.

Fits (:func:`fit_table`)
-----------------------
Ordinary least squares in log-log on the table's depth grid within ``[fit.depth_min, fit.depth_max]``
(default 40–900, past the surface transient the paper mentions), with 95 % confidence intervals from the
t distribution. The laws are only approximately power laws: their local slopes drift with depth (for Hertz the
returned peak's slope runs from ≈ 0.26 near the top to ≈ 0.49 at depth 900), so the fitted exponents depend on
the depth range *and on how the grid samples it* — a geometric depth grid weighs each octave equally. The
confidence intervals describe the scatter of the points about the fitted line (mostly this systematic
curvature), not a random error.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._toml import read_toml_file, read_toml_text
from ..errors import CalibrationError, SceneError
from ..scene import Impurity, Scene
from ..echo import BOTTOM_GUARD, echo_features, search_end

#: Impurity runs record this long (time units) after the end of the template, as a margin.
RUN_MARGIN = 0.3
#: Linear round-trip time is multiplied by this to bound the echo's arrival (nonlinear pulses are faster).
ARRIVAL_FACTOR = 1.02

FEATURES = ("onset_time", "peak_time", "peak_velocity", "max_abs", "backscatter_ratio")


# ----------------------------------------------------------------------------------------------------------
# grids
# ----------------------------------------------------------------------------------------------------------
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
                if parts[2].lower().endswith("g"):
                    count = int(parts[2][:-1])
                    if count < 1 or start <= 0 or stop <= 0:
                        raise CalibrationError(f"{name}: a geometric grid {text!r} needs positive bounds and "
                                               "a count >= 1")
                    values = list(np.geomspace(start, stop, count)) if count > 1 else [start]
                else:
                    step = float(parts[2])
                    if not step > 0:
                        raise CalibrationError(f"{name}: grid step must be > 0 in {text!r}")
                    if stop < start:
                        raise CalibrationError(f"{name}: empty grid {text!r} (stop < start)")
                    count = int(math.floor((stop - start) / step + 1e-9)) + 1
                    values = [start + i * step for i in range(count)]
            else:
                values = [float(p) for p in text.split(",") if p.strip()]
        except CalibrationError:
            raise
        except ValueError:
            raise CalibrationError(f"{name}: cannot parse grid {value!r} (use a,b,c or start:stop:step or "
                                   "start:stop:Ng)") from None
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        values = [value]
    elif isinstance(value, (list, tuple, np.ndarray)):
        values = list(value)
    else:
        raise CalibrationError(f"{name}: expected a list or a grid string, got {value!r}")
    if len(values) == 0:
        raise CalibrationError(f"{name}: empty grid")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise CalibrationError(f"{name}: not a number: {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise CalibrationError(f"{name}: not finite: {v!r}")
        if integer:
            r = round(v)
            if abs(v - r) > 1e-6 and not isinstance(value, str):
                raise CalibrationError(f"{name}: not an integer: {v!r}")
            v = int(r)
        out.append(v)
    return tuple(sorted(set(out)))


# ----------------------------------------------------------------------------------------------------------
# the spec
# ----------------------------------------------------------------------------------------------------------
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
        count = _positive_int(self.count, "impurity count")
        object.__setattr__(self, "count", count)
        n = self.base_scene.chain.grains
        if self.depths[0] < 1:
            raise CalibrationError(f"depths must be >= 1, got {self.depths[0]}")
        if self.depths[-1] + count - 1 > n:
            raise CalibrationError(f"depth {self.depths[-1]} with {count} impurity grains lies beyond the chain "
                                   f"of {n} grains (deepest allowed depth: {n - count + 1})")
        for key in ("sample_interval", "template_dt", "template_length"):
            _positive_float(getattr(self, key), key)
        if not (isinstance(self.template_pre, (int, float)) and 0 <= self.template_pre < self.template_length):
            raise CalibrationError(f"template_pre must be in [0, template_length), got {self.template_pre!r}")
        for key in ("template_dt", "template_pre"):
            ratio = getattr(self, key) / self.sample_interval
            if abs(ratio - round(ratio)) > 1e-6:
                raise CalibrationError(f"{key} = {getattr(self, key):g} must be a multiple of the sample "
                                       f"interval {self.sample_interval:g}")
        if self.method not in ("srkn4", "verlet", "gear3"):
            raise CalibrationError(f"method must be srkn4, verlet or gear3, got {self.method!r}")
        if self.dt != "auto":
            _positive_float(self.dt, "dt")
        object.__setattr__(self, "backscatter_offset", _positive_int(self.backscatter_offset,
                                                                     "backscatter_offset"))
        if not (0 < self.fit_depth_min < self.fit_depth_max):
            raise CalibrationError("the fit depth range needs 0 < depth_min < depth_max")
        _positive_float(self.fit_mass_ratio, "fit mass ratio")
        _positive_float(self.reference_vi, "reference vi")
        for key in ("contact_ratio", "host_contact_ratio"):
            if getattr(self, key) is not None:
                _positive_float(getattr(self, key), f"impurity {key.replace('_', ' ')}")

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
                lines.append(f"{key} = {_toml(d[key])}")
        for sub in ("solver", "template", "fit"):
            lines.append(f"{sub} = {{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in d[sub].items()) + " }")
        lines.append("")
        lines += _toml_tables("scene", self.base_scene.to_dict())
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
            raise CalibrationError(f"unknown spec section {unknown[0]!r} (known: calibration, scene)")
        cal = dict(data.get("calibration", {}))
        if not isinstance(cal, dict):
            raise CalibrationError("[calibration] must be a table")
        known = {"exponent", "vi", "depths", "mass_ratios", "count", "sample_interval", "backscatter_offset",
                 "solver", "template", "fit", "scene", "impurity_contact_ratio", "impurity_host_contact_ratio"}
        bad = sorted(set(cal) - known)
        if bad:
            raise CalibrationError(f"unknown key calibration.{bad[0]} (known: {', '.join(sorted(known))})")
        scene_path = overrides.pop("scene", None)
        try:
            if scene_path is not None:
                base = Scene.from_toml(scene_path)
            elif "scene" in cal:
                p = Path(cal["scene"])
                base = Scene.from_toml(p if p.is_absolute() or base_dir is None else base_dir / p)
            elif "scene" in data:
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
                raise CalibrationError(f"calibration.{sub} must be a table")
            bad = sorted(set(table) - set(mapping))
            if bad:
                raise CalibrationError(f"unknown key calibration.{sub}.{bad[0]} (known: {', '.join(mapping)})")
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
        return cls.from_dict(read_toml_text(text, "spec", CalibrationError), **overrides)


def _positive_float(value, name):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise CalibrationError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def _positive_int(value, name):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not float(value).is_integer() or value < 1:
        raise CalibrationError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _toml_tables(name: str, mapping: dict) -> list[str]:
    """TOML lines of a nested mapping under table ``name`` (sub-tables, arrays of tables, scalars, lists)."""
    lines = [f"[{name}]"]
    subs = []
    for k, v in mapping.items():
        if isinstance(v, dict):
            subs.append((k, v))
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, dict) for x in v):
            subs.append((k, list(v)))
        else:
            lines.append(f"{k} = {_toml(v)}")
    lines.append("")
    for k, v in subs:
        if isinstance(v, dict):
            lines += _toml_tables(f"{name}.{k}", v)
        else:
            for item in v:
                sub = _toml_tables(f"{name}.{k}", item)
                lines += ["[" + sub[0] + "]"] + sub[1:]
    return lines


def _toml(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


# ----------------------------------------------------------------------------------------------------------
# the plan: step, durations, probes (cheap, no simulation)
# ----------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Plan:
    """Quantities derived once from a spec and shared by every run.

    Attributes
    ----------
    dt : float
        The common time step.
    travel_time : ndarray, shape (N,)
        Linear one-way time of flight from grain 1 (pristine chain).
    pristine_duration : float
        Length of each pristine record (past the bottom echo by at least 3 time units).
    probes : tuple of int
        Probe grains recorded in the pristine runs (union over depths).
    """

    dt: float
    travel_time: np.ndarray
    pristine_duration: float
    probes: tuple

    def run_duration(self, spec: CalibrationSpec, depth: int) -> float:
        """Recording length of the impurity run at ``depth``: echo arrival bound + template + margin."""
        arrival = 2.0 * float(self.travel_time[depth - 1]) * ARRIVAL_FACTOR
        post = spec.template_length - spec.template_pre
        return float(min(arrival + post + RUN_MARGIN, self.pristine_duration))


def make_plan(spec: CalibrationSpec) -> Plan:
    """Resolve the common step, the durations and the probe grains of ``spec``."""
    from ..forward import ChainModel, resolve_solver

    pristine = spec.base_scene.with_(sensor={"sample_interval": spec.sample_interval, "duration": 1.0})
    model = ChainModel.from_scene(pristine)
    tt = model.travel_time()
    if spec.dt == "auto":
        # The stiffest contacts (deepest) around the lightest grains at the largest impulse set the stable step.
        lightest = pristine.with_(impulse={"velocity": spec.vi[-1]},
                                  impurities=[spec.impurity(spec.depths[-1], min(spec.mass_ratios[0], 1.0))],
                                  solver={"method": spec.method, "dt": "auto"})
        try:
            _, dt, _ = resolve_solver(lightest)
        except SceneError as exc:
            raise CalibrationError(str(exc)) from None
        ds = spec.sample_interval
        # samples on step ends: a divisor of the sample interval, or a whole multiple of it
        dt = ds / math.ceil(ds / dt - 1e-9) if dt < ds else ds * math.floor(dt / ds + 1e-9)
    else:
        dt = float(spec.dt)
    ch = pristine.chain
    bottom = 2.0 * float(tt[-1])
    # past the bottom echo by the template span and >= 3 time units, as the table contract asks
    duration = bottom * ARRIVAL_FACTOR + max(3.0, spec.template_length) + RUN_MARGIN
    if ch.bottom == "free" or not math.isfinite(duration):
        duration = bottom + max(3.0, spec.template_length) + RUN_MARGIN
    if not math.isfinite(duration):
        raise CalibrationError("the base scene's chain is not precompressed (no finite time of flight); "
                               "calibration needs gravity or a top load")
    probes = tuple(sorted({g for d in spec.depths if (g := spec.probe(d)) is not None}))
    return Plan(dt=dt, travel_time=tt, pristine_duration=float(duration), probes=probes)


# ----------------------------------------------------------------------------------------------------------
# runs (top-level functions: they are shipped to worker processes)
# ----------------------------------------------------------------------------------------------------------
def _solver(spec: CalibrationSpec, plan: Plan) -> dict:
    return {"method": spec.method, "dt": plan.dt}


def run_pristine(spec: CalibrationSpec, plan: Plan, ivi: int) -> dict:
    """Pristine run of impulse ``spec.vi[ivi]``.

    Returns
    -------
    dict of ndarray
        ``top`` (P,) top-grain velocity; ``probes`` (K, P) velocity of ``plan.probes``; ``leading_peak`` and
        ``leading_peak_time`` (N,); ``bottom_echo_time`` (scalar, NaN if none seen); ``grain_steps``.
    """
    from ..forward import simulate

    vi = spec.vi[ivi]
    grains = (1,) + tuple(g for g in plan.probes if g != 1)
    scene = spec.base_scene.with_(impulse={"velocity": vi}, solver=_solver(spec, plan),
                                  sensor={"grains": grains, "sample_interval": spec.sample_interval,
                                          "duration": plan.pristine_duration})
    res = simulate(scene, leading_peaks=True)
    top = res.v.copy()
    probes = np.stack([res.trace(g) for g in plan.probes]) if plan.probes else np.zeros((0, top.size))
    return {"top": top, "probes": probes, "leading_peak": res.leading_peak,
            "leading_peak_time": res.leading_peak_time,
            "bottom_echo_time": np.float64(bottom_echo_time(res.t, top, plan.travel_time)),
            "grain_steps": np.int64(res.grain_steps)}


def bottom_echo_time(t: np.ndarray, top: np.ndarray, travel_time: np.ndarray) -> float:
    """Onset of the bottom (wall) echo in a pristine top signal; NaN if none is found.

    The same :func:`~minefinder.signals.echo_features` onset as the impurity echoes, on the *unsubtracted*
    pristine signal searched from half the linear round-trip time to the wall (the initial ringing has decayed
    by 3–4 orders of magnitude by then).
    """
    feats = echo_features(t, top, t_min=float(travel_time[-1]))
    return float("nan") if feats is None else feats.onset_time


def run_point(spec: CalibrationSpec, plan: Plan, ivi: int, idepth: int, imass: int, pristine_top: np.ndarray,
              pristine_probe: np.ndarray | None, incident_peak: float, bottom_echo: float) -> dict:
    """Impurity run at grid point ``(ivi, idepth, imass)`` and its features.

    Parameters
    ----------
    pristine_top : ndarray, shape (>= M,)
        The pristine top signal of the same vᵢ (at least as long as this run).
    pristine_probe : ndarray, shape (>= M,) or None
        The pristine velocity of this depth's probe grain.
    incident_peak : float
        Pristine leading peak ``v(dᵢ)`` at the impurity's depth (> 0).
    bottom_echo : float
        Onset of the pristine bottom echo (ends the echo search).

    Returns
    -------
    dict
        The :data:`FEATURES` (float, NaN if no echo), ``backscatter_velocity``, ``backscatter_time``,
        ``template`` (L,) float32, ``template_valid`` (int) and ``grain_steps`` (int).
    """
    from ..forward import simulate

    vi, depth, ratio = spec.vi[ivi], spec.depths[idepth], spec.mass_ratios[imass]
    probe = spec.probe(depth)
    grains = (1,) if probe is None else (1, probe)
    duration = plan.run_duration(spec, depth)
    scene = spec.base_scene.with_(
        impulse={"velocity": vi}, solver=_solver(spec, plan),
        impurities=[spec.impurity(depth, ratio)],
        sensor={"grains": grains, "sample_interval": spec.sample_interval, "duration": duration})
    res = simulate(scene)
    m = res.t.size
    echo = res.v - pristine_top[:m]
    t_max = search_end(float(res.t[-1]), bottom_echo)
    out = extract_features(spec, res.t, echo, t_max)
    out["grain_steps"] = np.int64(res.grain_steps)
    vb, tb = float("nan"), float("nan")
    if probe is not None and pristine_probe is not None:
        fb = echo_features(res.t, res.trace(probe) - pristine_probe[:m], t_max=t_max)
        if fb is not None:
            vb, tb = fb.peak_velocity, fb.peak_time
    out["backscatter_velocity"] = vb
    out["backscatter_time"] = tb
    out["backscatter_ratio"] = vb / incident_peak if incident_peak > 0 else float("nan")
    return out


def extract_features(spec: CalibrationSpec, t: np.ndarray, echo: np.ndarray, t_max: float) -> dict:
    """Echo features and template of one top-grain echo (see the module docstring).

    Parameters
    ----------
    t, echo : ndarray, shape (M,)
        Sample times and the echo (impurity minus pristine top velocity).
    t_max : float
        End of the search window.
    """
    L = spec.template_samples
    template = np.zeros(L, dtype=np.float32)
    out = {k: float("nan") for k in FEATURES if k != "backscatter_ratio"}
    out["template"] = template
    out["template_valid"] = np.int64(0)
    feats = echo_features(t, echo, t_max=t_max)
    if feats is None:
        return out
    out.update(onset_time=feats.onset_time, peak_time=feats.peak_time, peak_velocity=feats.peak_velocity,
               max_abs=feats.max_abs)
    ds = spec.sample_interval
    stride = int(round(spec.template_dt / ds))
    i_on = int(round(feats.onset_time / ds))
    idx = i_on - int(round(spec.template_pre / ds)) + stride * np.arange(L)
    last = min(int(np.searchsorted(t, t_max, side="right")), t.size) - 1
    ok = (idx >= 0) & (idx <= last)
    template[ok] = echo[idx[ok]]
    out["template_valid"] = np.int64(np.count_nonzero(ok))
    return out


# ----------------------------------------------------------------------------------------------------------
# fits
# ----------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PowerLawFit:
    """Least-squares fit of ``y = C · x**(-exponent)`` in log-log, with t-distribution confidence intervals.

    Attributes
    ----------
    prefactor, exponent : float
        C and the exponent.
    prefactor_ci, exponent_ci : tuple of float
        Confidence intervals (``confidence``, default 95 %); NaN with fewer than 3 points.
    cov : ndarray, shape (2, 2)
        Covariance of ``(ln C, exponent)``.
    x, y, residuals : ndarray, shape (K,)
        The fitted points and ``ln y - ln ŷ``.
    dof : int
        Degrees of freedom ``K - 2``.
    """

    prefactor: float
    exponent: float
    prefactor_ci: tuple
    exponent_ci: tuple
    cov: np.ndarray
    x: np.ndarray
    y: np.ndarray
    residuals: np.ndarray
    dof: int
    confidence: float = 0.95

    def to_dict(self) -> dict:
        return {"prefactor": self.prefactor, "exponent": self.exponent, "prefactor_ci": list(self.prefactor_ci),
                "exponent_ci": list(self.exponent_ci), "cov": np.asarray(self.cov).tolist(), "dof": self.dof,
                "confidence": self.confidence, "x": np.asarray(self.x).tolist(),
                "y": np.asarray(self.y).tolist(), "residuals": np.asarray(self.residuals).tolist(),
                "rms_residual": float(np.sqrt(np.mean(np.square(self.residuals)))) if len(self.x) else None}


def _t_quantile(confidence, dof):
    from scipy import stats

    return float(stats.t.ppf(0.5 + 0.5 * confidence, dof)) if dof > 0 else float("nan")


def fit_power_law(x, y, *, confidence: float = 0.95) -> PowerLawFit:
    """Fit ``|y| = C · x**(-e)`` by ordinary least squares on ``ln|y|`` against ``ln x``.

    Parameters
    ----------
    x, y : array_like, shape (K,)
        Positive abscissae and non-zero ordinates (their sign is ignored); non-finite pairs are dropped.

    Returns
    -------
    PowerLawFit

    Raises
    ------
    CalibrationError
        Fewer than two usable points.
    """
    x = np.asarray(x, dtype=float)
    y = np.abs(np.asarray(y, dtype=float))
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    x, y = x[ok], y[ok]
    if x.size < 2:
        raise CalibrationError("a power-law fit needs at least two points")
    X = np.column_stack((np.ones_like(x), -np.log(x)))
    coef, *_ = np.linalg.lstsq(X, np.log(y), rcond=None)
    res = np.log(y) - X @ coef
    dof = x.size - 2
    if dof > 0:
        s2 = float(res @ res) / dof
        cov = s2 * np.linalg.inv(X.T @ X)
    else:
        cov = np.full((2, 2), np.nan)
    q = _t_quantile(confidence, dof)
    se = np.sqrt(np.diag(cov))
    lnc, e = float(coef[0]), float(coef[1])
    return PowerLawFit(prefactor=math.exp(lnc), exponent=e,
                       prefactor_ci=(math.exp(lnc - q * se[0]), math.exp(lnc + q * se[0])),
                       exponent_ci=(e - q * se[1], e + q * se[1]), cov=cov, x=x, y=y, residuals=res, dof=dof,
                       confidence=confidence)


def fit_common_exponent(x, ys, *, confidence: float = 0.95) -> dict:
    """Fit ``|y_j| = C_j · x**(-e)``: one exponent shared by all rows ``j``, one prefactor each.

    Parameters
    ----------
    x : array_like, shape (K,)
    ys : array_like, shape (J, K)

    Returns
    -------
    dict
        ``exponent``, ``exponent_ci``, ``prefactors`` (J,), ``prefactor_ci`` (J, 2), ``dof``, ``residuals``
        (J, K; NaN where a point was dropped) and ``cov`` of ``(ln C_1 … ln C_J, e)``.
    """
    x = np.asarray(x, dtype=float)
    ys = np.abs(np.atleast_2d(np.asarray(ys, dtype=float)))
    J = ys.shape[0]
    rows, lhs = [], []
    mask = np.isfinite(ys) & (ys > 0) & (x > 0)
    for j in range(J):
        for k in np.flatnonzero(mask[j]):
            r = np.zeros(J + 1)
            r[j] = 1.0
            r[J] = -math.log(x[k])
            rows.append(r)
            lhs.append(math.log(ys[j, k]))
    X = np.array(rows).reshape(-1, J + 1)
    b = np.array(lhs)
    if X.shape[0] < J + 1 or np.any(mask.sum(axis=1) < 1):
        raise CalibrationError("a common-exponent fit needs at least one point per row and two in all")
    coef, *_ = np.linalg.lstsq(X, b, rcond=None)
    res_flat = b - X @ coef
    dof = X.shape[0] - (J + 1)
    cov = (float(res_flat @ res_flat) / dof) * np.linalg.inv(X.T @ X) if dof > 0 else np.full((J + 1,) * 2, np.nan)
    q = _t_quantile(confidence, dof)
    se = np.sqrt(np.diag(cov))
    residuals = np.full(ys.shape, np.nan)
    residuals[mask] = res_flat
    e = float(coef[J])
    return {"exponent": e, "exponent_ci": [e - q * se[J], e + q * se[J]],
            "prefactors": np.exp(coef[:J]),
            "prefactor_ci": np.column_stack((np.exp(coef[:J] - q * se[:J]), np.exp(coef[:J] + q * se[:J]))),
            "dof": dof, "residuals": residuals, "cov": cov}


def local_slope(x, y) -> tuple[np.ndarray, np.ndarray]:
    """Local log-log slope ``-Δln|y| / Δln x`` between neighbouring points.

    Returns
    -------
    midpoints, slopes : ndarray, shape (K-1,)
        Geometric midpoints ``sqrt(x_k x_{k+1})`` and the slopes there (NaN where a point is missing).
    """
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ly = np.log(np.abs(np.asarray(y, dtype=float)))
        return np.sqrt(x[:-1] * x[1:]), -np.diff(ly) / np.diff(np.log(x))


def _nearest(grid, value) -> int:
    grid = np.asarray(grid, dtype=float)
    return int(np.argmin(np.abs(np.log(grid) - math.log(value))))


def fit_table(vi, depths, mass_ratios, leading_peak, backscatter_ratio, peak_velocity, *, depth_min=40.0,
              depth_max=900.0, fit_mass_ratio=0.5, reference_vi=0.1, confidence=0.95) -> dict:
    """The paper's power laws fitted to a table's arrays (see the module docstring).

    Parameters
    ----------
    vi : ndarray, shape (V,)
    depths : ndarray, shape (D,)
    mass_ratios : ndarray, shape (M,)
    leading_peak : ndarray, shape (V, N)
        Pristine per-grain leading peak v(d).
    backscatter_ratio, peak_velocity : ndarray, shape (V, D, M)

    Returns
    -------
    dict
        JSON-ready: ``alpha``, ``alpha_ci``, ``beta``, ``beta_ci`` (at the grid vᵢ nearest ``reference_vi``),
        ``alpha_plus_beta``, ``alpha_plus_beta_ci`` (one exponent shared by all vᵢ, as in the paper's
        Fig. 5), ``R`` (list of ``{"vi", "R", "ci"}``), ``per_vi`` (each vᵢ's own α, β and α + β with CIs),
        ``local_slope`` (depth midpoints and, per vᵢ, the local α, β and α + β), the full fit records with
        residuals and covariances, and the settings used.
    """
    vi = np.asarray(vi, dtype=float)
    depths = np.asarray(depths, dtype=float)
    sel = (depths >= depth_min) & (depths <= depth_max)
    if sel.sum() < 3:        # too few points in range: fit everything rather than nothing
        sel = np.ones_like(depths, dtype=bool)
    d_fit = depths[sel]
    im = _nearest(mass_ratios, fit_mass_ratio)
    iv = _nearest(vi, reference_vi)
    lp_at = leading_peak[:, depths.astype(int) - 1]        # (V, D) v(d) on the depth grid

    per_vi = []
    for j, v in enumerate(vi):
        rec = {"vi": float(v)}
        for name, y in (("alpha", lp_at[j, sel] / v), ("beta", backscatter_ratio[j, sel, im]),
                        ("alpha_plus_beta", peak_velocity[j, sel, im] / v)):
            try:
                f = fit_power_law(d_fit, y, confidence=confidence)
                rec[name], rec[name + "_ci"] = f.exponent, list(f.exponent_ci)
                rec[name + "_fit"] = f.to_dict()
            except CalibrationError:
                rec[name], rec[name + "_ci"], rec[name + "_fit"] = None, None, None
        per_vi.append(rec)
    ref = per_vi[iv]
    # The paper's Fig. 1b uses every grain; on a uniform grain grid the deep half dominates the fit.
    grains = np.arange(1, leading_peak.shape[1] + 1, dtype=float)
    in_range = (grains >= depth_min) & (grains <= depth_max)
    try:
        every = fit_power_law(grains[in_range], leading_peak[iv, in_range] / vi[iv], confidence=confidence)
        alpha_every = {"alpha": every.exponent, "alpha_ci": list(every.exponent_ci), "A": every.prefactor,
                       "points": int(in_range.sum()),
                       "note": "every grain in the depth range (correlated points: the CI is too narrow)"}
    except CalibrationError:
        alpha_every = None
    common = fit_common_exponent(d_fit, peak_velocity[:, sel, im] / vi[:, None], confidence=confidence)
    R = [{"vi": float(v), "R": float(common["prefactors"][j]), "ci": common["prefactor_ci"][j].tolist()}
         for j, v in enumerate(vi)]
    mids, _ = local_slope(depths, depths)
    local = {"depth": mids.tolist(), "vi": vi.tolist(),
             "alpha": [local_slope(depths, lp_at[j])[1].tolist() for j in range(len(vi))],
             "beta": [local_slope(depths, backscatter_ratio[j, :, im])[1].tolist() for j in range(len(vi))],
             "alpha_plus_beta": [local_slope(depths, peak_velocity[j, :, im])[1].tolist()
                                 for j in range(len(vi))]}
    return {
        "alpha": ref["alpha"], "alpha_ci": ref["alpha_ci"],
        "beta": ref["beta"], "beta_ci": ref["beta_ci"],
        "alpha_plus_beta": common["exponent"], "alpha_plus_beta_ci": common["exponent_ci"],
        "R": R,
        "alpha_every_grain": alpha_every,
        "per_vi": per_vi,
        "local_slope": local,
        "alpha_plus_beta_fit": {"exponent": common["exponent"], "exponent_ci": common["exponent_ci"],
                                "dof": common["dof"], "cov": common["cov"].tolist(),
                                "residuals": np.where(np.isfinite(common["residuals"]), common["residuals"],
                                                      None).tolist()},
        "settings": {"depth_min": float(depth_min), "depth_max": float(depth_max),
                     "depths_used": d_fit.tolist(), "mass_ratio": float(mass_ratios[im]),
                     "reference_vi": float(vi[iv]), "confidence": confidence,
                     "method": "ordinary least squares of ln|y| on ln d, t-distribution intervals"},
    }


# ----------------------------------------------------------------------------------------------------------
# a whole calibration: plan, sweep with checkpoints, assemble the table
# ----------------------------------------------------------------------------------------------------------
def _pristine_key(ivi: int) -> str:
    return f"pristine-{ivi:03d}"


def _point_key(ivi: int, idepth: int, imass: int) -> str:
    return f"point-{ivi:03d}-{idepth:04d}-{imass:03d}"


def parts_directory(out) -> Path:
    """Checkpoint directory of a table being built at ``out``: ``<out>.parts``."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


def calibrate(spec: CalibrationSpec, out, *, resume: bool = False, backend: str = "loky", n_jobs: int = -1,
              scheduler: str | None = None, progress=None, keep_parts: bool = False):
    """Run the sweep of ``spec``, checkpointing every run, and write the table to ``out``.

    Parameters
    ----------
    spec : CalibrationSpec
    out : path
        The table file (``.npz``); checkpoints go to ``<out>.parts/`` and are removed once it is written
        (unless ``keep_parts``).
    resume : bool
        Continue from existing checkpoints of the same spec (finished runs are not repeated; the table is
        identical to that of an uninterrupted run, except ``meta["created"]`` and ``meta["build"]``).
    backend, n_jobs, scheduler
        See :mod:`minefinder.sweep`.
    progress : callable or None
        ``progress(done, total, fresh)`` after every finished run: runs done of ``total`` (checkpointed ones
        included) and ``fresh`` of them computed in this call (None: no reports).

    Returns
    -------
    minefinder.tables.Table
    """
    import time

    from . import sweep
    from ..tables import save_table

    sweep.validate_backend(backend, n_jobs, scheduler)
    out = Path(out)
    if not out.parent.is_dir():
        raise CalibrationError(f"cannot write {str(out)!r}: directory {str(out.parent)!r} does not exist")
    if out.is_dir():
        raise CalibrationError(f"--out {str(out)!r} is a directory")
    t_start = time.perf_counter()
    plan = make_plan(spec)
    fresh = 0
    client_cm = sweep.dask_client(scheduler, n_jobs) if backend == "dask" else contextlib.nullcontext()
    # Connect first: an unreachable scheduler must fail before a checkpoint directory exists.
    with client_cm as client:
        ckpt = sweep.Checkpoint(parts_directory(out), spec.digest(), resume=resume,
                                description=f"minefinder calibrate -> {out.name}")
        sweep.warm_kernels(spec.exponent, spec.method)
        done = ckpt.keys()
        V, D, M = spec.grid_shape
        report = sweep.SweepReport(spec.n_runs, len(done & _all_keys(spec)), progress)
        # phase 1: pristine runs (every impurity run needs its vᵢ's pristine signals)
        pristine: dict[int, dict] = {}
        todo = []
        for i in range(V):
            r = ckpt.load(_pristine_key(i)) if _pristine_key(i) in done else None
            if r is None:
                todo.append(sweep.Task(_pristine_key(i), run_pristine, (spec, plan, i)))
            else:
                pristine[i] = r
        for key, r in sweep.run_tasks(todo, backend=backend, n_jobs=n_jobs, client=client):
            ckpt.save(key, r)
            pristine[int(key.split("-")[1])] = r
            fresh += 1
            report.advance(fresh)
        # phase 2: impurity runs, deepest (longest) first so the last tasks are short ones
        points: dict[tuple, dict] = {}
        todo = []
        for j in reversed(range(D)):
            depth = spec.depths[j]
            m = int(math.floor(plan.run_duration(spec, depth) / spec.sample_interval + 1e-9)) + 1
            probe = spec.probe(depth)
            for i in range(V):
                p = pristine[i]
                probe_v = None if probe is None else p["probes"][plan.probes.index(probe), :m].copy()
                top = p["top"][:m].copy()
                inc = float(p["leading_peak"][depth - 1])
                bottom = float(p["bottom_echo_time"])
                for k in range(M):
                    key = _point_key(i, j, k)
                    r = ckpt.load(key) if key in done else None
                    if r is None:
                        todo.append(sweep.Task(key, run_point, (spec, plan, i, j, k, top, probe_v, inc, bottom)))
                    else:
                        points[(i, j, k)] = r
        for key, r in sweep.run_tasks(todo, backend=backend, n_jobs=n_jobs, client=client):
            ckpt.save(key, r)
            _, i, j, k = key.split("-")
            points[(int(i), int(j), int(k))] = r
            fresh += 1
            report.advance(fresh)
    seconds = time.perf_counter() - t_start
    build = {"seconds": seconds, "backend": backend, "n_jobs": sweep.effective_jobs(n_jobs) if backend != "serial"
             else 1, "runs": spec.n_runs, "runs_this_session": fresh, "resumed": len(done) > 0}
    table = assemble_table(spec, plan, pristine, points, build=build)
    save_table(table, out)
    if not keep_parts:
        ckpt.remove()
    return table


def _all_keys(spec: CalibrationSpec) -> set[str]:
    V, D, M = spec.grid_shape
    return {_pristine_key(i) for i in range(V)} | {_point_key(i, j, k) for i in range(V) for j in range(D)
                                                  for k in range(M)}


def assemble_table(spec: CalibrationSpec, plan: Plan, pristine: dict, points: dict, *, build: dict | None = None):
    """Gather run results into arrays, fit the laws and build the :class:`~minefinder.tables.Table`.

    Parameters
    ----------
    pristine : dict
        ``ivi`` → result of :func:`run_pristine`.
    points : dict
        ``(ivi, idepth, imass)`` → result of :func:`run_point`.
    """
    import datetime

    from .. import __version__
    from ..tables import FORMAT, SCHEMA_VERSION, make_table

    V, D, M = spec.grid_shape
    L = spec.template_samples
    P = min(int(np.asarray(pristine[i]["top"]).size) for i in range(V))
    arrays = {
        "vi": np.array(spec.vi), "depth": np.array(spec.depths, dtype=np.int64),
        "mass_ratio": np.array(spec.mass_ratios),
        "pristine_v": np.stack([np.asarray(pristine[i]["top"])[:P] for i in range(V)]),
        "wall_echo_time": np.array([float(pristine[i]["bottom_echo_time"]) for i in range(V)]),
        "leading_peak": np.stack([pristine[i]["leading_peak"] for i in range(V)]),
        "leading_peak_time": np.stack([pristine[i]["leading_peak_time"] for i in range(V)]),
        "template": np.zeros((V, D, M, L), dtype=np.float32),
        "template_valid": np.zeros((V, D, M), dtype=np.int64),
        "grain_steps": np.zeros((V, D, M), dtype=np.int64),
    }
    from ..tables import FEATURES as TABLE_FEATURES

    for name in TABLE_FEATURES:
        arrays[name] = np.full((V, D, M), np.nan)
    for (i, j, k), r in points.items():
        for name in TABLE_FEATURES:
            arrays[name][i, j, k] = float(r[name])
        arrays["template"][i, j, k] = r["template"]
        arrays["template_valid"][i, j, k] = int(r["template_valid"])
        arrays["grain_steps"][i, j, k] = int(r["grain_steps"])
    try:
        fits = fit_table(arrays["vi"], arrays["depth"], arrays["mass_ratio"], arrays["leading_peak"],
                         arrays["backscatter_ratio"], arrays["peak_velocity"], depth_min=spec.fit_depth_min,
                         depth_max=spec.fit_depth_max, fit_mass_ratio=spec.fit_mass_ratio,
                         reference_vi=spec.reference_vi)
    except CalibrationError as exc:    # e.g. a grid of one depth: keep the table, say why there are no fits
        fits = {"error": str(exc)}
    missing = int(np.isnan(arrays["peak_time"]).sum())
    meta = {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "minefinder_version": __version__,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "base_scene": spec.base_scene.to_toml(),
        "spec": spec.to_toml(),
        "spec_digest": spec.digest(),
        "exponent": spec.exponent,
        "grids": {"vi": list(spec.vi), "depth": list(spec.depths), "mass_ratio": list(spec.mass_ratios),
                  "count": spec.count},
        "solver": {"method": spec.method, "dt": plan.dt},
        "sample_interval": spec.sample_interval,
        "pristine_duration": plan.pristine_duration,
        "template": {"dt": spec.template_dt, "pre": spec.template_pre, "length": L},
        "backscatter_offset": spec.backscatter_offset,
        "missing_echoes": missing,
        "fits": {k: fits.get(k) for k in ("alpha", "alpha_ci", "beta", "beta_ci", "alpha_plus_beta",
                                          "alpha_plus_beta_ci", "R", "settings", "error") if k in fits},
        "definitions": {
            "echo": "top-grain velocity minus the pristine run's (same dt), positive upward",
            "onset_time": "first sample with |echo| > 0.1 max|echo| in [0, min(run end, wall echo - "
                          f"{BOTTOM_GUARD})] (minefinder.echo.echo_features)",
            "peak_time/peak_velocity": "first local extremum after the onset, parabolic sub-sample (v_r, signed)",
            "backscatter_ratio": f"first extremum of (impurity - pristine) velocity of grain depth - "
                                 f"{spec.backscatter_offset}, divided by the pristine leading peak v(depth)",
            "wall_echo_time": "echo_features onset of the unsubtracted pristine signal after half the linear "
                              "round trip to the bottom",
        },
        "build": build or {},
    }
    return make_table(meta, fits, arrays)
