"""The result of an inversion: :class:`Estimate`, its JSON-ready dict and its human summary."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from ..base.errors import EstimateError
from .codes import (WARNING_CODES, WARNING_SEVERITIES, CodedWarning, WarningKind, coded, highest_severity,
                    warning_code, warning_codes, warning_severity)

# the warnings' codes live in .codes, and are importable from here as before
__all__ = ["ESTIMATE_STAGES", "report_stage", "EchoEstimate", "BottomEstimate", "Estimate", "widened_depths",
           "WARNING_CODES",
           "WARNING_SEVERITIES", "CodedWarning", "WarningKind", "coded", "highest_severity", "warning_code",
           "warning_codes", "warning_severity"]

#: The stages of an estimate, in order, as its ``progress(stage, name)`` callback is told them (``stage``: the
#: index here); a stage that does not run (no medium fit in a given medium, no refinement needed) is skipped.
ESTIMATE_STAGES = ("medium fit", "object search", "refinement")


def report_stage(progress, stage: int) -> None:
    """Tell ``progress`` (a callable or None) that stage ``stage`` of :data:`ESTIMATE_STAGES` begins."""
    if progress is not None:
        progress(stage, ESTIMATE_STAGES[stage])


@dataclass(frozen=True)
class EchoEstimate:
    """One buried object found in a record (table units). Intervals are 90 %.

    Attributes
    ----------
    depth, depth_interval : float, (float, float)
        1-based index of the object's shallowest grain (fractional: between the two integer depths whose
        simulated echoes blend into the record's).
    depth_m : float
        Depth in metres of the table's medium (centre of grain 1 to the centre of grain ``depth``).
    arrival_time : float
        Leading-peak time of the object's echo (model), time units.
    reflector : {"light", "heavy"}
        Mass ratio below / above 1.
    mass_ratio, mass_ratio_interval : float, (float, float)
    snr : float
        The echo's leading-peak velocity over the noise σ (with the model floor).
    detection_statistic : float
        Matched-filter statistic that found it.
    peak_velocity : float
        Signed leading-peak velocity of its echo (velocity units).
    count : int or None
        Grains of the object in the model that explains its echo (the table's count unless the echo called
        for another).
    multiples : tuple of float
        Leading-peak times of the echo's surface multiples (the echo reflected at the top grain and returned
        from the object again) that fall within the record, from the fitted model; they are part of the
        model, never reported as objects.
    stiffness_ratio, stiffness_ratio_interval : float or None, (float, float) or None
        Contacts between the object's grains as a ratio to the host's (those with the host: the harmonic mean
        with 1), and its 90 % interval.
    length_grains, length_grains_interval : int or None, (int, int) or None
        The object's length in grains and its 90 % interval (from the χ² profile over lengths, or the
        record's Jacobian for an object of the table's shape).
    """

    depth: float
    depth_interval: tuple
    depth_m: float
    arrival_time: float
    reflector: str
    mass_ratio: float
    mass_ratio_interval: tuple
    snr: float
    detection_statistic: float = float("nan")
    peak_velocity: float = float("nan")
    count: int | None = None
    multiples: tuple = ()
    stiffness_ratio: float | None = None
    stiffness_ratio_interval: tuple | None = None
    length_grains: int | None = None
    length_grains_interval: tuple | None = None


@dataclass(frozen=True)
class BottomEstimate:
    """The chain's end found from its echo: a rigid wall under grain ``depth`` (90 % interval), with the
    leading-peak times of that echo's surface multiples within the record (``multiples``, from the model)."""

    depth: float
    depth_interval: tuple
    arrival_time: float
    multiples: tuple = ()


@dataclass(frozen=True)
class InterfaceEstimate:
    """A change of the ground below grain ``depth``: the first grain of a layer whose grains are ``mass_ratio``
    times the grains above and whose contacts are ``stiffness_ratio`` times as stiff (90 % intervals). An
    interface is never an object: objects below it are read in the layered medium, their mass ratios to the
    layer's grains."""

    depth: float
    depth_interval: tuple
    mass_ratio: float
    mass_ratio_interval: tuple
    stiffness_ratio: float
    stiffness_ratio_interval: tuple
    kind: str = "interface"


@dataclass(frozen=True)
class Estimate:
    """Result of :func:`~minefinder.inversion.estimate` (or :func:`~minefinder.inversion.estimate_from_features`).

    Depths are 1-based grain indices of the shallowest impurity grain; times and velocities are in the table's
    units. Numbers the data do not support are ``None``: no depth without a detection, no depth from a fit
    that did not converge.

    Attributes
    ----------
    detected : bool
        The matched filter's largest normalised correlation exceeds ``detection_threshold``.
    depth : float or None
        Posterior median of the depth (grains).
    depth_interval : tuple (lo, hi) or None
        5–95 % posterior quantiles of the depth (grains).
    depth_m, depth_m_interval : float, tuple or None
        The same in metres below the top grain's centre (the table's medium).
    arrival_time, arrival_time_sigma : float or None
        Fitted leading-peak time of the echo and its standard error (time units).
    peak_velocity, peak_velocity_sigma : float or None
        Fitted signed leading-peak velocity ``v_r`` and its standard error (velocity units).
    polarity : int or None
        Sign of ``v_r``: -1 (the top grain moved down first) or +1.
    reflector : {"light", "heavy"} or None
        Posterior majority of mass ratio below / above 1.
    mass_ratio, mass_ratio_interval : float, tuple or None
        Posterior median and 5–95 % quantiles of impurity mass / grain mass.
    snr : float
        Echo amplitude over the noise (the detection statistic when nothing was detected).
    noise_sigma : float
        Noise standard deviation used (velocity units).
    detection_statistic, detection_threshold, false_alarm : float
        Largest ``|z|`` of the scan, the level it had to exceed, and that level's false-alarm probability.
    depth_powerlaw : float or None
        The paper's amplitude-only power-law depth, for comparison.
    vi, exponent : float
        Impulse velocity and the table's contact exponent.
    converged : bool
        The echo fit converged (features: some calibrated point reproduces them).
    fit_rchi2, fit_misfit : float or None
        Reduced χ² of the echo fit and its RMS misfit as a fraction of the echo's peak.
    message : str
        Notes: why a number is missing, or what makes it doubtful.
    posterior_depth, posterior_pdf : ndarray, shape (K,), or None
        Depth grid (grains) and the normalised marginal posterior density on it (1/grain).
    echoes : tuple of EchoEstimate
        Every object found, shallowest first (the top-level fields describe the first).
    bottom : BottomEstimate or None
        The chain's bottom, when its echo is in the record.
    warnings : tuple of CodedWarning
        What the reader should know, each with a code and that code's severity (:data:`WARNING_CODES`): none
        of severity ``"warning"`` only when every reported number is vouched for; ``"note"`` ones inform (an
        interval widened for the model's error, a detection floor, a grain count other than the table's). A
        plain string given here becomes a warning of code ``"uncoded"``.
    searched_depths : tuple (lo, hi) or None
        Depths (grains) whose echoes the record could show.
    vi_source : {"given", "fitted", "replaced"}
        Where ``vi`` came from: the caller's value (refined on the head wave where the medium is fitted), the
        head wave's fit with none given, or the head wave's fit replacing a given value it contradicts.
    notes : tuple of str
        Details that do not change any number.
    timing : dict
        Seconds spent and simulations run (not part of :meth:`to_dict`).
    curves : dict
        For figures (not part of :meth:`to_dict`): ``pristine`` (the model's pristine response on the
        record's samples) and ``model`` (a callable simulating the fitted model there, objects and bottom).
    warning_codes : tuple of str
        The codes of the warnings, each once (see :data:`WARNING_CODES`), after any given here (an estimate
        read from an older file keeps its list); code tests these, never the warnings' words.
    medium : dict or None
        The fitted medium's block (``medium="fit"``): stiffness scale, damping, exponent, vi, clutter
        level, fitted window and intervals.
    noise_source : {"given", "measured", "replaced"}
        Where ``noise_sigma`` came from: the caller's σ (consistent with the record's own white noise), the
        record with none given, or the record replacing a given σ it contradicts.
    source : dict or None
        The source fitted to the head wave of a record that starts at rest (a striker): ``kind``,
        ``mass_ratio`` (grain masses) and ``speed`` with 90 % intervals (``mass_ratio_interval``,
        ``speed_interval``) and the head-wave fit's ``rchi2``; None for a kick.
    sensor : dict or None
        The sensor a record given without its bench was read through, when one was tried on its head wave:
        ``basis`` ``"fitted"`` (a velocity sensor's Butterworth ``cutoff``, ``delay`` and ``gain`` with 90 %
        intervals, ``gain_interval`` None when ``vi`` carries the gain; :mod:`.sensor_fit`), ``"ideal"`` (tried and
        not needed) or ``"scene"`` (the given bench's); None: the ideal sensor, nothing tried.
    """

    detected: bool
    depth: float | None
    depth_interval: tuple | None
    depth_m: float | None
    depth_m_interval: tuple | None
    arrival_time: float | None
    arrival_time_sigma: float | None
    peak_velocity: float | None
    peak_velocity_sigma: float | None
    polarity: int | None
    reflector: str | None
    mass_ratio: float | None
    mass_ratio_interval: tuple | None
    snr: float
    noise_sigma: float
    detection_statistic: float
    detection_threshold: float
    false_alarm: float
    depth_powerlaw: float | None
    vi: float
    exponent: float
    converged: bool = True
    fit_rchi2: float | None = None
    fit_misfit: float | None = None
    message: str = ""
    posterior_depth: np.ndarray | None = field(default=None, repr=False)
    posterior_pdf: np.ndarray | None = field(default=None, repr=False)
    echoes: tuple = ()
    bottom: BottomEstimate | None = None
    warnings: tuple = ()
    searched_depths: tuple | None = None
    vi_source: str = "given"
    notes: tuple = ()
    timing: dict = field(default_factory=dict, repr=False, compare=False)
    curves: dict = field(default_factory=dict, repr=False, compare=False)
    medium: dict | None = None
    warning_codes: tuple = ()
    noise_source: str = "measured"
    source: dict | None = None
    interfaces: tuple = ()
    sensor: dict | None = None

    def __post_init__(self):
        warnings = tuple(map(coded, self.warnings))
        object.__setattr__(self, "warnings", warnings)
        object.__setattr__(self, "warning_codes", tuple(dict.fromkeys((*self.warning_codes,
                                                                        *warning_codes(warnings)))))

    @property
    def severity(self) -> str | None:
        """The highest severity among the warnings (``"warning"``, ``"note"``), or None without any."""
        return highest_severity(self.warnings)

    def warning_items(self) -> list[dict]:
        """The warnings as the JSON gives them: ``{code, severity, message, echo}``, ``echo`` the 0-based
        index in :attr:`echoes` of the object a warning concerns (within half a grain of its depth), else None."""
        return [dict(code=w.code, severity=w.severity, message=str(w), echo=self._echo_index(w.depth))
                for w in self.warnings]

    def _echo_index(self, depth):
        if depth is None:
            return None
        near = [i for i, e in enumerate(self.echoes) if abs(e.depth - depth) <= 0.5]
        return near[0] if near else None

    def to_dict(self, posterior: bool = False) -> dict:
        """JSON-ready dict of the fields (tuples as lists); the posterior grid only with ``posterior=True``.

        ``warnings`` is a list of ``{code, severity, message, echo}`` (:meth:`warning_items`);
        ``warning_messages`` repeats their words, the form ``warnings`` had before (kept for one release).
        """
        d = asdict(self)
        d.pop("posterior_depth")
        d.pop("posterior_pdf")
        d.pop("timing")
        d.pop("curves")
        for block in ("medium", "source", "sensor"):
            if d[block] is None:
                d.pop(block)
        d["warnings"] = self.warning_items()
        d["warning_messages"] = [str(w) for w in self.warnings]
        if posterior and self.posterior_depth is not None:
            d["posterior"] = {"depth": self.posterior_depth.tolist(), "pdf": self.posterior_pdf.tolist()}
        return _jsonable(d)

    @classmethod
    def from_dict(cls, d: dict) -> "Estimate":
        """The estimate a :meth:`to_dict` dict (or an estimate's JSON) describes, in the units it was written in.

        Reads ``warnings`` both as objects ``{code, severity, message, echo}`` and in the older form, a list of
        strings (each then a warning of code ``"uncoded"``, the file's ``warning_codes`` kept). Keys it does
        not know (``units``, ``refinement``) are ignored; a malformed dict is an :class:`EstimateError`.
        """
        if not isinstance(d, dict):
            raise EstimateError(f"an estimate is a JSON object, not {type(d).__name__}", parameter="estimate")
        try:
            kw = {f.name: _tuples(d[f.name]) for f in fields(cls) if f.name in d and f.name not in _NOT_READ}
            kw["echoes"] = tuple(_echo_from(e) for e in d.get("echoes") or ())
            kw["bottom"] = BottomEstimate(**_tuples(d["bottom"])) if d.get("bottom") else None
            kw["interfaces"] = tuple(InterfaceEstimate(**_tuples(i)) for i in d.get("interfaces") or ())
            kw["medium"], kw["source"], kw["sensor"] = d.get("medium"), d.get("source"), d.get("sensor")
            kw["warnings"] = tuple(_warning_from(w, kw["echoes"]) for w in d.get("warnings") or ())
            if d.get("posterior"):
                kw["posterior_depth"] = np.asarray(d["posterior"]["depth"], float)
                kw["posterior_pdf"] = np.asarray(d["posterior"]["pdf"], float)
            return cls(**kw)
        except EstimateError:
            raise
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise EstimateError(f"not an estimate's JSON: {type(exc).__name__}: {exc}", parameter="estimate") \
                from None

    def searched_text(self) -> str:
        """"searched depths lo–hi grains" (empty when unknown)."""
        if self.searched_depths is None:
            return ""
        lo, hi = self.searched_depths
        return f"searched depths {lo:.0f}–{hi:.0f} grains"

    def summary(self, time_unit: str = "", velocity_unit: str = "") -> str:
        """A short human summary (several lines): the numbers, then the bottom, the warnings and the notes.

        Parameters
        ----------
        time_unit, velocity_unit : str
            Unit names written after times and velocities (e.g. ``"s"``, ``"m/s"``); empty: the program's units,
            unnamed, times with four decimals.
        """
        tail = self._summary_tail(velocity_unit)
        tu, vu = (" " + time_unit if time_unit else ""), (" " + velocity_unit if velocity_unit else "")
        if not self.detected:
            below = "<" if self.detection_statistic < self.detection_threshold else "≥"
            why = "" if below == "<" else " (candidates did not fit as objects)"
            return (f"no echo detected (statistic {self.detection_statistic:.2f} {below} threshold "
                    f"{self.detection_threshold:.2f} at false-alarm probability {self.false_alarm:g}{why}; "
                    f"noise σ = {self.noise_sigma:.3g}{vu}; {self.searched_text()})" + tail)
        if self.depth is None:
            return f"echo detected (SNR {self.snr:.1f}) but no trustworthy depth: {self.message}" + tail
        lo, hi = self.depth_interval
        mlo, mhi = self.mass_ratio_interval
        lines = [
            f"echo detected: SNR {self.snr:.1f}, {self.reflector} reflector "
            f"(polarity {'down' if self.polarity < 0 else 'up'} first)",
            f"depth {self.depth:.2f} grains, 90 % interval [{lo:.2f}, {hi:.2f}]"
            + (f"  ({self.depth_m * 1e3:.2f} mm)" if self.depth_m is not None else ""),
            f"mass ratio {self.mass_ratio:.3g}, 90 % interval [{mlo:.3g}, {mhi:.3g}]",
            f"arrival {self.arrival_time:{'.6g' if time_unit else '.4f'}} ± {self.arrival_time_sigma:.2g}{tu}, "
            f"leading peak {self.peak_velocity:+.4e} ± {self.peak_velocity_sigma:.2g}{vu}",
        ]
        if self.depth_powerlaw is not None:
            lines.append(f"paper's amplitude-only power law would say depth {self.depth_powerlaw:.1f}")
        if self.message:
            lines.append(f"note: {self.message}")
        for e in self.echoes[1:]:
            lines.append(f"also a {e.reflector} object at depth {e.depth:.2f} [{e.depth_interval[0]:.2f}, "
                         f"{e.depth_interval[1]:.2f}], mass ratio {e.mass_ratio:.3g} [{e.mass_ratio_interval[0]:.3g}, "
                         f"{e.mass_ratio_interval[1]:.3g}], SNR {e.snr:.3g}")
        return "\n".join(lines) + tail

    def _summary_tail(self, velocity_unit: str = "") -> str:
        lines = []
        if self.searched_depths is not None:
            vu = " " + velocity_unit if velocity_unit else ""
            lines.append(f"{self.searched_text()}; exponent {self.exponent:g}, vi {self.vi:.6g}{vu} ({self.vi_source})")
        if self.bottom is not None:
            b = self.bottom
            lines.append(f"bottom at grain {b.depth:.2f} [{b.depth_interval[0]:.2f}, {b.depth_interval[1]:.2f}]")
        for i in self.interfaces:
            (lo, hi), (mlo, mhi), (klo, khi) = i.depth_interval, i.mass_ratio_interval, i.stiffness_ratio_interval
            lines.append(f"interface at grain {i.depth:.2f} [{lo:.2f}, {hi:.2f}]: below it grains of mass "
                         f"x{i.mass_ratio:.3g} [{mlo:.3g}, {mhi:.3g}], contacts of stiffness x{i.stiffness_ratio:.3g} "
                         f"[{klo:.3g}, {khi:.3g}]")
        lines += [f"{w.severity} [{w.code}]: {w}" for w in self.warnings]
        lines += [f"note: {n}" for n in self.notes]
        return "".join("\n" + x for x in lines)


#: Fields :meth:`Estimate.from_dict` builds itself, or never reads (not written by :meth:`Estimate.to_dict`).
_NOT_READ = ("echoes", "bottom", "interfaces", "medium", "source", "sensor", "warnings", "posterior_depth",
             "posterior_pdf", "timing", "curves")


def widened_depths(est: Estimate, half_width, metres, shift=None) -> Estimate:
    """``est`` with every depth interval (each echo's and its own) combined in quadrature with ``±half_width(d)``
    about its depth ``d`` and, with ``shift``, united with the same interval moved by ``shift(d)`` (grains);
    ``depth_m_interval`` follows through ``metres`` (grains → metres)."""
    def wide(interval, depth):
        lo, hi = interval
        w, dd = half_width(depth), shift(depth) if shift is not None else 0.0
        lo, hi = depth - math.hypot(depth - lo, w), depth + math.hypot(hi - depth, w)
        return (min(lo, lo + dd), max(hi, hi + dd))

    echoes = tuple(replace(e, depth_interval=wide(e.depth_interval, e.depth)) for e in est.echoes)
    if est.depth is None or est.depth_interval is None:
        return replace(est, echoes=echoes)
    interval = wide(est.depth_interval, est.depth)
    return replace(est, echoes=echoes, depth_interval=interval,
                   depth_m_interval=tuple(metres(x) for x in interval))


def _tuples(x):
    """Lists as tuples (recursively), the form the result objects hold sequences in."""
    if isinstance(x, dict):
        return {k: _tuples(v) for k, v in x.items()}
    if isinstance(x, list):
        return tuple(_tuples(v) for v in x)
    return x


def _echo_from(d: dict) -> EchoEstimate:
    kw = _tuples(d)
    for name in ("detection_statistic", "peak_velocity"):      # non-finite, written as null
        if kw.get(name, 0.0) is None:
            kw[name] = float("nan")
    return EchoEstimate(**kw)


def _warning_from(w, echoes) -> CodedWarning:
    """A warning of an estimate's JSON: an object ``{code, message, echo, ...}``, or a string (the older form)."""
    if isinstance(w, str):
        return CodedWarning(w, "uncoded")
    echo = w.get("echo")
    if echo is not None and not (type(echo) is int and 0 <= echo < len(echoes)):
        raise EstimateError(f"a warning's echo must index the estimate's {len(echoes)} echoes, got {echo!r}",
                            parameter="estimate")
    return CodedWarning(w["message"], w["code"], depth=None if echo is None else echoes[echo].depth)


def _jsonable(x):
    """Tuples as lists, numpy scalars as Python numbers, non-finite floats as None (recursively)."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x
