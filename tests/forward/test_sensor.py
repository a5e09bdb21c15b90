"""The instrument between chain and record (:mod:`minefinder.forward.sensor`): the Butterworth response against
scipy.signal's analog frequency response, exact delays, derivatives and integrals of known signals, gain, and
an ideal sensor that leaves the integrator's record untouched."""

import numpy as np
import pytest
from scipy import signal

from minefinder.forward import simulate
from minefinder.forward.sensor import apply_sensor
from minefinder.scene import Scene, Sensor

DS = 0.002


def sensor(**kw):
    return Sensor(sample_interval=DS, duration=10.0, **kw)


def steady_sine_fit(t, y, f):
    """Amplitude and phase (rad) of the least-squares sine of frequency ``f`` through ``y``."""
    w = 2 * np.pi * f
    basis = np.column_stack((np.sin(w * t), np.cos(w * t)))
    (a, b), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return np.hypot(a, b), np.arctan2(b, a)


def sine_response(order, cutoff, f, t):
    sens = sensor(response={"kind": "butterworth", "order": order, "cutoff": cutoff})
    y = apply_sensor(np.sin(2 * np.pi * f * t)[:, None], sens)[:, 0]
    keep = t > t[-1] / 2                    # the transient of the start from rest has died out
    return steady_sine_fit(t[keep], y[keep], f)


@pytest.mark.parametrize("order", [1, 2, 5, 8])
def test_butterworth_matches_the_analog_frequency_response(order):
    """A sine's steady-state amplitude and phase through the sensor match scipy.signal.freqs of the analog
    Butterworth design within 1 % (phase: 1 % of a radian), from a tenth of the cutoff to four times it, where the
    samples resolve the sine (ω·Δt <= 0.25)."""
    cutoff = 5.0
    b, a = signal.butter(order, 2 * np.pi * cutoff, analog=True)
    t = np.arange(0, 8.0, DS)
    for f in (0.5, 2.0, 5.0, 9.0, 20.0):
        amp, phase = sine_response(order, cutoff, f, t)
        h = signal.freqs(b, a, worN=[2 * np.pi * f])[1][0]
        assert amp == pytest.approx(abs(h), rel=0.01), (order, f)
        assert np.angle(np.exp(1j * (phase - np.angle(h)))) == pytest.approx(0.0, abs=0.01), (order, f)


def test_butterworth_discretisation_is_the_first_order_hold():
    """Towards the Nyquist frequency the response is the analog one times the first-order hold's sinc² (the
    samples joined by straight lines), with the analog phase: the filter runs exactly on that interpolant."""
    cutoff = 40.0
    b, a = signal.butter(2, 2 * np.pi * cutoff, analog=True)
    t = np.arange(0, 2.0, DS)
    for f in (40.0, 80.0, 120.0):
        amp, phase = sine_response(2, cutoff, f, t)
        h = signal.freqs(b, a, worN=[2 * np.pi * f])[1][0]
        hold = np.sinc(f * DS) ** 2           # numpy's sinc is sin(πx)/(πx)
        assert amp == pytest.approx(abs(h) * hold, rel=0.01), f
        assert np.angle(np.exp(1j * (phase - np.angle(h)))) == pytest.approx(0.0, abs=0.01), f


def test_butterworth_is_causal_and_starts_from_rest():
    """Nothing comes out before the input starts; a record that starts with a jump (the kick) is a true step at
    t = 0; the response to an input is the same whenever it starts."""
    sens = sensor(response={"kind": "butterworth", "order": 4, "cutoff": 30.0})
    x = np.zeros((500, 1))
    x[200:] = 1.0                           # rises along the straight line from sample 199 to 200
    y = apply_sensor(x, sens)[:, 0]
    assert np.all(y[:200] == 0.0) and y[-1] == pytest.approx(1.0, abs=1e-3)
    ramp = np.ones((500, 1))
    ramp[0] = 0.0
    assert np.abs(apply_sensor(ramp, sens)[:301, 0] - y[199:]).max() < 1e-12
    step = apply_sensor(np.ones((500, 1)), sens)[:, 0]
    b, a = signal.butter(4, 2 * np.pi * 30.0, analog=True)
    exact = signal.step((b, a), T=np.arange(500) * DS)[1]
    assert step[0] == 0.0 and np.abs(step - exact).max() < 1e-6


@pytest.mark.parametrize("delay", [0.02, 0.0131])
def test_delay_shifts_a_peak_by_exactly_the_delay(delay):
    """A whole number of samples is an exact shift; a fraction is interpolated (the peak moves by the delay to
    a thousandth of a sample); zero before the delay."""
    t = np.arange(0, 1.0, DS)
    x = np.exp(-(((t - 0.4) / 0.03) ** 2))[:, None]
    y = apply_sensor(x, sensor(delay=delay))[:, 0]
    assert np.all(y[t < delay - 1e-12] == 0.0)

    def peak_time(z):
        k = int(np.argmax(z))
        off = 0.5 * (z[k - 1] - z[k + 1]) / (z[k - 1] - 2 * z[k] + z[k + 1])
        return (k + off) * DS

    assert peak_time(y) - peak_time(x[:, 0]) == pytest.approx(delay, abs=1e-3 * DS)
    if delay == 0.02:
        assert np.array_equal(y[10:], x[:-10, 0])


def test_acceleration_and_displacement_of_a_known_signal():
    """The derivative and the running integral of v = sin(ωt) from t = 0: ω·cos(ωt) and (1 - cos(ωt))/ω, to the
    schemes' orders in ω·Δt (about 1e-4 relative here)."""
    w = 2 * np.pi * 5.0
    t = np.arange(0, 1.0, DS)
    v = np.sin(w * t)[:, None]
    acc = apply_sensor(v, sensor(quantity="acceleration"))[:, 0]
    assert np.abs(acc - w * np.cos(w * t)).max() < 2e-3 * w
    disp = apply_sensor(v, sensor(quantity="displacement"))[:, 0]
    assert disp[0] == 0.0
    assert np.abs(disp - (1 - np.cos(w * t)) / w).max() < 1e-5 / w


def test_gain_is_linear():
    rng = np.random.default_rng(7)
    x = rng.normal(size=(400, 2))
    base = dict(response={"kind": "butterworth", "order": 3, "cutoff": 40.0}, delay=0.005)
    y1 = apply_sensor(x, sensor(**base))
    y3 = apply_sensor(x, sensor(gain=3.0, **base))
    assert np.allclose(y3, 3.0 * y1, rtol=1e-14, atol=1e-15)
    y_sum = apply_sensor(x + 2 * x[::-1], sensor(**base))
    assert np.allclose(y_sum, y1 + 2 * apply_sensor(x[::-1].copy(), sensor(**base)), atol=1e-12)


def test_ideal_sensor_leaves_the_record_untouched():
    """No instrument keys: the integrator's array itself; explicit defaults are the same scene and record."""
    x = np.arange(6.0).reshape(3, 2)
    assert apply_sensor(x, sensor()) is x
    plain = Scene.from_dict({"chain": {"grains": 40}, "sensor": {"duration": 0.5}})
    explicit = Scene.from_dict({"chain": {"grains": 40}, "sensor": {
        "duration": 0.5, "quantity": "velocity", "delay": 0.0, "gain": 1.0, "record_striker": False}})
    assert plain == explicit and plain.to_toml() == explicit.to_toml()
    assert np.array_equal(simulate(plain).traces, simulate(explicit).traces)


def test_simulated_record_passes_through_the_sensor():
    """simulate applies the scene's instrument to what the ideal sensor would have recorded."""
    base = {"chain": {"grains": 60}, "sensor": {"grains": [1, 20], "duration": 1.0}}
    ideal = simulate(Scene.from_dict(base))
    instrument = {"quantity": "acceleration", "response": {"kind": "butterworth", "order": 2, "cutoff": 40.0},
                  "delay": 0.01, "gain": 2.5}
    scene = Scene.from_dict({**base, "sensor": {**base["sensor"], **instrument}})
    seen = simulate(scene)
    assert np.array_equal(seen.traces, apply_sensor(ideal.traces, scene.sensor))
    assert np.all(seen.trace(1)[:5] == 0.0) and np.abs(seen.trace(1)).max() > 0


@pytest.mark.parametrize("order", [1, 4, 7])
def test_butterworth_is_lsim_with_the_first_order_hold(order):
    """The modal recursion is scipy.signal.lsim (interp=True, from rest) of the analog design, to round-off."""
    rng = np.random.default_rng(order)
    x = rng.normal(size=(800, 1)) + 1.0
    cutoff = 30.0
    y = apply_sensor(x, sensor(response={"kind": "butterworth", "order": order, "cutoff": cutoff}))[:, 0]
    analog = signal.ZerosPolesGain(*signal.butter(order, 2 * np.pi * cutoff, analog=True, output="zpk"))
    ref = signal.lsim(analog, x[:, 0], np.arange(800) * DS, interp=True)[1]
    assert np.abs(y - ref).max() < 1e-9 * np.abs(ref).max()
