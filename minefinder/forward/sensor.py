"""The instrument between the chain and the record: quantity, low-pass response, delay and gain.

:func:`apply_sensor` turns the integrator's velocity samples of each sensor grain into what the scene's sensor
(:class:`minefinder.scene.probe.Sensor`) reports, in this order, each step linear and causal:

1. **quantity** — velocity as it is; acceleration as the derivative of the velocity samples (second-order
   central differences, one-sided second-order at the ends: :func:`numpy.gradient`); displacement as their
   running integral from 0 at t = 0 (cumulative Simpson rule, :func:`scipy.integrate.cumulative_simpson`).
   Both are of the record's samples, so they are what a user differentiating or integrating the ideal record
   would get, to second order (acceleration) or third (displacement) in the sample interval.
2. **response** — an analog Butterworth low-pass (:func:`scipy.signal.butter` with ``analog=True``), run
   exactly on the signal that joins the samples by straight lines (the first-order hold of
   :func:`scipy.signal.lsim` with ``interp=True``), from rest at t = 0. A digital design (bilinear
   transform, ``sosfilt``) would warp the response towards the Nyquist frequency; the first-order hold keeps
   the analog phase and the analog amplitude times ``sinc²(f·Δt)`` (within 1 % up to ω·Δt ≈ 0.35). The
   filter is designed with its cutoff at 1 rad per unit of scaled time and run on times scaled by
   ``2π·cutoff``, so its numbers stay of order 1 at any order.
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

    ``cutoff`` is the -3 dB frequency in cycles per time unit. The filter runs exactly on the straight lines
    joining the samples, as :func:`scipy.signal.lsim` with ``interp=True`` does (see the module docstring), but
    in the filter's modal form: ``H(s) = Σ r_j / (s - p_j)`` over its distinct poles ``p_j`` (cutoff 1 rad per
    unit of scaled time), each mode a first-order recursion over the samples (:func:`scipy.signal.lfilter`),
    so the cost is a few passes in compiled code whatever the record's length.
    """
    from scipy import signal

    m = x.shape[0]
    _, poles, gain = signal.butter(order, 1.0, analog=True, output="zpk")
    h = ds * 2.0 * math.pi * cutoff                   # the sample interval in scaled time
    out = np.zeros(x.shape, dtype=complex)
    powers = np.arange(m)
    for j, p in enumerate(poles):
        residue = gain / np.prod([p - q for i, q in enumerate(poles) if i != j])
        lam = np.exp(p * h)
        e = np.expm1(p * h)
        i0 = e / p                                    # ∫ e^{p(h-τ)} dτ over the interval
        i1 = (e - p * h) / (p * p * h)                # ∫ e^{p(h-τ)} τ/h dτ
        # q_k = λ q_{k-1} + (i0 - i1) x_{k-1} + i1 x_k; the recursion from x_{-1} = 0 starts at q_0 = i1 x_0,
        # the filter at rest at t = 0 at q_0 = 0: take that start's free decay away.
        q = signal.lfilter([i1, i0 - i1], [1.0, -lam], x.astype(complex), axis=0)
        q -= np.outer(lam**powers, i1 * x[0])
        out += residue * q
    return out.real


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
