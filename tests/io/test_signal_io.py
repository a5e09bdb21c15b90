"""Tests of minefinder.io.signal (Signal, as_signal, read_signal, write_signal and the CSV / NPZ files)."""

from __future__ import annotations

import dataclasses
import io
import os
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest
from numpy.lib import format as npy_format
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from minefinder.io import csv as _signal_csv, signal as signal_io
from minefinder.base.errors import MinefinderError, SignalError
from minefinder.io import UNIFORM_RTOL, Signal, as_signal, read_signal, write_signal


# --------------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------------
def bits(a: np.ndarray) -> np.ndarray:
    """Bit pattern of a float64 array (distinguishes -0.0 from 0.0)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def assert_bit_exact(a: Signal, b: Signal) -> None:
    assert list(a.columns) == list(b.columns)
    assert a.units == b.units
    for name in a.columns:
        np.testing.assert_array_equal(bits(a.columns[name]), bits(b.columns[name]), err_msg=name)


def listing(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def make_signal(n: int = 50, dt: float = 1e-3, *, extra: int = 0, units: str = "program") -> Signal:
    rng = np.random.default_rng(n)
    t = np.arange(n) * dt
    cols = {f"v{k + 2}": rng.standard_normal(n) for k in range(extra)}
    return Signal(t, rng.standard_normal(n), cols, units)


def npz_bytes(**arrays_: object) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays_)
    return buf.getvalue()


def good_npz() -> bytes:
    return npz_bytes(t=np.arange(10) * 0.5, v=np.linspace(-1, 1, 10))


def corrupt_member_npz() -> bytes:
    """A zip whose central directory is intact but whose member data are damaged."""
    raw = bytearray(good_npz())
    with zipfile.ZipFile(io.BytesIO(bytes(raw))) as zf:
        info = zf.getinfo("v.npy")
    # local header: 30 bytes + name + extra; damage the array payload at the end of the member
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    end = start + info.compress_size
    for i in range(end - 16, end):
        raw[i] ^= 0xFF
    return bytes(raw)


# --------------------------------------------------------------------------------------------------
# Signal
# --------------------------------------------------------------------------------------------------
def test_signal_basics() -> None:
    t = np.arange(5) * 0.25 + 1.0
    v = [0, 1, 2, 3, 4]  # ints and lists are accepted and converted
    s = Signal(t, v, {"v2": np.ones(5)}, "si")
    assert len(s) == 5
    assert s.dt == 0.25
    assert s.units == "si"
    assert s.v.dtype == np.float64 and s.v.shape == (5,)
    assert list(s.columns) == ["t", "v", "v2"]
    assert "n=5" in repr(s)
    # copies, read-only, does not alias the caller's array
    t[0] = 99.0
    assert s.t[0] == 1.0
    with pytest.raises(ValueError):
        s.v[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.units = "program"  # type: ignore[misc]
    with pytest.raises(TypeError):
        s.extra["v3"] = np.ones(5)  # type: ignore[index]


def test_signal_equality_pickle_replace() -> None:
    s = make_signal(extra=2)
    assert s == make_signal(extra=2)
    assert s != make_signal(extra=1)
    assert s != dataclasses.replace(s, units="si")
    assert pickle.loads(pickle.dumps(s)) == s
    with pytest.raises(TypeError):
        hash(s)
    with pytest.raises(SignalError, match="not uniform"):
        dataclasses.replace(s, t=s.t ** 2)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"t": [0.0, 1.0], "v": [0.0]}, "has 1 samples but 't' has 2"),
        ({"t": [0.0], "v": [0.0]}, "only 1 sample"),
        ({"t": [], "v": []}, "only 0 samples"),
        ({"t": [[0.0, 1.0]], "v": [[0.0, 1.0]]}, "must be 1-D"),
        ({"t": [0.0, 1.0], "v": [0.0, np.nan]}, "non-finite value nan in column 'v' at index 1"),
        ({"t": [0.0, np.inf], "v": [0.0, 1.0]}, "non-finite value inf in column 't'"),
        ({"t": [0.0, 1.0, 1.0], "v": [0.0, 1.0, 2.0]}, "duplicated time"),
        ({"t": [0.0, 1.0, 0.5], "v": [0.0, 1.0, 2.0]}, "not increasing"),
        ({"t": [0.0, 1.0, 2.1], "v": [0.0, 1.0, 2.0]}, "sample times are not uniform"),
        ({"t": [0.0, 1.0], "v": ["a", "b"]}, "not real numeric"),
        ({"t": [0.0, 1.0], "v": [1j, 2j]}, "not real numeric"),
        ({"t": [0.0, 1.0], "v": [0.0, 1.0], "units": "furlongs"}, "units must be one of"),
        ({"t": [0.0, 1.0], "v": [0.0, 1.0], "extra": {"t": [0.0, 1.0]}}, "reserved"),
        ({"t": [0.0, 1.0], "v": [0.0, 1.0], "extra": {"a,b": [0.0, 1.0]}}, "invalid column name"),
        ({"t": [0.0, 1.0], "v": [0.0, 1.0], "extra": {"": [0.0, 1.0]}}, "empty column name"),
        ({"t": [0.0, 1.0], "v": [0.0, 1.0], "extra": {"v2": [0.0]}}, "'v2' has 1 samples"),
        ({"t": [0.0, 1.0], "v": [0.0, 1.0], "extra": [1, 2]}, "must be a mapping"),
    ],
)
def test_signal_rejects(kwargs: dict, fragment: str) -> None:
    with pytest.raises(SignalError) as info:
        Signal(**kwargs)
    message = str(info.value)
    assert fragment in message
    assert "\n" not in message


def test_uniformity_tolerance() -> None:
    t = np.arange(100, dtype=float)
    t_ok = t.copy()
    t_ok[50] += 0.4 * UNIFORM_RTOL  # intervals deviate by 0.4e-6 relative: accepted
    Signal(t_ok, np.zeros(100))
    t_bad = t.copy()
    t_bad[50] += 3 * UNIFORM_RTOL
    with pytest.raises(SignalError, match="sample times are not uniform.*at index 50"):
        Signal(t_bad, np.zeros(100))


# --------------------------------------------------------------------------------------------------
# round trips
# --------------------------------------------------------------------------------------------------
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@st.composite
def signals(draw: st.DrawFn) -> Signal:
    n = draw(st.integers(min_value=2, max_value=300))
    t0 = draw(st.floats(min_value=-1e3, max_value=1e3))
    dt = draw(st.floats(min_value=1e-5, max_value=1e2))
    t = t0 + dt * np.arange(n)
    v = draw(arrays(np.float64, n, elements=finite))
    n_extra = draw(st.integers(min_value=0, max_value=3))
    extra = {f"v{k + 2}": draw(arrays(np.float64, n, elements=finite)) for k in range(n_extra)}
    units = draw(st.sampled_from(signal_io.UNITS))
    return Signal(t, v, extra, units)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sig=signals())
def test_round_trip_bit_exact(tmp_path_factory: pytest.TempPathFactory, suffix: str, sig: Signal) -> None:
    directory = tmp_path_factory.mktemp("rt")
    path = directory / f"signal{suffix}"
    assert write_signal(path, sig, header_comment="round trip\nsecond line") == path
    back = read_signal(path)
    assert_bit_exact(sig, back)
    assert back == sig
    assert listing(directory) == [path.name]  # no temporary file left behind


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".NPZ"])
def test_round_trip_special_values(tmp_path: Path, suffix: str) -> None:
    tiny = np.nextafter(0.0, 1.0)  # smallest subnormal
    v = np.array([0.0, -0.0, tiny, -tiny, 1e308, -1.7976931348623157e308, 0.1, 1 / 3])
    t = np.arange(v.size) * 0.1 + 123.456
    path = tmp_path / f"special{suffix}"
    write_signal(path, t, v, {"v2": v[::-1].copy()}, units="si")
    back = read_signal(path)
    assert_bit_exact(Signal(t, v, {"v2": v[::-1].copy()}, "si"), back)
    assert listing(tmp_path) == [path.name]  # e.g. no '.npz' appended to '.NPZ'


def test_csv_layout(tmp_path: Path) -> None:
    path = write_signal(tmp_path / "s.csv", [0.0, 0.5, 1.0], [0.1, -2.0, 3e-300], header_comment="hello")
    assert path.read_text() == "t,v\n# hello\n0.0,0.1\n0.5,-2.0\n1.0,3e-300\n"
    si = write_signal(tmp_path / "si.csv", [0.0, 0.5], [0.1, -2.0], {"v60": [1.0, 2.0]}, units="si")
    assert si.read_text() == "t_s,v_m_per_s,v60_m_per_s\n0.0,0.1,1.0\n0.5,-2.0,2.0\n"


@pytest.mark.parametrize("units", ["program", "si"])
def test_csv_read_by_standard_tools(tmp_path: Path, units: str) -> None:
    """The header is the first line: numpy (names=True) and csv.DictReader read it without options."""
    import csv

    sig = make_signal(40, extra=1, units=units)
    path = write_signal(tmp_path / "s.csv", sig)
    names = ["t", "v", "v2"] if units == "program" else ["t_s", "v_m_per_s", "v2_m_per_s"]
    data = np.genfromtxt(path, names=True, delimiter=",")
    assert list(data.dtype.names) == names
    for name, col in zip(names, sig.columns.values()):
        np.testing.assert_array_equal(bits(data[name]), bits(col))
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == names and len(rows) == len(sig)
    for name, col in zip(names, sig.columns.values()):
        np.testing.assert_array_equal(bits(np.array([float(r[name]) for r in rows])), bits(col))


def test_csv_old_layout_still_read(tmp_path: Path) -> None:
    """Files of earlier versions: '# units: ...' before a 't,v' header."""
    old = tmp_path / "old.csv"
    old.write_text("# units: si\n# steel column\nt,v,v60\n0.0,-0.1,0\n1e-6,-0.09,0\n")
    sig = read_signal(old)
    assert sig.units == "si" and list(sig.columns) == ["t", "v", "v60"]
    np.testing.assert_array_equal(sig.v, [-0.1, -0.09])
    (tmp_path / "oldp.csv").write_text("# units: program\nt,v\n0,1\n1,2\n")
    assert read_signal(tmp_path / "oldp.csv").units == "program"


@pytest.mark.parametrize("content, message", [
    (b"# units: program\nt_s,v_m_per_s\n0,1\n1,2\n", "conflicting unit"),
    (b"t_s,v\n0,1\n1,2\n", "no unit suffix '_m_per_s'"),
    (b"t_s,v_m_per_s,v60\n0,1,2\n1,2,3\n", "column 'v60' has no unit suffix"),
    (b"t,v_m_per_s\n0,1\n1,2\n", "mixes units"),
])
def test_csv_header_units_checked(tmp_path: Path, content: bytes, message: str) -> None:
    path = tmp_path / "s.csv"
    path.write_bytes(content)
    with pytest.raises(SignalError, match=message):
        read_signal(path)


def test_csv_si_header_units(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text("t_s,v_m_per_s\n0,1\n1,2\n")
    assert read_signal(path).units == "si"
    with pytest.raises(SignalError, match="declares units 'si' but 'program' was requested"):
        read_signal(path, units="program")


def test_large_file_loads(tmp_path: Path) -> None:
    n = 15_000
    rng = np.random.default_rng(1)
    t = np.arange(n) * 2.5e-4
    v = rng.standard_normal(n)
    v2 = rng.standard_normal(n)
    path = write_signal(tmp_path / "big.csv", t, v, {"v2": v2})
    sig = read_signal(path)
    assert len(sig) == n
    assert sig.dt == pytest.approx(2.5e-4, rel=1e-12)
    np.testing.assert_array_equal(bits(sig.v), bits(v))
    np.testing.assert_array_equal(bits(sig.extra["v2"]), bits(v2))


# --------------------------------------------------------------------------------------------------
# lenient but valid CSV
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "content",
    [
        b"t,v\n0,1\n1,2\n2,3\n",
        b"t,v\n0,1\n1,2\n2,3",  # no final newline
        b"\xef\xbb\xbft,v\n0,1\n1,2\n2,3\n",  # UTF-8 byte-order mark
        b"t,v\r\n0,1\r\n1,2\r\n2,3\r\n",  # Windows line ends
        b"# made by hand\n\n# units: program\n t , v \n 0 , 1 \n\n1,2 # inline\n# mid\n2,3\n\n",
    ],
)
def test_csv_variants(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "s.csv"
    path.write_bytes(content)
    sig = read_signal(path)
    np.testing.assert_array_equal(sig.t, [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(sig.v, [1.0, 2.0, 3.0])
    assert sig.units == "program" and dict(sig.extra) == {}


def test_csv_extra_columns_any_names(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text("t,accel,v,v 3\n0,1,2,3\n1,4,5,6\n")
    sig = read_signal(path)
    assert list(sig.columns) == ["t", "v", "accel", "v 3"]
    np.testing.assert_array_equal(sig.extra["accel"], [1.0, 4.0])
    np.testing.assert_array_equal(sig.v, [2.0, 5.0])


def test_units_metadata(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text("# units: si\nt,v\n0,1\n1,2\n")
    assert read_signal(path).units == "si"
    assert read_signal(path, units="si").units == "si"
    with pytest.raises(SignalError, match="declares units 'si' but 'program' was requested"):
        read_signal(path, units="program")
    plain = tmp_path / "p.csv"
    plain.write_text("t,v\n0,1\n1,2\n")
    assert read_signal(plain).units == "program"
    assert read_signal(plain, units="si").units == "si"
    with pytest.raises(SignalError, match="units must be one of"):
        read_signal(plain, units="cgs")


# --------------------------------------------------------------------------------------------------
# bad inputs: one-line SignalError naming the file and the problem
# --------------------------------------------------------------------------------------------------
BAD_CSV: list[tuple[str, bytes, str]] = [
    ("empty", b"", "file is empty"),
    ("whitespace", b"  \n\n \t\n", "file is empty"),
    ("comments-only", b"# just a comment\n# another\n", "no header line"),
    ("header-only", b"t,v\n", "no data rows"),
    ("header-and-comments-only", b"t,v\n# nothing\n\n", "no data rows"),
    ("garbage-text", b"Lorem ipsum dolor sit amet\nconsectetur adipiscing\n", "has no column 't'"),
    ("no-header", b"0,1\n1,2\n", "no header line: line 1 '0,1' is data"),
    ("nul-bytes", b"t,v\n0,1\x00\n1,2\n", "binary file (contains NUL bytes)"),
    ("png-like", b"\x89PNG\r\n\x1a\n\xff\xd8\xff", "non-UTF-8"),
    ("latin1", "t,v\n# caf\xe9\n0,1\n1,2\n".encode("latin-1"), "non-UTF-8"),
    ("no-t", b"time,v\n0,1\n1,2\n", "has no column 't'"),
    ("no-v", b"t,x\n0,1\n1,2\n", "has no column 'v'"),
    ("t-not-first", b"v,t\n0,1\n1,2\n", "column 't' must be the first column"),
    ("semicolons", b"t;v\n0;1\n1;2\n", "has no column 't'"),
    ("duplicated-column", b"t,v,v\n0,1,2\n1,2,3\n", "duplicated column name 'v'"),
    ("empty-column-name", b"t,v,\n0,1,2\n1,2,3\n", "empty column name"),
    ("reserved-column-name", b"t,v,units\n0,1,2\n1,2,3\n", "reserved"),
    ("ragged-long", b"t,v\n0,1\n1,2\n2,3,4\n3,4\n", "ragged rows: line 4 has 3 fields"),
    ("ragged-short", b"# c\nt,v,v2\n0,1,2\n1,2\n", "ragged rows: line 4 has 2 fields"),
    ("too-many-everywhere", b"t,v\n0,1,2\n1,2,3\n", "ragged rows: line 2 has 3 fields"),
    ("not-a-number", b"t,v\n0,1\n1,abc\n", "cannot parse 'abc' as a number in column 'v' at line 3"),
    ("underscore-number", b"t,v\n0,1\n1,1_0\n", "cannot parse '1_0'"),
    ("empty-value", b"t,v\n0,1\n1,\n", "empty value in column 'v' at line 3"),
    ("nan", b"t,v\n0,1\n1,nan\n2,3\n", "non-finite value nan in column 'v' at line 3"),
    ("inf-time", b"t,v\n0,1\ninf,2\n", "non-finite value inf in column 't' at line 3"),
    ("overflow", b"t,v\n0,1\n1,1e400\n", "non-finite value inf in column 'v' at line 3"),
    ("nan-line-after-comments", b"t,v\n0,1\n# x\n\n1,2\n2,NaN\n", "at line 6"),
    ("decreasing", b"t,v\n0,1\n1,2\n0.5,3\n", "times are not increasing: t=0.5 follows t=1.0 at line 4"),
    ("duplicated-time", b"t,v\n0,1\n1,2\n1,3\n", "duplicated time t=1.0 at line 4"),
    ("single-row", b"t,v\n0,1\n", "only 1 sample; need at least 2"),
    ("non-uniform", b"t,v\n0,1\n1,2\n2,3\n3.5,4\n", "sample times are not uniform"),
    ("bad-units", b"# units: furlongs\nt,v\n0,1\n1,2\n", "line 1 declares units 'furlongs'"),
    ("conflicting-units", b"# units: si\n# units: program\nt,v\n0,1\n1,2\n", "conflicting unit"),
]


def _npz_pickled() -> bytes:
    return npz_bytes(t=np.arange(3.0), v=np.array([1.0, "x", None], dtype=object))


BAD_NPZ: list[tuple[str, bytes, str]] = [
    ("npz-empty", b"", "file is empty"),
    ("npz-not-zip", b"t,v\n0,1\n1,2\n", "not a valid .npz archive"),
    ("npz-truncated", good_npz()[:200], "corrupt .npz archive"),
    ("npz-damaged-member", corrupt_member_npz(), "corrupt array 'v'"),
    ("npz-empty-zip", npz_bytes(), "no array 't'"),
    ("npz-missing-t", npz_bytes(time=np.arange(3.0), v=np.arange(3.0)), "no array 't'"),
    ("npz-missing-v", npz_bytes(t=np.arange(3.0), x=np.arange(3.0)), "no array 'v'"),
    ("npz-lengths", npz_bytes(t=np.arange(3.0), v=np.arange(4.0)), "has 4 samples but 't' has 3"),
    ("npz-2d", npz_bytes(t=np.arange(3.0), v=np.zeros((3, 2))), "must be 1-D, has shape (3, 2)"),
    ("npz-0d", npz_bytes(t=np.arange(3.0), v=np.float64(1.0)), "must be 1-D"),
    ("npz-extra-len", npz_bytes(t=np.arange(3.0), v=np.zeros(3), v2=np.zeros(2)), "'v2' has 2 samples"),
    ("npz-strings", npz_bytes(t=np.arange(3.0), v=np.array(["a", "b", "c"])), "not real numeric"),
    ("npz-pickled", _npz_pickled(), "pickled object array"),
    ("npz-nan", npz_bytes(t=np.arange(3.0), v=np.array([0, np.nan, 1])), "non-finite value nan"),
    ("npz-non-uniform", npz_bytes(t=np.array([0, 1, 3.0]), v=np.zeros(3)), "not uniform"),
    ("npz-single", npz_bytes(t=np.zeros(1), v=np.zeros(1)), "only 1 sample"),
    ("npz-units-bad", npz_bytes(t=np.arange(3.0), v=np.zeros(3), units=np.array("cgs")), "declares units"),
    ("npz-units-shape", npz_bytes(t=np.arange(3.0), v=np.zeros(3), units=np.array([1.0])), "0-d string"),
]


@pytest.mark.parametrize(
    ("filename", "content", "fragment"),
    [(f"{case}.csv", content, fragment) for case, content, fragment in BAD_CSV]
    + [(f"{case}.npz", content, fragment) for case, content, fragment in BAD_NPZ]
    + [("zip-without-suffix.dat", npz_bytes(x=np.zeros(3)), "no array 't'")],
    ids=[c for c, _, _ in BAD_CSV] + [c for c, _, _ in BAD_NPZ] + ["zip-without-suffix"],
)
def test_bad_files(tmp_path: Path, filename: str, content: bytes, fragment: str) -> None:
    path = tmp_path / filename
    path.write_bytes(content)
    with pytest.raises(SignalError) as info:
        read_signal(path)
    message = str(info.value)
    assert fragment in message
    assert "\n" not in message and "\r" not in message
    assert filename in message
    assert isinstance(info.value, MinefinderError)


def test_missing_file_and_directory(tmp_path: Path) -> None:
    for path, fragment in [(tmp_path / "nope.csv", "no such file"), (tmp_path, "is a directory")]:
        with pytest.raises(SignalError) as info:
            read_signal(path)
        assert fragment in str(info.value)
        assert str(path) in str(info.value)
        assert "\n" not in str(info.value)


def test_message_escapes_control_characters(tmp_path: Path) -> None:
    path = tmp_path / "ctl.csv"
    path.write_bytes(b"t,v\n0,1\n1,\x1b[31mred\x0b\n")
    with pytest.raises(SignalError) as info:
        read_signal(path)
    message = str(info.value)
    assert "\x1b" not in message and "\x0b" not in message and "\n" not in message


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="needs POSIX permissions, non-root")
def test_unreadable_file(tmp_path: Path) -> None:
    path = tmp_path / "locked.csv"
    path.write_text("t,v\n0,1\n1,2\n")
    path.chmod(0)
    try:
        with pytest.raises(SignalError, match="permission denied"):
            read_signal(path)
    finally:
        path.chmod(0o644)


# --------------------------------------------------------------------------------------------------
# write_signal argument handling
# --------------------------------------------------------------------------------------------------
def test_write_signal_arguments(tmp_path: Path) -> None:
    sig = make_signal()
    with pytest.raises(TypeError):
        write_signal(tmp_path / "a.csv", sig, v=sig.v)
    with pytest.raises(TypeError):
        write_signal(tmp_path / "a.csv", sig, units="si")
    with pytest.raises(TypeError):
        write_signal(tmp_path / "a.csv", sig.t)
    with pytest.raises(SignalError, match="not uniform"):
        write_signal(tmp_path / "a.csv", [0.0, 1.0, 3.0], [0.0, 0.0, 0.0])
    with pytest.raises(SignalError, match="must not declare units"):
        write_signal(tmp_path / "a.csv", sig, header_comment="units: si")
    with pytest.raises(SignalError, match="control characters"):
        write_signal(tmp_path / "a.csv", sig, header_comment="bad\x00comment")
    assert listing(tmp_path) == []


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_write_signal_os_errors(tmp_path: Path, suffix: str) -> None:
    sig = make_signal()
    with pytest.raises(SignalError) as info:
        write_signal(tmp_path / "missing-dir" / f"s{suffix}", sig)
    assert "cannot write signal file" in str(info.value) and "\n" not in str(info.value)
    (tmp_path / f"adir{suffix}").mkdir()
    with pytest.raises(SignalError, match="cannot write signal file"):
        write_signal(tmp_path / f"adir{suffix}", sig)
    assert listing(tmp_path) == [f"adir{suffix}"]  # temporary file cleaned up


# --------------------------------------------------------------------------------------------------
# atomicity
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".csv", ".npz"])
@pytest.mark.parametrize("existing", [False, True])
def test_write_failure_at_rename(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, suffix: str, existing: bool
) -> None:
    target = tmp_path / f"s{suffix}"
    if existing:
        target.write_bytes(b"previous content")

    def broken_replace(src: object, dst: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(SignalError, match="No space left on device"):
        write_signal(target, make_signal(extra=1))
    monkeypatch.undo()
    assert listing(tmp_path) == ([target.name] if existing else [])
    if existing:
        assert target.read_bytes() == b"previous content"


@pytest.mark.parametrize("existing", [False, True])
def test_csv_failure_mid_write(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, existing: bool) -> None:
    target = tmp_path / "s.csv"
    if existing:
        target.write_bytes(b"previous content")
    real_chunks = _signal_csv.csv_chunks

    def failing_chunks(signal: Signal):
        gen = real_chunks(signal)
        yield next(gen)  # some rows reach the temporary file ...
        raise RuntimeError("generator exploded")  # ... then the data source fails

    monkeypatch.setattr(_signal_csv, "csv_chunks", failing_chunks)
    with pytest.raises(RuntimeError, match="generator exploded"):
        write_signal(target, make_signal(n=10_000))
    assert listing(tmp_path) == ([target.name] if existing else [])
    if existing:
        assert target.read_bytes() == b"previous content"


def test_npz_failure_mid_write(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "s.npz"
    write_signal(target, make_signal())
    before = target.read_bytes()
    calls = {"n": 0}
    real = npy_format.write_array

    def failing_write_array(fp, array, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError(5, "Input/output error")
        return real(fp, array, **kwargs)

    monkeypatch.setattr(npy_format, "write_array", failing_write_array)
    with pytest.raises(SignalError, match="Input/output error"):
        write_signal(target, make_signal(n=99))
    assert listing(tmp_path) == [target.name]
    assert target.read_bytes() == before


def test_as_signal_is_the_one_conversion() -> None:
    from minefinder.forward import SimulationResult
    from minefinder.scene import Scene

    sig = make_signal(units="si")
    assert as_signal(sig) is sig
    t = np.arange(20) * 0.002
    v = np.sin(t)
    pair = as_signal((t, v))
    assert pair.units == "program" and np.array_equal(pair.t, t) and np.array_equal(pair.v, v)
    traces = np.column_stack((v, 2 * v))
    res = SimulationResult(scene=Scene(units="si"), t=t, traces=traces, sensors=(1, 7), method="srkn4", dt=1e-3,
                           n_steps=1, grain_steps=1, force_evaluations=1, max_window=1, wall_time=0.0)
    from_result = as_signal(res)
    assert from_result.units == "si" and np.array_equal(from_result.v, v) and not from_result.extra
    with pytest.raises(SignalError, match="uniform"):
        as_signal((np.array([0.0, 1.0, 3.0]), np.zeros(3)))
    for bad in (3, "t,v", (t,), {"t": t, "v": v}):
        with pytest.raises(SignalError, match=type(bad).__name__):
            as_signal(bad)
