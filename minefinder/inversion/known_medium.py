"""The estimate in a known medium (the table's, or a given scene's): checks, then :func:`.multiecho.invert`.

:func:`estimate_known` is what :func:`.estimate.estimate` runs for ``medium="table"`` or a Scene, and what the
fitted-medium path (:mod:`.medium_estimate`) runs once it has mapped the record into its fitted medium.
"""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import EstimateError
from ..base.validate import number, positive, probability
from ..io.signal import as_signal
from ..tables.model import table_model
from .result import BottomEstimate, EchoEstimate, Estimate, InterfaceEstimate, warning_code

#: Fewest samples of a record that can be searched.
MIN_SAMPLES = 8

#: Fields of an :class:`Estimate` that stay None when the data support no reflector.
_NOTHING = dict(depth=None, depth_interval=None, depth_m=None, depth_m_interval=None, arrival_time=None,
                arrival_time_sigma=None, peak_velocity=None, peak_velocity_sigma=None, polarity=None,
                reflector=None, mass_ratio=None, mass_ratio_interval=None, depth_powerlaw=None)


def load_estimate_table(table, exponent):
    """The table an estimate uses: ``table`` as it is when given, else the shipped one for ``exponent``."""
    from ..tables.format import resolve_table

    return resolve_table(table, exponent if table is None else None)    # a given table is used as it is


def estimate_known(signal, vi, *, table=None, exponent=None, noise=None, false_alarm, medium=None,
                   echo_test=None) -> Estimate:
    """:func:`.estimate.estimate` in the table's medium (``medium`` None) or a given Scene's (see there)."""
    from .multiecho import invert

    sig = as_signal(signal)
    t, v = sig.t, sig.v
    if t.size < MIN_SAMPLES:
        raise EstimateError(f"the signal needs at least {MIN_SAMPLES} samples, has {t.size}", parameter="signal")
    if noise is not None:
        noise = number(noise, "noise", error=EstimateError, minimum=0.0, parameter="noise")
    false_alarm = probability(false_alarm, "false_alarm", error=EstimateError, parameter="false_alarm")
    tab = None
    if table is not None:
        tab = load_estimate_table(table, None)
    if vi is not None:
        vi = positive(vi, "vi", error=EstimateError, parameter="vi")
        if tab is not None:
            table_model(tab).check_vi(vi)
    if exponent is not None and tab is None:
        exponent = number(exponent, "exponent", error=EstimateError, parameter="exponent")
        from ..tables.format import available_default_tables

        if exponent not in available_default_tables():           # (loading one to check would cost ~50 ms)
            load_estimate_table(None, exponent)                                # raises the TableError listing what ships
    res = invert(t, v, vi, table=tab, exponent=exponent, noise=noise, false_alarm=false_alarm, medium=medium,
                 echo_test=echo_test)
    return _to_estimate(res)


def _to_estimate(res) -> Estimate:
    """The :class:`Estimate` of :func:`~.multiecho.invert`'s result."""
    model, vi = res["model"], res["vi"]
    echoes = tuple(EchoEstimate(**{k: e[k] for k in EchoEstimate.__dataclass_fields__}) for e in res["echoes"])
    bottom = BottomEstimate(**res["bottom"]) if res["bottom"] is not None else None
    common = dict(noise_sigma=res["noise_sigma"], detection_statistic=res["detection_statistic"],
                  detection_threshold=res["detection_threshold"], false_alarm=res["false_alarm"], vi=vi,
                  exponent=res["exponent"], echoes=echoes, bottom=bottom, warnings=tuple(res["warnings"]),
                  searched_depths=tuple(res["searched_depths"]), vi_source=res["vi_source"],
                  notes=tuple(res["notes"]), timing=res["timing"], curves=res.get("curves", {}),
                  warning_codes=tuple(res.get("warning_codes", ())),
                  interfaces=tuple(InterfaceEstimate(**i) for i in res.get("interfaces", ())))
    if not echoes:
        return Estimate(detected=False, snr=res["detection_statistic"], **_NOTHING, **common)
    e, raw = echoes[0], res["echoes"][0]
    d, (lo, hi) = e.depth, e.depth_interval
    sd = raw["depth_sigma"]
    per_grain = res.get("round_trip_per_grain")
    if per_grain is not None and d + 1 > model.depth[-1]:      # below the table's depths
        T0, T1 = 0.0, per_grain(d)
    else:
        T0, _ = model.features(vi, np.clip(d, model.depth[0], model.depth[-1]), 1.0)
        T1, _ = model.features(vi, np.clip(d + 1, model.depth[0], model.depth[-1]), 1.0)
    grid = np.linspace(d - 5 * sd, d + 5 * sd, 201)
    pdf = np.exp(-0.5 * ((grid - d) / sd) ** 2) / (sd * math.sqrt(2 * math.pi))
    A = e.peak_velocity
    mismatch = [w for w in res["warnings"] if warning_code(w) == "model_mismatch"]
    message = mismatch[0] if mismatch else ("" if raw["converged"] else "the fit had not fully converged")
    return Estimate(
        detected=True, depth=d, depth_interval=(lo, hi), depth_m=e.depth_m,
        depth_m_interval=(model.depth_in_metres(lo), model.depth_in_metres(hi)), arrival_time=e.arrival_time,
        arrival_time_sigma=abs(float(T1 - T0)) * sd, peak_velocity=A,
        peak_velocity_sigma=math.sqrt(res["noise_sigma"] ** 2 + res["model_floor"] ** 2),
        polarity=-1 if e.reflector == "light" else 1, reflector=e.reflector, mass_ratio=e.mass_ratio,
        mass_ratio_interval=e.mass_ratio_interval, snr=e.snr,
        depth_powerlaw=model.powerlaw_depth(vi, A) if A else None, fit_rchi2=raw["rchi2"], fit_misfit=None,
        converged=raw["converged"], message=message, posterior_depth=grid, posterior_pdf=pdf, **common)


