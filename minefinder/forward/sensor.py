"""The instrument between the chain and the record: quantity, low-pass response, delay and gain.

:func:`apply_sensor` turns the integrator's velocity samples of each sensor grain into what the scene's sensor
(:class:`minefinder.scene.probe.Sensor`) reports, in this order, each step linear and causal:

1. **quantity** — velocity as it is; acceleration as the derivative of the velocity samples (second-order
   central differences, one-sided second-order at the ends: :func:`numpy.gradient`); displacement as their
   running integral from 0 at t = 0 (cumulative Simpson rule, :func:`scipy.integrate.cumulative_simpson`).
   Both are of the record's samples, so they are what a user differentiating or integrating the ideal record
   would get, to second order (acceleration) or third (displacement) in the sample interval.
2. **response** — an analog Butterworth low-pass (:func:`scipy.signal.butter` with ``analog=True``), run
   exactly on the signal that interpolates the samples linearly (:func:`scipy.signal.lsim`, first-order
   hold, from rest at t = 0). A digital design (bilinear transform, ``sosfilt``) would warp the response
   towards the Nyquist frequency and put its phase off the instrument's; the first-order hold keeps the
   analog amplitude and phase to O((ω·Δt)²). The filter is designed with its cutoff at 1 rad per unit of
   scaled time and run on times scaled by ``2π·cutoff``, so its coefficients stay of order 1 at any order.
3. **delay** — the output at t is the input at t - delay, zero before (the instrument at rest): a whole
   number of samples is an exact shift, a fraction is interpolated by a cubic spline of the samples.
4. **gain** — a factor.

An ideal sensor (every instrument field at its default) returns the samples it was given, the same array.
"""

from __future__ import annotations

import math

import numpy as np

#: A delay within this fraction of a sample of a whole number of samples is shifted exactly.
WHOLE_SAMPLE_TOLERANCE = 1e-9


def apply_sensor(traces: np.ndarray, sensor) -> np.ndarray:
    """What ``sensor`` reports of grains whose velocities are ``traces``.

    Parameters
    ----------
    traces : ndarray, shape (M, S)
        Velocities (positive upward) at ``t = j·sensor.sample_interval``, ``j = 0 .. M-1``, one column per grain.
    sensor : minefinder.scene.probe.Sensor
        The instrument (``quantity``, ``response``, ``delay``, ``gain``) and the sample interval.

    Returns
    -------
    ndarray, shape (M, S)
        The reported quantity in its units (velocity, acceleration or displacement times ``gain``); ``traces``
        itself for an ideal sensor.
    """
    if sensor.ideal:
        return traces
    ds = float(sensor.sample_interval)
    out = np.array(traces, dtype=float)
    if sensor.quantity == "acceleration":
        out = np.gradient(out, ds, axis=0, edge_order=2) if out.shape[0] > 2 else np.zeros_like(out)
    elif sensor.quantity == "displacement":
        from scipy.integrate import cumulative_simpson

        out = cumulative_simpson(out, dx=ds, axis=0, initial=0.0) if out.shape[0] > 2 else \
            np.concatenate((np.zeros((1, out.shape[1])), 0.5 * ds * (out[:-1] + out[1:])))
    if sensor.response is not None:
        out = butterworth(out, ds, sensor.response.order, sensor.response.cutoff)
    if sensor.delay > 0:
        out = delayed(out, ds, sensor.delay)
    if sensor.gain != 1:
        out = out * sensor.gain
    return out


def butterworth(x: np.ndarray, ds: float, order: int, cutoff: float) -> np.ndarray:
    """An analog Butterworth low-pass of ``x`` (shape (M, S), sampled every ``ds``), from rest at t = 0.

    ``cutoff`` is the -3 dB frequency in cycles per time unit. See the module docstring for the discretisation.
    """
    from scipy import signal

    system = signal.ZerosPolesGain(*signal.butter(order, 1.0, analog=True, output="zpk"))
    m = x.shape[0]
    if m < 2:
        return np.zeros_like(x)
    t = np.arange(m) * (ds * 2.0 * math.pi * cutoff)
    out = np.empty_like(x)
    for s in range(x.shape[1]):
        out[:, s] = np.reshape(signal.lsim(system, x[:, s], t, interp=True)[1], m)
    return out


def delayed(x: np.ndarray, ds: float, delay: float) -> np.ndarray:
    """``x`` (shape (M, S), sampled every ``ds``) delayed by ``delay`` (time): zero before it."""
    m = x.shape[0]
    shift = delay / ds
    whole = round(shift)
    out = np.zeros_like(x)
    if abs(shift - whole) <= WHOLE_SAMPLE_TOLERANCE * max(1.0, shift):
        if whole < m:
            out[whole:] = x[: m - whole]
        return out
    first = math.ceil(shift)
    if first >= m:
        return out
    from scipy.interpolate import CubicSpline

    spline = CubicSpline(np.arange(m) * ds, x, axis=0)
    out[first:] = spline((np.arange(first, m) - shift) * ds)
    return out
