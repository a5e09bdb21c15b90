"""Hostile LAMMPS output: truncated, ragged, mislabelled or foreign fix print files and dumps are refused with one
typed line (read_signal, read_record and ``estimate`` alike), never read wrong, never a traceback."""

from __future__ import annotations

import pytest

from minefinder.base.errors import SignalError
from minefinder.io import read_record, read_signal
from tests.hostile.harness import run_inproc

TITLE = "# LAMMPS fix print (minefinder deck): step time vz1; units lj\n"
GOOD = "".join(f"{10 * k} {0.002 * k!r} {-0.1 + 0.001 * k!r}\n" for k in range(20))
FRAME = ("ITEM: TIME\n{t}\nITEM: TIMESTEP\n{s}\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff fm\n-1 1\n-1 1\n"
         "0 9\nITEM: ATOMS id vz\n1 {v}\n2 0.0\n")
DUMP = "".join(FRAME.format(t=0.002 * k, s=10 * k, v=-0.1 + 0.001 * k) for k in range(20))

CASES = {
    "truncated-last-line": (TITLE + GOOD + "200 0.4", "line 22) has no line end"),
    "cut-mid-number": (TITLE + GOOD[:40], "has no line end"),
    "short-line": (TITLE + GOOD + "200 0.4\n", "line 22 has 2 values"),
    "title-only": (TITLE, "no data lines"),
    "not-a-number": (TITLE + GOOD.replace("-0.099", "-0.O99", 1), "is not a number"),
    "nan": (TITLE + GOOD + "200 0.4 nan\n", "non-finite value"),
    "duplicated-print": (TITLE + GOOD + GOOD.splitlines(True)[-1], "duplicated time"),
    "gap": (TITLE + GOOD + "300 0.6 -0.08\n", "not uniform"),
    "foreign-units": (TITLE.replace("units lj", "units metal") + GOOD, "declares units 'metal' (a LAMMPS unit style)"),
    "no-time-column": ("# LAMMPS fix print: step vz1 ke\n" + GOOD, "no column 'time'"),
    "four-unnamed-columns": ("# Fix print output for fix p\n" + GOOD.replace("\n", " 1.0\n"), "4 unnamed columns"),
    "one-sample": (TITLE + GOOD.splitlines(True)[0], "only 1 sample"),
    "binary": ("# Fix print output for fix p\n\x00\x01", "binary file"),
    "dump-truncated-frame": (DUMP[:-6], "the file ends before them (a truncated dump)"),
    "dump-missing-rows": (DUMP + FRAME.format(t=0.04, s=200, v=0.0).rsplit("\n", 3)[0] + "\n", "file ends before them"),
    "dump-cut-after-item": (DUMP + "ITEM: TIME\n", "ends after 'ITEM: TIME"),
    "dump-without-time": (DUMP.replace("ITEM: TIME\n", "ITEM: XTIME\n"), "unknown dump item"),
    "dump-no-time-item": ("".join(FRAME.replace("ITEM: TIME\n{t}\n", "").format(s=k, v=0.1) for k in range(3)),
                          "has no 'ITEM: TIME'"),
    "dump-no-atom-1": (DUMP.replace("\n1 ", "\n3 "), "has no atom 1"),
    "dump-no-vz": (DUMP.replace("ATOMS id vz", "ATOMS id vx"), "no 'id' and 'vz' columns"),
    "dump-ragged-row": (DUMP.replace("\n2 0.0\n", "\n2\n", 1), "has 1 values, the dump's atoms 2"),
    "dump-foreign-units": ("ITEM: UNITS\nreal\n" + DUMP, "declares units 'real'"),
    "dump-garbage-line": (DUMP + "hello\n", "expected an 'ITEM:' line"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_refused_with_one_line(tmp_path, name):
    text, words = CASES[name]
    path = tmp_path / "record.txt"
    path.write_bytes(text.encode("utf-8"))
    for read in (read_signal, lambda p: read_record(p)[0]):
        with pytest.raises(SignalError) as info:
            read(path)
        message = str(info.value)
        assert words in message and "\n" not in message and "record.txt" in message, message


@pytest.mark.parametrize("name", ["truncated-last-line", "dump-truncated-frame", "foreign-units"])
def test_estimate_refuses_in_one_line_and_leaves_the_file(tmp_path, name):
    text, words = CASES[name]
    (tmp_path / "record.txt").write_text(text)
    r = run_inproc(["estimate", "record.txt", "--vi", "0.1"], tmp_path)
    assert r.rc == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("error: ") and words in r.stderr, \
        r.describe()
    assert (tmp_path / "record.txt").read_text() == text


def test_the_good_files_of_these_cases_read(tmp_path):
    (tmp_path / "a.txt").write_text(TITLE + GOOD)
    (tmp_path / "b.txt").write_text(DUMP)
    assert len(read_signal(tmp_path / "a.txt")) == len(read_signal(tmp_path / "b.txt")) == 20
