"""A record in its own units and medium, mapped onto a calibration table's.

A table is calibrated for one medium (its base scene) in that scene's program units. A record may be in SI, or
of another medium with the same contact exponent (e.g. steel beads): the chain's equations are then the
table's after rescaling time and velocity by the ratios of the characteristic scales (an exact similarity), so
the record is mapped onto the table, inverted there, and the results expressed back in the record's units, with
depths in metres of the record's medium.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from ..base.validate import number, positive
from ..base.errors import EstimateError
from ..io.signal import as_signal
from ..scene.schema import UNIT_SYSTEMS as UNITS  # the unit systems a record may be in
from .detection import FALSE_ALARM
from .estimate import estimate, estimate_from_features
from ..tables.model import depth_in_metres
from .known_medium import load_estimate_table
from .result import Estimate, report_stage
from .sensor_fit import SENSORS, reads_at_rest, scene_sensor_block
from .source import check_start, probe_medium

if TYPE_CHECKING:
    from ..scene.schema import Scene

#: Fields of an estimate's dict that are velocities and times.
_VELOCITY_FIELDS = ("peak_velocity", "peak_velocity_sigma", "noise_sigma", "vi")
_TIME_FIELDS = ("arrival_time", "arrival_time_sigma")


@dataclass(frozen=True)
class RecordMapping:
    """How a record's times and velocities map onto a table's (multiply by the factors).

    Attributes
    ----------
    time_factor, velocity_factor : float
        Table time per record time unit and table velocity per record velocity unit.
    medium_scene : minefinder.scene.Scene
        The record's medium: depths in metres are measured in it (the table's base scene when none is given).
    units : {"program", "si"}
        The record's unit system (reported as ``units`` in the result's dict).
    """

    time_factor: float
    velocity_factor: float
    medium_scene: Scene
    units: str = "program"

    @classmethod
    def for_record(cls, units: str, table, medium: Scene | None = None) -> "RecordMapping":
        """The mapping of a record in ``units`` (of the medium ``medium``, if given) onto ``table``.

        Parameters
        ----------
        units : {"program", "si"}
            Units of the record (signal, impulse, features, noise).
        table : minefinder.tables.Table
            The calibration table (program units of its base scene).
        medium : minefinder.scene.Scene, optional
            The record's medium, in ``units``; mapped onto the table's base scene by the exact scaling of the
            chain's dynamics. Without it a program-unit record is taken as the table's own medium and an SI
            record as the table's medium in SI.

        Raises
        ------
        EstimateError
            If ``units`` is unknown or differs from the medium's (``parameter="units"``), or the medium's
            contact exponent differs from the table's (``parameter="scene"``).
        """
        if units not in UNITS:
            raise EstimateError(f"units must be one of {', '.join(map(repr, UNITS))}, got {units!r}",
                                parameter="units")
        if medium is not None:
            if medium.units != units:
                raise EstimateError(f"units {units!r} do not match the scene's units {medium.units!r}",
                                    parameter="units")
            base = table.base_scene
            if medium.chain.exponent != base.chain.exponent:
                raise EstimateError(f"the scene's exponent {medium.chain.exponent:g} differs from the table's "
                                    f"{base.chain.exponent:g}", parameter="scene")
            src, dst = medium.scales(), base.scales()
            return cls(dst.time / src.time, dst.velocity / src.velocity, medium, units)
        if units == "si":
            # An SI record says nothing about its grains: mapping it onto the table's medium would silently
            # assume the table's beads (their size, mass and stiffness set every depth and time).
            raise EstimateError("an SI record needs its medium (a scene in SI units): without it the table's "
                                "medium would be assumed, and its depths and times would mean nothing for "
                                "another medium", parameter="scene")
        return cls(1.0, 1.0, table.base_scene, units)

    def to_table(self, t, v):
        """Times and velocities of the record (scalars or arrays; None passes through) in the table's units."""
        return (None if t is None else t * self.time_factor, None if v is None else v * self.velocity_factor)

    def depth_m(self, depth: float) -> float:
        """Centre of the top grain to the centre of grain ``depth`` at equilibrium, in metres of the medium (below
        its scene's last grain too: :func:`~minefinder.tables.model.depth_in_metres`)."""
        return depth_in_metres(self.medium_scene, depth)

    def from_table(self, estimate_dict: dict) -> dict:
        """A copy of :meth:`Estimate.to_dict` output with times and velocities in the record's units, depths in
        metres of the record's medium, and ``units`` added."""
        d = dict(estimate_dict)
        for k in _VELOCITY_FIELDS:
            if d.get(k) is not None:
                d[k] = d[k] / self.velocity_factor
        for k in _TIME_FIELDS:
            if d.get(k) is not None:
                d[k] = d[k] / self.time_factor
        if d.get("depth") is not None:
            d["depth_m"] = self.depth_m(d["depth"])
            d["depth_m_interval"] = [self.depth_m(x) for x in d["depth_interval"]]
        for e in d.get("echoes") or []:
            e["arrival_time"] = e["arrival_time"] / self.time_factor
            e["multiples"] = [x / self.time_factor for x in e.get("multiples") or []]
            e["peak_velocity"] = e["peak_velocity"] / self.velocity_factor
            e["depth_m"] = self.depth_m(e["depth"])
        if d.get("bottom"):
            d["bottom"] = dict(d["bottom"], arrival_time=d["bottom"]["arrival_time"] / self.time_factor,
                               multiples=[x / self.time_factor for x in d["bottom"].get("multiples") or []])
        if d.get("source"):
            vf = self.velocity_factor
            d["source"] = dict(d["source"], speed=d["source"]["speed"] / vf,
                               speed_interval=[x / vf for x in d["source"]["speed_interval"]])
        d["units"] = self.units
        return d


@dataclass(frozen=True)
class RecordEstimate:
    """An estimate of a record in its own units.

    Attributes
    ----------
    estimate : Estimate
        The estimate in the table's units (for :meth:`Estimate.summary` and plotting).
    record : dict
        The estimate in the record's units (the ``minefinder estimate --json`` object).
    mapping : RecordMapping
        The mapping used.
    table : minefinder.tables.Table
        The table used.
    t, v : ndarray, shape (M,), or None
        The record in the table's units (None when only features were given).
    refinement : minefinder.inversion.refine.Refinement or None
        The full-waveform refinement the depths and masses come from, when a fitted medium left an object's
        echo unexplained and the refinement explained it (:mod:`~minefinder.inversion.refined`).
    """

    estimate: Estimate
    record: dict
    mapping: RecordMapping
    table: object
    t: np.ndarray | None = None
    v: np.ndarray | None = None
    refinement: object = None

    def summary(self) -> str:
        """:meth:`Estimate.summary` in the record's units (those of :attr:`record`: seconds and metres per
        second for an SI record), depths in metres of the record's medium."""
        r = self.record
        fields = _VELOCITY_FIELDS + _TIME_FIELDS + ("depth_m",)
        values = {k: r[k] for k in fields if r.get(k) is not None}
        if r.get("depth_m_interval") is not None:
            values["depth_m_interval"] = tuple(r["depth_m_interval"])
        est = replace(self.estimate, **values)
        return est.summary(*(("s", "m/s") if self.mapping.units == "si" else ()))


def estimate_record(signal, vi: float | None = None, *, table=None, exponent: float | None = None,
                    units: str = "program",
                    medium=None, noise: float | None = None, false_alarm: float = FALSE_ALARM,
                    posterior: bool = False, medium_model: str = "table",
                    refine_unexplained: bool = True, progress=None, source: str = "auto",
                    sensor: str = "auto") -> RecordEstimate:
    """:func:`~minefinder.inversion.estimate` of a record in its own units and medium.

    Parameters
    ----------
    signal : Signal, SimulationResult or (t, v)
        The record in ``units`` (a :class:`~minefinder.io.signal.Signal` declaring SI needs ``units="si"``).
    vi : float, optional
        Impulse velocity in ``units``; default from the record's head wave.
    table : Table, path or None
        Calibration table; ``None`` uses the shipped table for ``exponent``.
    exponent : float, optional
        Contact-law exponent selecting the shipped table; default chosen from the head wave (with a
        ``medium``, the medium's).
    units : {"program", "si"}
        Units of ``signal``, ``vi`` and ``noise``; an SI record needs ``medium``.
    medium : minefinder.scene.Scene, optional
        The record's medium (see :meth:`RecordMapping.for_record`).
    noise : float, optional
        Noise standard deviation of the record in ``units``; estimated when omitted.
    false_alarm : float
        False-alarm probability of a detection over the record.
    posterior : bool
        Include the depth posterior grid in ``record``.
    medium_model : {"table", "fit"}
        ``"table"``: the record's medium is the table's (or ``medium``'s, mapped); ``"fit"``: stiffness, damping
        and vᵢ are fitted to the head wave and the record is estimated in that medium
        (:func:`~minefinder.inversion.estimate_in_medium`; the result gains a ``medium`` block). Fitting
        refines the table's medium, so it cannot be combined with ``medium`` (``parameter="medium"``).
    refine_unexplained : bool
        With ``medium_model="fit"``: when a fitted object leaves a significant residual beside its echo, refine
        objects and medium jointly on the waveform and take the depths and masses from that refinement if it
        explains the record (:func:`~minefinder.inversion.refined.refine_if_unexplained`; seconds).
    source : {"auto", "kick", "striker"}
        The record's source when no ``medium`` describes it (see :func:`~minefinder.inversion.estimate`); a
        record read as a striker's is read in the table's medium, not a fitted one.
    sensor : {"auto", "fit", "ideal", "scene"}
        The record's sensor: ``"scene"``, ``medium``'s (needs it; ``"auto"`` with a ``medium`` is the same); without
        a ``medium``, as :func:`~minefinder.inversion.estimate` takes it (a record read through a fitted sensor is
        read in the table's medium). With a ``medium`` its sensor is the result's ``sensor`` block when not ideal.
    progress : callable, optional
        ``progress(stage, name)``, called as each stage begins with its index in
        :data:`~minefinder.inversion.result.ESTIMATE_STAGES` (increasing; stages that do not run are skipped).

    Returns
    -------
    RecordEstimate
    """
    if medium_model not in ("table", "fit"):
        raise EstimateError(f'medium_model must be "table" or "fit", got {medium_model!r}', parameter="medium")
    if medium_model == "fit" and medium is not None:
        raise EstimateError("a fitted medium cannot be combined with a given scene: the scene already fixes "
                            "the medium (use the table's medium model with it)", parameter="medium")
    if sensor not in (*SENSORS, "scene"):
        raise EstimateError(f"sensor must be one of {', '.join(map(repr, (*SENSORS, 'scene')))}, got {sensor!r}",
                            parameter="sensor")
    if (sensor == "scene") != (medium is not None) and sensor != "auto" and not (
            sensor == "ideal" and medium is not None and medium.sensor.ideal):
        raise EstimateError(f"sensor {sensor!r} " + ("needs the record's scene" if medium is None else
                            "cannot replace a given scene's own sensor"), parameter="sensor")
    if vi is not None:
        vi = positive(vi, "vi", error=EstimateError, parameter="vi")
    if noise is not None:
        noise = number(noise, "noise", error=EstimateError, minimum=0.0, parameter="noise")
    if exponent is None and medium is not None:
        exponent = medium.chain.exponent
    tab = load_estimate_table(table, exponent) if (table is not None or exponent is not None) else None
    mapping = RecordMapping.for_record(units, tab if tab is not None else load_estimate_table(None, 2.5), medium)
    sig = as_signal(signal)
    if sig.units != "program" and sig.units != units:
        raise EstimateError(f"the signal is in {sig.units!r} units, not {units!r}", parameter="units")
    t, v = mapping.to_table(sig.t, sig.v)
    # a record read as a striker's is read in the table's medium (the medium fit models a kick at t = 0)
    striker = medium is None and reads_at_rest(t, v, source, sensor)
    if medium_model == "fit" and not striker:
        from .medium_estimate import record_in_medium

        check_start(t, v, mapping.to_table(None, noise)[1] or 0.0)
        est, mapping, t, v = record_in_medium(t, v, mapping.to_table(None, vi)[1], mapping, table=table,
                                              exponent=exponent, noise=mapping.to_table(None, noise)[1],
                                              false_alarm=false_alarm, progress=progress)
    else:
        report_stage(progress, 1)
        # a scene's striker and instrument, mapped onto the table's medium, are the record model's own
        probed = probe_medium(medium, tab.base_scene) if medium is not None else None
        est = estimate((t, v), mapping.to_table(None, vi)[1], table=table, exponent=exponent,
                       noise=mapping.to_table(None, noise)[1], false_alarm=false_alarm, medium=probed,
                       source=source, sensor="auto" if medium is not None else sensor)
        if probed is not None and not probed.sensor.ideal:
            est = replace(est, sensor=scene_sensor_block(probed.sensor))
    tab = load_estimate_table(table, est.exponent)
    result = RecordEstimate(est, mapping.from_table(est.to_dict(posterior=posterior)), mapping, tab, t, v)
    if medium_model == "fit" and refine_unexplained and not striker:
        from .refined import refine_if_unexplained

        report_stage(progress, 2)
        # a given σ the record contradicted was not used by the estimate: neither by its refinement
        result = refine_if_unexplained(result, noise=noise if est.noise_source == "given" else None)
    return result


def estimate_record_from_features(peak_velocity: float, arrival_time: float, vi: float, *, table=None,
                                  exponent: float = 2.5, units: str = "program", medium=None,
                                  noise: float | None = None, posterior: bool = False) -> RecordEstimate:
    """:func:`~minefinder.inversion.estimate_from_features` of features in a record's own units and medium.

    Parameters
    ----------
    peak_velocity, arrival_time : float
        Signed leading-peak velocity and its time, in ``units``.
    vi : float
        Impulse velocity in ``units``.
    table, exponent, units, medium, posterior
        As for :func:`estimate_record`.
    noise : float, optional
        Standard error of ``peak_velocity`` in ``units`` (default 2 % of it).

    Returns
    -------
    RecordEstimate
        With ``t`` and ``v`` None.
    """
    peak_velocity = number(peak_velocity, "peak_velocity", error=EstimateError, parameter="vr")
    arrival_time = number(arrival_time, "arrival_time", error=EstimateError, parameter="tr")
    vi = positive(vi, "vi", error=EstimateError, parameter="vi")
    if noise is not None:
        noise = positive(noise, "noise", error=EstimateError, parameter="noise")
    tab = load_estimate_table(table, exponent)
    mapping = RecordMapping.for_record(units, tab, medium)
    arrival, velocity = mapping.to_table(arrival_time, peak_velocity)
    est = estimate_from_features(velocity, arrival, mapping.to_table(None, vi)[1], table=tab,
                                 velocity_sigma=mapping.to_table(None, noise)[1])
    return RecordEstimate(est, mapping.from_table(est.to_dict(posterior=posterior)), mapping, tab)
