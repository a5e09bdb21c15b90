"""Tests of minefinder.io.records: WAV and oscilloscope-CSV records with a gain, an offset and pre-trigger samples."""

from __future__ import annotations

import json
import wave
from pathlib import Path

import numpy as np
import pytest
from scipy.io import wavfile

from minefinder.cli.app import run
from minefinder.base.errors import SignalError
from minefinder.inversion import estimate
from minefinder.io import read_record
from minefinder.io import write_signal

VI = 0.1
DEPTH = 437
SIGMA = 1e-4          # white noise on the velocity: SNR ≈ 40 on the echo's leading peak
SCALE = 0.25          # velocity per volt of the sensor: vi = 0.1 reads 0.4 V
OFFSET_V = 0.03       # the sensor's DC offset, volts
PRE = 1000            # samples recorded before the impulse


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    """A simulated record with noise, and the same record as a sensor wrote it (volts, offset, pre-trigger)."""
    from minefinder.scene import paper_scene
    from minefinder.forward import simulate

    res = simulate(paper_scene(depth=DEPTH, velocity=VI))
    rng = np.random.default_rng(7)
    v = res.v + rng.normal(0.0, SIGMA, res.v.size)
    dt = float(res.t[1] - res.t[0])
    pre = rng.normal(0.0, SIGMA, PRE)
    volts = np.concatenate([pre, v]) / SCALE + OFFSET_V
    d = tmp_path_factory.mktemp("bench")
    plain = write_signal(d / "plain.csv", res.t, v)
    est = estimate((res.t, v), vi=VI)
    return dict(dir=d, t=res.t, v=v, dt=dt, volts=volts, plain=plain, est=est)


def _write_wav(path: Path, volts: np.ndarray, rate: int, kind: str) -> None:
    if kind == "int16":
        wavfile.write(path, rate, np.clip(np.rint(volts * 32768), -32768, 32767).astype(np.int16))
    elif kind == "int32":
        wavfile.write(path, rate, np.rint(volts * 2.0 ** 31).astype(np.int32))
    elif kind == "float32":
        wavfile.write(path, rate, volts.astype(np.float32))
    elif kind == "int24":    # scipy reads 24-bit PCM but does not write it: pack three bytes per sample
        q = np.rint(volts * 2.0 ** 23).astype("<i4")
        raw = q.view(np.uint8).reshape(-1, 4)[:, :3].tobytes()
        with wave.open(str(path), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(3)
            w.setframerate(rate)
            w.writeframes(raw)


def _same_depth(est, ref) -> None:
    """Depths agree within the reference's 90 % interval, and both intervals hold the truth."""
    lo, hi = ref.depth_interval
    assert lo <= est.depth <= hi
    assert est.depth_interval[0] <= DEPTH <= est.depth_interval[1]
    assert lo <= DEPTH <= hi


@pytest.mark.parametrize("kind, bits", [("int16", 16), ("int24", 24), ("int32", 32), ("float32", 32)])
def test_wav_record_gives_the_csv_depth(bench, kind, bits):
    path = bench["dir"] / f"rec-{kind}.wav"
    rate = round(1.0 / bench["dt"])           # 500 samples per program time unit
    _write_wav(path, bench["volts"], rate, kind)
    sig, info = read_record(path, scale=SCALE, trigger="auto")
    assert info.trigger_index == PRE and info.trigger_time == pytest.approx(PRE * bench["dt"])
    assert info.offset == pytest.approx(OFFSET_V * SCALE, abs=4 * SIGMA / np.sqrt(PRE))
    assert info.sample_rate == rate and info.encoding.startswith(f"{bits}-bit")
    assert len(sig) == bench["t"].size and sig.t[0] == 0.0
    np.testing.assert_allclose(sig.t, bench["t"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(sig.v, bench["v"], rtol=0, atol=SIGMA / 5)
    _same_depth(estimate(sig, vi=VI), bench["est"])


SCOPE_PREAMBLE = """# exported by a bench oscilloscope
Model,DSO-X 2002A
Record Length,{n}
Sample Interval,{dt}
Trigger Point,{pre}

TIME,CH1,CH2
,V,V
"""


def _scope_csv(bench, path: Path) -> Path:
    n = bench["volts"].size
    t = (np.arange(n) - PRE) * bench["dt"]          # the scope puts its own t = 0 at its trigger
    other = np.zeros(n)
    lines = [SCOPE_PREAMBLE.format(n=n, dt=bench["dt"], pre=PRE)]
    lines += [f"{a:.6e},{b:.6e},{c:.1f}\n" for a, b, c in zip(t, bench["volts"], other)]
    path.write_text("".join(lines))
    return path


def test_scope_csv_record_gives_the_csv_depth(bench):
    path = _scope_csv(bench, bench["dir"] / "scope.csv")
    sig, info = read_record(path, time_column="TIME", value_column="CH1", scale=SCALE, trigger="auto")
    assert info.trigger_index == PRE and info.trigger_time == pytest.approx(0.0, abs=1e-9)
    assert info.offset == pytest.approx(OFFSET_V * SCALE, abs=4 * SIGMA / np.sqrt(PRE))
    np.testing.assert_allclose(sig.v, bench["v"], rtol=0, atol=SIGMA / 5)
    _same_depth(estimate(sig, vi=VI), bench["est"])
    sig0, info0 = read_record(path, value_column="ch1", scale=SCALE, trigger=0.0)   # the scope's own trigger
    assert info0.trigger == "time" and info0.trigger_index == PRE
    np.testing.assert_array_equal(sig0.v, sig.v)


def test_scope_csv_physical_units_converted(tmp_path):
    path = tmp_path / "pico.csv"
    t_ms = (np.arange(200) - 50) * 1e-3                      # 1 µs sampling, printed in ms
    mv = np.where(np.arange(200) >= 50, -400.0, 0.0) + 10.0  # 10 mV offset, -0.4 V impulse
    path.write_text("Time,Channel A\n(ms),(mV)\n\n" + "".join(f"{a:.4f};{b:.3f}\n".replace(";", ",")
                                                              for a, b in zip(t_ms, mv)))
    sig, info = read_record(path, scale=2.0, trigger="auto", units="si")
    assert sig.units == "si" and info.trigger_index == 50
    assert sig.dt == pytest.approx(1e-6, rel=1e-9)
    np.testing.assert_allclose(sig.v, -0.8, atol=1e-12)     # (-0.4 V) × 2 (m/s)/V, offset 0.02 removed
    assert info.offset == pytest.approx(0.02)
    with pytest.raises(SignalError, match="physical unit; read it with units='si'"):
        read_record(path, scale=2.0, trigger="auto")


def test_rounded_scope_times_put_back_on_their_grid(tmp_path):
    k = np.arange(300)
    v = np.where(k >= 100, -1.0, 0.0) + np.random.default_rng(3).normal(0, 1e-3, k.size)
    path = tmp_path / "rounded.csv"
    path.write_text("t,v\n" + "".join(f"{a:.5g},{float(b)!r}\n" for a, b in zip(k / 3.0, v)))
    sig, info = read_record(path, trigger="auto")
    assert info.times_regularised and info.trigger_index == 100
    assert sig.dt == pytest.approx(1 / 3, rel=1e-4)
    path.write_text("t,v\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(np.r_[k[:150], k[150:] + 0.5], v)))
    with pytest.raises(SignalError, match="not uniform"):
        read_record(path, trigger="auto")


def test_record_not_starting_at_the_impulse_is_refused(bench):
    path = bench["dir"] / "refuse.wav"
    _write_wav(path, bench["volts"], 500, "float32")
    with pytest.raises(SignalError, match="does not start at the impulse") as exc:
        read_record(path, scale=SCALE)
    assert exc.value.parameter == "trigger"
    start = bench["dir"] / "start.wav"              # the same record cut at the impulse is accepted
    _write_wav(start, bench["volts"][PRE:] - OFFSET_V, 500, "float32")
    sig, info = read_record(start, scale=SCALE)
    assert info.trigger == "none" and info.trigger_index == 0 and len(sig) == bench["t"].size


def test_trigger_refuses_pure_noise_and_bad_columns(tmp_path):
    path = tmp_path / "noise.wav"
    wavfile.write(path, 1000, np.random.default_rng(0).normal(0, 0.01, 3000).astype(np.float32))
    with pytest.raises(SignalError, match="no impulse stands out"):
        read_record(path, trigger="auto")
    csvp = tmp_path / "s.csv"
    csvp.write_text("Time,CH1\n0,1\n1,0.5\n2,0.25\n3,0.1\n")
    with pytest.raises(SignalError, match="no column 'CH3'") as exc:
        read_record(csvp, value_column="CH3")
    assert exc.value.parameter == "value_column"
    with pytest.raises(SignalError, match="outside the record"):
        read_record(csvp, trigger=7.0)
    with pytest.raises(SignalError, match="scale must not be 0"):
        read_record(csvp, scale=0)


# The CLI's default medium is fitted to the record's head wave, tens of seconds per estimate on 2 cores: the
# default run reads the records in the table's medium, `slow` also in the fitted one.
MEDIUMS = [pytest.param(("--medium", "table"), id="table-medium"),
           pytest.param((), marks=pytest.mark.slow, id="fitted-medium")]


@pytest.mark.parametrize("medium", MEDIUMS)
def test_cli_estimate_reads_a_wav_with_trigger(bench, capsys, medium):
    path = bench["dir"] / "cli.wav"
    _write_wav(path, bench["volts"], 500, "int16")
    code = run(["estimate", str(path), "--vi", str(VI), "--scale", str(SCALE), "--trigger", "auto", "--json",
                *medium])
    out, err = capsys.readouterr()
    assert code == 0, err
    rec = json.loads(out)
    assert run(["estimate", str(bench["plain"]), "--vi", str(VI), "--json", *medium]) == 0   # the same, on the CSV
    lo, hi = json.loads(capsys.readouterr().out)["depth_interval"]
    assert lo <= rec["depth"] <= hi
    assert f"impulse at t = {PRE * bench['dt']:g}" in err and f"(sample {PRE})" in err
    code = run(["estimate", str(path), "--vi", str(VI), "--scale", str(SCALE)])
    out, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: --trigger: ") and "does not start at the impulse" in err
    assert len(err.strip().splitlines()) == 1
