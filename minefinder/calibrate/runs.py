"""Calibration runs: what one grid point of a sweep computes.

A calibration of one medium (a base scene: grain, contact law, gravity, chain length) and one contact exponent n
runs, for every impulse vᵢ of its grid,

* one **pristine** run (no impurity) from t = 0 to past the bottom (wall) echo: the surface signal used for
  background subtraction, the per-grain first-pass leading peak ``v(d)`` of the down-going pulse, and the
  pristine velocity of every *probe* grain (``depth - backscatter_offset``, see below);
* one **impurity** run per (depth, mass ratio), stopped once its echo (and the template after it) is recorded.

All runs of a table share one integrator and one time step (the stable step of the *lightest* impurity, made a
divisor or multiple of the sample interval): the echo is a difference of two runs, and with a common step the
integrator's error cancels in it to far below either run's own error.

Feature definitions (program units, velocity positive upward; see :mod:`minefinder.echo`)
--------------------------------------------------------------------------------------
echo
    Top-grain velocity of the impurity run minus the pristine run's, searched in ``[0, t_max]`` with
    ``t_max = min(end of the run, bottom-echo onset - BOTTOM_GUARD)`` so the impurity's change of the wall
    echo never enters.
onset_time, peak_time, peak_velocity, max_abs
    :func:`minefinder.echo.echo_features` of that echo (the inversion fits the table's waveforms instead). The onset
    is the first *sample* above the threshold (it is quantised to the sample interval, up to 0.09 grain of
    depth at 0.002); ``peak_time`` is located to sub-sample precision and is the arrival time to interpolate.
template
    The echo sampled every ``template_dt`` from ``onset_time - template_pre``; zero past ``t_max``
    (``template_valid`` counts the valid samples).
backscatter (v_b)
    The paper's β quantity: the leading peak of the wave reflected by the impurity, measured
    ``backscatter_offset`` (default 10) grains above the shallowest impurity grain as the first extremum
    (:func:`~minefinder.echo.echo_features`) of the *difference* between the impurity and pristine velocity
    of that grain. Subtracting the pristine run removes the incident pulse and its oscillating tail exactly,
    which is what the paper approximated by waiting until the reflected peak "separates from the tail of the
    incident signal". ``backscatter_ratio = v_b / v(dᵢ)`` with ``v(dᵢ) > 0`` the pristine leading peak at the
    impurity's depth; it carries the sign of ``v_b`` (negative for a light impurity, like ``peak_velocity``).
    The ratio moves by < 0.5 % between 1 and 10 grains above the impurity at depths >= 100 (≈ 3 % at depth 60);
    it decreases slowly as the reflected wave climbs (≈ 5 % over 100 grains), so the offset is part of the
    definition and is stored in the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..echo.features import echo_features, search_end
from ..base.errors import CalibrationError, SceneError
from ..tables.checks import ECHO_FEATURES, FEATURES
from .spec import CalibrationSpec

#: Impurity runs record this long (time units) after the end of the template, as a margin.
RUN_MARGIN = 0.3
#: Linear round-trip time is multiplied by this to bound the echo's arrival (nonlinear pulses are faster).
ARRIVAL_FACTOR = 1.02

#: The top-grain echo's features (``ECHO_FEATURES``) and the backscatter ratio: the table's ``FEATURES`` without
#: the backscatter's raw velocity and time.
POINT_FEATURES = tuple(k for k in FEATURES if k not in ("backscatter_velocity", "backscatter_time"))


# -- the plan: step, durations, probes (cheap, no simulation) ---------------------------------------------------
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


# -- runs (top-level functions: they are shipped to worker processes) -----------------------------------------
def solver_settings(spec: CalibrationSpec, plan: Plan) -> dict:
    """The ``solver`` section of every run of a calibration: the spec's method at the plan's fixed step."""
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
    scene = spec.base_scene.with_(impulse={"velocity": vi}, solver=solver_settings(spec, plan),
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

    The same :func:`~minefinder.echo.echo_features` onset as the impurity echoes, on the *unsubtracted*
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
        The :data:`~minefinder.tables.checks.FEATURES` (float, NaN if no echo),
        ``template`` (L,) float32, ``template_valid`` (int) and ``grain_steps`` (int).
    """
    from ..forward import simulate

    vi, depth, ratio = spec.vi[ivi], spec.depths[idepth], spec.mass_ratios[imass]
    probe = spec.probe(depth)
    grains = (1,) if probe is None else (1, probe)
    duration = plan.run_duration(spec, depth)
    scene = spec.base_scene.with_(
        impulse={"velocity": vi}, solver=solver_settings(spec, plan),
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
    out = {k: float("nan") for k in ECHO_FEATURES}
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
