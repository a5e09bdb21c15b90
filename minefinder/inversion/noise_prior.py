"""The record's white-noise σ: measured from the record, a given value only a prior the record can contradict.

The white noise is measured from the residual of the estimate made with the given σ, the record minus its
whole model (objects and bottom included): :func:`minefinder.echo.noise.block_noise`, the block median of
robust σs of first differences, so the stretches where an unexplained echo remains do not inflate it. (The
record's own differences measure it too where the signal is smooth between samples, :func:`record_noise`;
at a coarse sampling the medium's ringing changes from sample to sample and only the residual does.) Its
uncertainty follows from the sample count: that estimate scatters as a variance estimate with
:data:`DOF_PER_SAMPLE`·``M`` degrees of freedom (measured on white noise of 100–15 000 samples: 0.32–0.19 per
sample), so its χ² interval at the two-sided probability :data:`CONTRADICT_PROBABILITY` is where a true σ can
lie. A given σ outside that interval, widened by the measurement's own tolerance :data:`MEASUREMENT_TOLERANCE`,
is contradicted: the estimate is made again with the σ its own residual gives, with a warning. A consistent
given σ is used as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..echo.noise import block_noise
from .result import CodedWarning

#: Degrees of freedom of the measured σ² per sample (the lowest measured, at 15 000 samples).
DOF_PER_SAMPLE = 0.19
#: Two-sided probability that a true σ lies outside the measured interval (about 4 standard errors).
CONTRADICT_PROBABILITY = 1e-4
#: Relative tolerance of the measurement itself beyond its sampling error: the echoes' and the medium's own
#: sample-to-sample changes and a noise that is not quite Gaussian shift the robust σ by a few per cent.
MEASUREMENT_TOLERANCE = 0.1
#: The head wave's end (time units): its steep first time unit is signal, not noise.
HEAD_WAVE_END = 1.0
#: Fewest samples from which a σ is measured (fewer: a given σ is used unchecked).
MIN_NOISE_SAMPLES = 32


@dataclass(frozen=True)
class MeasuredNoise:
    """White-noise σ measured from a record (velocity units) and its degrees of freedom."""

    sigma: float
    dof: float

    def interval(self, probability: float = CONTRADICT_PROBABILITY) -> tuple:
        """The σ values the measurement allows at two-sided ``probability``, widened by
        :data:`MEASUREMENT_TOLERANCE`: ``(lo, hi)``, velocity units."""
        from scipy.stats import chi2

        lo = self.sigma * math.sqrt(self.dof / chi2.isf(0.5 * probability, self.dof))
        hi = self.sigma * math.sqrt(self.dof / chi2.ppf(0.5 * probability, self.dof))
        return lo * (1.0 - MEASUREMENT_TOLERANCE), hi * (1.0 + MEASUREMENT_TOLERANCE)


def measure_noise(residual) -> MeasuredNoise | None:
    """The white-noise σ of a residual (shape (M,), velocity units), or None from fewer than
    :data:`MIN_NOISE_SAMPLES` samples."""
    r = np.asarray(residual, float)
    if r.size < MIN_NOISE_SAMPLES or not np.all(np.isfinite(r)):
        return None
    return MeasuredNoise(block_noise(r), DOF_PER_SAMPLE * r.size)


def record_noise(t, v) -> MeasuredNoise | None:
    """The white-noise σ of a record without a model: :func:`measure_noise` of its samples after the head wave
    (its steep first time unit is signal). An upper bound where the signal changes from sample to sample.

    Parameters
    ----------
    t, v : ndarray, shape (M,)
        Sample times from the impulse (time units) and velocities (velocity units).
    """
    return measure_noise(np.asarray(v, float)[np.asarray(t, float) > HEAD_WAVE_END])


def model_residual(est, v, scale: float = 1.0):
    """The record ``v`` (shape (M,)) minus the model of everything ``est`` found (its ``curves["model"]``,
    divided by ``scale``: the time factor of a fitted medium's mapped record), or None without a model."""
    model = est.curves.get("model") if est.curves else None
    if model is None:
        return None
    m = np.asarray(model(), float) / scale
    v = np.asarray(v, float)
    return v[: m.size] - m[: v.size] if m.size != v.size else v - m


@dataclass(frozen=True)
class NoiseChoice:
    """The σ an estimate uses and where it came from.

    Attributes
    ----------
    sigma : float or None
        σ to use (velocity units); None (none given, or a given one replaced): the estimate measures it from
        its own residual.
    source : {"given", "measured", "replaced"}
        The caller's σ, consistent with the record; none given; or a given one the record contradicts.
    measured : MeasuredNoise or None
    warning : CodedWarning or None
        Why a given σ was replaced.
    """

    sigma: float | None
    source: str
    measured: MeasuredNoise | None = None
    warning: CodedWarning | None = None


def judge_noise(given: float | None, measured: MeasuredNoise | None) -> NoiseChoice:
    """A given σ (velocity units, or None) against the σ the record shows (see the module)."""
    if given is None:
        return NoiseChoice(None, "measured", measured)
    if measured is None:
        return NoiseChoice(float(given), "given", None)
    lo, hi = measured.interval()
    if lo <= given <= hi:
        return NoiseChoice(float(given), "given", measured)
    warning = CodedWarning(f"the given noise σ = {given:.3g} is contradicted by the record's own white noise "
                           f"σ = {measured.sigma:.3g} (its samples allow {lo:.3g}–{hi:.3g}): the σ measured from the "
                           "record's residual was used", "noise_contradicted")
    return NoiseChoice(None, "replaced", measured, warning)


def with_noise_prior(run, given: float | None, residual):
    """Run an estimate with a given σ as a prior: ``(result, NoiseChoice)``.

    Parameters
    ----------
    run : callable
        ``run(sigma)`` → the estimate's result made with noise ``sigma`` (velocity units, or None: measured).
    given : float or None
        The caller's σ.
    residual : callable
        ``residual(result)`` → the record minus the result's model (shape (M,)), or None.
    """
    result = run(given)
    if given is None:
        return result, NoiseChoice(None, "measured")
    r = residual(result)
    choice = judge_noise(given, measure_noise(r) if r is not None else None)
    if choice.source == "replaced":
        result = run(None)
    return result, choice


def with_noise_choice(est, choice: NoiseChoice):
    """``est`` (an :class:`~.result.Estimate`) stating ``choice``'s source, with its warning when it has one."""
    from dataclasses import replace

    from .result import warning_codes

    if choice.warning is None:
        return replace(est, noise_source=choice.source)
    warnings = (choice.warning,) + tuple(est.warnings)
    return replace(est, noise_source=choice.source, warnings=warnings, warning_codes=warning_codes(warnings))


#: One-sided probability that white noise alone leaves a head-wave residual beyond the level
#: :func:`residual_beyond_noise` subtracts.
NOISE_EXCESS_PROBABILITY = 1e-3


def residual_beyond_noise(rms: float, white: float, samples: int, parameters: int) -> float:
    """The RMS of a fit's residual beyond what white noise explains (velocity units; 0 when within it).

    Under white noise of σ ``white`` a least-squares residual over ``samples`` samples with ``parameters``
    fitted has ``samples·rms²/σ² ~ χ²(samples − parameters)``; what exceeds its upper
    :data:`NOISE_EXCESS_PROBABILITY` quantile is the model's misfit: ``√max(0, rms² − σ²·χ²_q/samples)``.
    """
    if not white > 0:
        return float(rms)
    from scipy.stats import chi2

    dof = max(int(samples) - int(parameters), 1)
    allowed = white**2 * float(chi2.isf(NOISE_EXCESS_PROBABILITY, dof)) / max(int(samples), 1)
    return math.sqrt(max(rms**2 - allowed, 0.0))
