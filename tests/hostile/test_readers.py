"""Hostile records: oversized, damaged or absurd WAV, scope-CSV and signal files are refused with a typed error
from their headers, never read whole, and never end in a traceback."""

import io
import struct
import tracemalloc
import warnings
import zipfile

import numpy as np
import pytest

from minefinder.base.errors import SignalError
from minefinder.io import read_record, read_signal, write_signal

#: Most memory a refusal may take (bytes): far below what the files declare.
SMALL = 20 << 20


def _wav(path, *, channels=1, bits=16, rate=1000, frames=100, data=None, extra_chunk=b"", cut=None):
    block = channels * bits // 8
    fmt = struct.pack("<HHIIHH", 1, channels, rate, rate * block, block, bits)
    if data is None:
        x = np.zeros(frames * max(channels, 1), dtype="<i2")
        x[0] = -20000                     # the impulse: the record starts at it
        data = x.tobytes()
    body = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt)) + fmt + extra_chunk
    body += b"data" + struct.pack("<I", len(data)) + data
    raw = b"RIFF" + struct.pack("<I", len(body)) + body
    path.write_bytes(raw[:cut] if cut else raw)
    return path


def _peak_while(fn):
    tracemalloc.start()
    try:
        fn()
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak


def test_sparse_600_mb_wav_is_refused_from_its_size(tmp_path):
    p = _wav(tmp_path / "huge.wav")
    with open(p, "r+b") as fh:
        fh.truncate(600 << 20)            # sparse: no data written

    def read():
        with pytest.raises(SignalError, match="limit"):
            read_record(p)
    assert _peak_while(read) < SMALL


def test_wav_declaring_more_samples_than_the_limit_is_refused_from_its_header(tmp_path, monkeypatch):
    import minefinder.io.wav as wav

    monkeypatch.setattr(wav, "MAX_SIGNAL_SAMPLES", 1000)
    p = _wav(tmp_path / "long.wav", frames=5000)
    with pytest.raises(SignalError, match="5000 samples; the limit is 1000"):
        read_record(p)


def test_scope_csv_above_the_size_limit_is_refused_before_reading(tmp_path):
    p = tmp_path / "scope.csv"
    p.write_text("time,volts\n0,-1\n1,0\n")
    with open(p, "r+b") as fh:
        fh.truncate(300 << 20)

    def read():
        with pytest.raises(SignalError, match="limit"):
            read_record(p, time_column="time")
    assert _peak_while(read) < SMALL


def test_scope_csv_with_more_rows_than_the_sample_limit_is_refused(tmp_path, monkeypatch):
    import minefinder.io.records as records

    monkeypatch.setattr(records, "MAX_SIGNAL_SAMPLES", 1000, raising=False)
    p = tmp_path / "scope.csv"
    p.write_text("time,volts\n" + "".join(f"{k},{-1 if k == 0 else 0}\n" for k in range(1500)))
    with pytest.raises(SignalError, match="1501 rows; a record holds at most 1000"):
        read_record(p, time_column="time")
    p.write_text("time,volts\n" + "".join(f"{k},{-1 if k == 0 else 0}\n" for k in range(3000)))
    with pytest.raises(SignalError, match="3001 lines; a record holds at most 1000"):
        read_record(p, time_column="time")


def test_npz_declaring_two_150m_float64_arrays_is_refused_before_decompressing(tmp_path):
    # Each member's header declares 150 M float64 (1.2 GB); the bodies are short. What matters is that the
    # reader refuses from the headers instead of allocating what they declare.
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for key in ("t", "v"):
            member = io.BytesIO()
            np.lib.format.write_array_header_1_0(member, {"descr": "<f8", "fortran_order": False,
                                                          "shape": (150_000_000,)})
            zf.writestr(key + ".npy", member.getvalue() + bytes(1 << 20))
    p = tmp_path / "bomb.npz"
    p.write_bytes(buf.getvalue())

    def read():
        with pytest.raises(SignalError, match="once decompressed; the limit"):
            read_signal(p)
    assert _peak_while(read) < SMALL


@pytest.mark.parametrize("case, match", [
    ("cut20", "cut short"),
    ("zero_channels", "0 channel"),
    ("fmt1000", "cut short|no WAV data chunk"),
])
def test_damaged_wav_headers_give_a_typed_error(tmp_path, case, match):
    p = tmp_path / f"{case}.wav"
    if case == "cut20":
        _wav(p, cut=20)
    elif case == "zero_channels":
        _wav(p, channels=0, data=bytes(200))
    else:                                  # the fmt chunk declares 1000 bytes and swallows the data chunk
        _wav(p)
        raw = bytearray(p.read_bytes())
        raw[16:20] = struct.pack("<I", 1000)
        p.write_bytes(bytes(raw))
    with pytest.raises(SignalError, match=match):
        read_record(p)


def test_a_wav_chunk_scipy_skips_becomes_a_note_not_a_warning(tmp_path):
    p = _wav(tmp_path / "odd.wav", extra_chunk=b"abcd" + struct.pack("<I", 4) + b"1234")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, info = read_record(p)
    assert not [w for w in caught if "wav" in w.category.__name__.lower()]
    assert info.notes and any("abcd" in note for note in info.notes)
    assert "note:" in info.describe() and "\n" not in info.describe()


def _scope_csv(path, rows=400, dt=0.01, value=None):
    t = np.arange(rows) * dt
    v = -0.1 * np.exp(-np.arange(rows) / 100.0) if value is None else value
    path.write_text("t,v\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(t.tolist(), v.tolist())))
    return path


def test_a_column_number_selects_the_column_and_other_types_are_refused(tmp_path):
    p = _scope_csv(tmp_path / "r.csv")
    by_name, _ = read_record(p, time_column="t", value_column="v")
    by_number, info = read_record(p, time_column=0, value_column=1)
    assert by_number == by_name and info.time_column == "t"
    with pytest.raises(SignalError, match="time_column 5 does not exist") as exc:
        read_record(p, time_column=5)
    assert exc.value.parameter == "time_column"
    with pytest.raises(SignalError, match="time_column must be a column name") as exc:
        read_record(p, time_column=[0])
    assert exc.value.parameter == "time_column"


def test_values_near_1e308_are_refused_before_the_inversion_computes(tmp_path):
    from minefinder.io import as_signal

    v = -0.1 * np.exp(-np.arange(400) / 100.0)
    v[200] = 1.7e308
    p = _scope_csv(tmp_path / "big.csv", value=v)
    sig = read_signal(p)                   # a file holds any finite values (they round-trip) ...
    with pytest.raises(SignalError, match="beyond the supported magnitude 1e\\+100 at index 200"):
        as_signal(sig)                     # ... the inversion's one conversion refuses what would overflow
    with pytest.raises(SignalError, match="beyond the supported magnitude"):
        as_signal((sig.t, sig.v))
    small = _scope_csv(tmp_path / "small.csv", value=-10.0 * np.exp(-np.arange(400) / 100.0))
    with pytest.raises(SignalError, match="non-finite value"):   # finite in the file, infinite once scaled
        read_record(small, scale=1e308)


def test_values_near_1e308_end_in_one_error_line_not_a_traceback(tmp_path, capsys):
    from minefinder.cli.app import run

    v = np.full(400, 1e307)
    v[0] = -1.7e308
    p = _scope_csv(tmp_path / "big.csv", value=v)
    assert run(["estimate", str(p), "--vi", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "magnitude" in err[0]


def test_a_time_step_of_1e_12_is_refused_with_the_supported_range(tmp_path, capsys):
    from minefinder.cli.app import run

    p = _scope_csv(tmp_path / "tiny.csv", rows=15000, dt=1e-12,
                   value=-0.1 * np.exp(-np.arange(15000) / 1000.0))
    from minefinder.io import as_signal

    with pytest.raises(SignalError, match=r"sample interval 1e-12 is outside the supported range"):
        as_signal(read_signal(p))
    with pytest.raises(SignalError, match=r"sample interval 1e-12 is outside the supported range"):
        as_signal((np.arange(15000) * 1e-12, np.ones(15000)))
    assert run(["estimate", str(p), "--medium", "table"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "sample interval" in err[0]


def test_supported_records_still_read(tmp_path):
    p = _wav(tmp_path / "ok.wav")
    sig, info = read_record(p)
    assert len(sig) == 100 and info.notes == () and info.encoding == "16-bit PCM WAV"
    q = tmp_path / "ok.npz"
    write_signal(q, np.arange(10) * 0.01, -0.1 * np.ones(10))
    assert len(read_signal(q)) == 10
