"""Every reader refuses bad samples with its own one-line message: the container, the inversion's record, each
file format and the scope record, each naming where the bad sample stands (an index, a file's line, a sample)."""

from __future__ import annotations

import numpy as np
import pytest

from minefinder.base.errors import SignalError
from minefinder.io import read_record, read_signal
from minefinder.io.signal import Signal, as_signal


def _refusal(call) -> SignalError:
    with pytest.raises(SignalError) as info:
        call()
    error = info.value
    assert error.__cause__ is None and error.__suppress_context__      # no internal exception chained
    return error


@pytest.mark.parametrize("call, message", [
    (lambda: Signal([0.0, 1.0, 2.0], [0.0, 1.0, np.nan]),
     "invalid signal: non-finite value nan in column 'v' at index 2"),
    (lambda: Signal([0.0, 1.0], [0.0, 1.0], units="furlongs"),
     "invalid signal: units must be one of 'program', 'si', got 'furlongs'"),
    (lambda: Signal([0.0, 1.0], [0.0, 1.0], extra=[1]),
     "invalid signal: extra must be a mapping of name to array, got list"),
    (lambda: as_signal(Signal(np.arange(4) * 0.01, [0.0, 1.0, 1e101, 0.0])),
     "the record cannot be inverted: value 1e+101 in column 'v' is beyond the supported magnitude 1e+100 at index 2"),
    (lambda: as_signal(Signal(np.arange(4) * 2e6, [0.0, 1.0, 0.0, 1.0])),
     "the record cannot be inverted: the sample interval 2e+06 is outside the supported range [1e-07, 1e+06] of a "
     "scene's sensor.sample_interval / τ (program time units; the record spans 6e+06 of them)"),
])
def test_the_container_and_the_inversions_record(call, message):
    assert str(_refusal(call)) == message


def test_a_requested_unit_system(tmp_path):
    path = tmp_path / "ok.csv"
    path.write_text("t,v\n0,0\n0.01,1\n0.02,0\n")
    assert str(_refusal(lambda: read_signal(path, units="cgs"))) == \
        "read_signal: units must be one of 'program', 'si', got 'cgs'"


@pytest.mark.parametrize("file, content, problem", [
    ("dup.csv", "# a comment\nt,v\n0,0\n0.01,1\n0.01,0\n0.03,1\n", "duplicated time t=0.01 at line 5"),
    ("few.csv", "t,v\n0,0\n", "only 1 sample; need at least 2"),
    ("hdr.csv", "t,v,a/b\n0,0,0\n0.01,1,0\n",
     "invalid column name 'a/b' (no commas, '#', slashes, control characters or surrounding spaces) in header "
     "'t,v,a/b' (line 1)"),
    ("l.txt", "# LAMMPS fix print (minefinder deck): step time vz1; units lj\n" +
     "".join(f"{10 * k} {t!r} {0.1 * k!r}\n" for k, t in enumerate([0.0, 0.002, 0.004, 0.004, 0.008])),
     "duplicated time t=0.004 at line 5"),
])
def test_text_files_name_the_line(tmp_path, file, content, problem):
    path = tmp_path / file
    path.write_text(content)
    assert str(_refusal(lambda: read_signal(path))) == f"signal file '{path}': {problem}"


@pytest.mark.parametrize("arrays, problem", [
    ({"t": np.array([0.0, 0.01, 0.005]), "v": np.zeros(3)}, "times are not increasing: t=0.005 follows t=0.01 "
                                                             "at index 2"),
    ({"t": np.array([0.0, 0.01]), "v": np.zeros(2), " x": np.zeros(2)},
     "invalid column name ' x' (no commas, '#', slashes, control characters or surrounding spaces)"),
])
def test_npz_names_the_index(tmp_path, arrays, problem):
    path = tmp_path / "r.npz"
    np.savez(path, **arrays)
    assert str(_refusal(lambda: read_signal(path))) == f"signal file '{path}': {problem}"


def test_records_name_the_sample(tmp_path):
    lammps = tmp_path / "l.txt"
    lammps.write_text("# LAMMPS fix print (minefinder deck): step time vz1; units lj\n" +
                      "".join(f"{10 * k} {t!r} {0.1 * k!r}\n" for k, t in enumerate([0.0, 0.002, 0.004, 0.004])))
    assert str(_refusal(lambda: read_record(lammps))) == \
        f"signal file '{lammps}': duplicated time t=0.004 at line 5"
    scope = tmp_path / "scope.csv"
    scope.write_text("t,v\n" + "".join(f"{k * 0.01!r},{1e10 * (k % 3)!r}\n" for k in range(40)))
    assert str(_refusal(lambda: read_record(scope, scale=1e300))) == \
        f"record '{scope}': non-finite value inf in column 'v' at sample 1"
