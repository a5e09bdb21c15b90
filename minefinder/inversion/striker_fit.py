"""A striker's mass and speed fitted to the head wave of a record that starts at rest, then the objects read
with that source (:func:`estimate_with_striker`).

A bench that taps the chain with a ball or a rod leaves grain 1 at rest at t = 0: its record rises from zero,
and its head wave depends on the striker's mass (a heavy striker keeps pushing and sends a train of solitary
waves) as well as on its speed. Both are fitted by Levenberg–Marquardt with the simulator in the loop on the
record's first :data:`~.headwave.HEAD_END` time unit (a :data:`~.headwave.HEAD_GRAINS`-grain chain, as the
kick's ``vᵢ`` is fitted), from the best of a grid of masses :data:`MASS_GRID`; the 90 % intervals come from the
Jacobian, scaled by the misfit. The estimate is then :func:`~.known_medium.estimate_known` in the table's
medium with that striker (its speed refitted with the mass fixed, as ``vᵢ`` is for a kick).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..base.errors import MinefinderError
from ..base.stats import Z90
from ..echo.noise import robust_sigma
from ..scene.probe import Impulse
from .codes import CodedWarning
from .headwave import HEAD_END, HEAD_GRAINS
from .known_medium import estimate_known, load_estimate_table
from .noise_prior import model_residual, with_noise_choice, with_noise_prior
from .scan import FLOOR_HEAD
from .simmodel import RecordModel
from .source import LateStartError, first_motion, first_speed

#: Striker masses (grain masses) from which the fit starts: the best one's head wave seeds it.
MASS_GRID = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
#: Head-wave reduced χ² (noise plus the head-wave model floor) beyond which no striker explains the record.
EXPLAINED_RCHI2 = 100.0
#: A mass interval wider than this factor (hi / lo) leaves the source unresolved (a warning).
RESOLVED_MASS_FACTOR = 2.0
#: Largest steps of one iteration: in ln mass and in speed relative to the speed.
MAX_LN_STEP, MAX_SPEED_STEP = 0.7, 0.3


@dataclass(frozen=True)
class StrikerFit:
    """The striker the head wave shows (program units of the table's medium).

    Attributes
    ----------
    mass_ratio, mass_ratio_interval : float, (float, float)
        Its mass in grain masses, with a 90 % interval.
    speed, speed_interval : float, (float, float)
        Its downward speed at impact (velocity units), with a 90 % interval.
    rchi2 : float
        Reduced χ² of the head-wave fit (noise plus the head-wave model floor).
    scene : minefinder.scene.Scene
        The medium with that striker.
    """

    mass_ratio: float
    mass_ratio_interval: tuple
    speed: float
    speed_interval: tuple
    rchi2: float
    scene: object

    @property
    def resolved(self) -> bool:
        """Whether the head wave constrains the mass to within :data:`RESOLVED_MASS_FACTOR`."""
        lo, hi = self.mass_ratio_interval
        return hi <= RESOLVED_MASS_FACTOR * lo

    def to_dict(self) -> dict:
        """The estimate's ``source`` block: ``{kind, mass_ratio, mass_ratio_interval, speed, speed_interval,
        rchi2}``."""
        return dict(kind="striker", mass_ratio=float(self.mass_ratio),
                    mass_ratio_interval=[float(x) for x in self.mass_ratio_interval], speed=float(self.speed),
                    speed_interval=[float(x) for x in self.speed_interval], rchi2=float(self.rchi2))


def _with_striker(scene, mass_ratio, speed):
    return replace(scene, impulse=Impulse(striker_mass=mass_ratio * scene.chain.mass, striker_speed=speed))


def fit_striker(base_scene, t, v, sigma: float, iterations: int = 12) -> StrikerFit:
    """Fit a striker's mass and speed to the head wave of the record ``(t, v)`` in the medium ``base_scene``.

    Parameters
    ----------
    base_scene : Scene
        The medium (program units).
    t, v : ndarray, shape (M,)
        The record from t = 0.
    sigma : float
        Noise σ of ``v`` (>= 0).

    Returns
    -------
    StrikerFit
    """
    sel = t <= HEAD_END + 1e-9
    tt, vv = t[sel], v[sel]
    # One solver step for every trial (the model smooth in the parameters): the automatic step of the stiffest
    # striker contact the fit may meet, the lightest striker at twice the record's largest head-wave speed.
    fastest = 2.0 * max(float(np.max(np.abs(vv))), 1e-12)
    dt = RecordModel(_with_striker(base_scene, 0.5 * MASS_GRID[0], fastest), fastest, tt).dt

    def model(p):
        mass, speed = math.exp(p[0]), p[1]
        try:
            return RecordModel(_with_striker(base_scene, mass, speed), speed, tt, dt=dt).signal([], HEAD_GRAINS)
        except MinefinderError:          # beyond the step's stability (a trial far off): no fit there
            return None

    def chi2(p):
        y = model(p)
        var = sigma**2 + (FLOOR_HEAD * p[1]) ** 2
        return float(np.sum((vv - y) ** 2) / var) if y is not None else math.inf

    starts = []
    for mass in MASS_GRID:
        s0 = 0.5 * fastest
        y0 = model((math.log(mass), s0))
        if y0 is not None:
            starts.append((math.log(mass), first_speed(tt, vv, y0, s0)))
    if not starts:
        return StrikerFit(math.nan, (0.0, math.inf), math.nan, (0.0, math.inf), math.inf, base_scene)
    p = np.array(min(starts, key=chi2), float)
    c, lam = chi2(p), 1e-3
    J = var = None
    for _ in range(iterations):
        y = model(p)
        var = sigma**2 + (FLOOR_HEAD * p[1]) ** 2
        h = np.array([1e-3, 1e-4 * p[1]])
        shifted = [model(p + np.eye(2)[k] * h[k]) for k in range(2)]
        if y is None or any(x is None for x in shifted):
            break
        J = np.column_stack([(shifted[k] - y) / h[k] for k in range(2)])
        A, g = J.T @ J / var, J.T @ (vv - y) / var
        while True:
            step = np.linalg.solve(A + lam * np.diag(np.diag(A)), g)
            step = np.clip(step, [-MAX_LN_STEP, -MAX_SPEED_STEP * p[1]], [MAX_LN_STEP, MAX_SPEED_STEP * p[1]])
            trial = p + step
            c_trial = chi2(trial) if trial[1] > 0 else math.inf
            if c_trial <= c or lam > 1e6:
                break
            lam *= 10.0
        if c_trial > c:
            break
        done = abs(step[0]) < 1e-5 and abs(step[1]) < 1e-6 * p[1]
        p, c, lam = trial, c_trial, max(lam / 10.0, 1e-6)
        if done:
            break
    nu = max(tt.size - 2, 1)
    rchi2 = c / nu
    try:
        cov = np.linalg.inv(J.T @ J / var) * max(1.0, rchi2)
    except (np.linalg.LinAlgError, AttributeError):          # (no Jacobian: the first trial was unstable)
        cov = np.full((2, 2), np.inf)
    s_ln, s_v = (math.sqrt(x) if x >= 0 else math.inf for x in np.diag(cov))
    mass, speed = math.exp(float(p[0])), float(p[1])
    spread = math.exp(min(Z90 * s_ln, 50.0))           # (an unconstrained mass: a factor beyond any striker)
    return StrikerFit(mass_ratio=mass, mass_ratio_interval=(mass / spread, mass * spread),
                      speed=speed, speed_interval=(speed - Z90 * s_v, speed + Z90 * s_v), rchi2=float(rchi2),
                      scene=_with_striker(base_scene, mass, speed))


def estimate_with_striker(sig, vi, *, table=None, exponent=None, noise=None, false_alarm, echo_test=None):
    """:func:`~.estimate.estimate` of a record that starts at rest, read as a striker's: the striker fitted to
    the head wave in the table's medium (each shipped medium when neither ``table`` nor ``exponent`` is given,
    the best fitting one kept), then the objects read with it. The result's ``source`` block gives the striker.

    Raises
    ------
    LateStartError
        When no striker explains the head wave either (reduced χ² beyond :data:`EXPLAINED_RCHI2`: an
        instrument's delay or response, which only the bench's scene can describe).
    """
    t, v = sig.t - sig.t[0], sig.v
    sigma = float(noise) if noise is not None else robust_sigma(v[t <= HEAD_END])
    if table is not None or exponent is not None:
        tables = [load_estimate_table(table, exponent)]
    else:
        from .multiecho import shipped_tables

        tables = list(shipped_tables().values())
    fits = [(fit_striker(tb.base_scene, t, v, sigma), tb) for tb in tables]
    fit, tab = min(fits, key=lambda f: f[0].rchi2)
    if fit.rchi2 > EXPLAINED_RCHI2:
        t_first = first_motion(t, v, sigma)[1]
        raise LateStartError(f"the record starts at rest and its first motion is at t = {t_first:.3g}, not at "
                             f"t = 0, and no striker explains its head wave (reduced chi2 {fit.rchi2:.3g} at best): "
                             "an instrument's delay or response? Give the trigger time of the impulse, or the bench "
                             "(a scene whose sensor has its response, delay, gain and quantity)", first_motion=t_first)
    est, choice = with_noise_prior(
        lambda s: estimate_known(sig, vi, table=tab, noise=s, false_alarm=false_alarm, medium=fit.scene,
                                 echo_test=echo_test), noise, lambda e: model_residual(e, sig.v))
    est = with_noise_choice(est, choice)
    shift = float(est.vi) - fit.speed         # the speed refitted with the mass fixed: the interval moves with it
    source = dict(fit.to_dict(), speed=float(est.vi), speed_interval=[x + shift for x in fit.speed_interval])
    lo, hi = fit.mass_ratio_interval
    notes = est.notes + (f"the record starts at rest: read as a striker's, of mass {fit.mass_ratio:.3g} grain masses "
                         f"[{lo:.3g}, {hi:.3g}] and speed {est.vi:.4g} fitted to the head wave (in the table's "
                         "medium)",)
    warnings = est.warnings
    if not fit.resolved:
        warnings += (CodedWarning(f"the head wave does not resolve the striker's mass ({lo:.3g} to {hi:.3g} grain "
                                  "masses): the objects' depths and masses assume the fitted one",
                                  "source_unresolved"),)
    return replace(est, source=source, notes=notes, warnings=warnings)
