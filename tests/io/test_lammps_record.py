"""LAMMPS output read as a record: the deck's fix print file, other fix print titles, text dumps; their units
and sign (vz up > 0 is minefinder's v), through read_signal and read_record alike."""

from __future__ import annotations

import numpy as np
import pytest

from minefinder.base.errors import SignalError
from minefinder.io import read_record, read_signal
from minefinder.io.lammps_record import is_lammps_output

DT = 0.002


def _samples(n=40):
    t = np.arange(n) * DT
    v = -0.1 * np.cos(40.0 * t) * np.exp(-t)
    return t, v


def _print_file(path, title="# LAMMPS fix print (minefinder deck): step time vz1; units lj", extra=None):
    t, v = _samples()
    lines = [title] if title is not None else []
    for k, (tk, vk) in enumerate(zip(t, v)):
        cols = [str(10 * k), repr(float(tk)), repr(float(vk))]
        if extra is not None:
            cols.append(repr(float(extra[k])))
        lines.append(" ".join(cols))
    path.write_text("\n".join(lines) + "\n")
    return t, v


def _dump(path, *, units="lj", time=True, atoms=3):
    t, v = _samples(12)
    out = []
    for k, (tk, vk) in enumerate(zip(t, v)):
        if units:
            out += ["ITEM: UNITS", units]
        if time:
            out += ["ITEM: TIME", repr(float(tk))]
        out += ["ITEM: TIMESTEP", str(10 * k), "ITEM: NUMBER OF ATOMS", str(atoms),
                "ITEM: BOX BOUNDS ff ff fm", "-100 100", "-100 100", "-100 400", "ITEM: ATOMS id type z vz"]
        rows = [f"{a} 1 {300 - 100 * a} {0.5 * a}" for a in range(2, atoms + 1)]
        rows.insert(1, f"1 1 250 {float(vk)!r}")        # atom 1 not first: the rows are found by id
        out += rows
    path.write_text("\n".join(out) + "\n")
    return t, v


def test_the_decks_record_reads_bit_for_bit_with_its_units(tmp_path):
    t, v = _print_file(tmp_path / "record.txt")
    sig = read_signal(tmp_path / "record.txt")
    assert sig.units == "program" and not sig.extra
    np.testing.assert_array_equal(sig.t, t)
    np.testing.assert_array_equal(sig.v, v)
    rec, info = read_record(tmp_path / "record.txt")
    np.testing.assert_array_equal(rec.v, v)
    assert info.kind == "lammps" and info.trigger == "none" and info.impulse_velocity == pytest.approx(-0.1)


def test_si_title_and_requested_units(tmp_path):
    _print_file(tmp_path / "r.txt", title="# LAMMPS fix print (minefinder deck): step time vz1; units si")
    assert read_signal(tmp_path / "r.txt").units == "si"
    assert read_signal(tmp_path / "r.txt", units="si").units == "si"
    with pytest.raises(SignalError, match="declares units 'si' but 'program' was requested"):
        read_signal(tmp_path / "r.txt", units="program")
    rec, _ = read_record(tmp_path / "r.txt", units="si")
    assert rec.units == "si"


def test_default_titles_unnamed_columns_and_more_sensors(tmp_path):
    t, v = _print_file(tmp_path / "a.txt", title="# Fix print output for fix record")
    sig = read_signal(tmp_path / "a.txt")                        # 3 unnamed columns: step time vz1
    np.testing.assert_array_equal(sig.v, v)
    t, v = _print_file(tmp_path / "b.txt", title="# LAMMPS run: step time vz1 vz60", extra=np.arange(40.0))
    sig = read_signal(tmp_path / "b.txt")
    np.testing.assert_array_equal(sig.extra["v60"], np.arange(40.0))
    (tmp_path / "c.txt").write_text("# Fix print output for fix p\n" +
                                    "".join(f"{float(tk)!r} {float(vk)!r}\n" for tk, vk in zip(t, v)))
    np.testing.assert_array_equal(read_signal(tmp_path / "c.txt").t, t)     # 2 unnamed columns: time vz1


def test_a_text_dump_gives_atom_one(tmp_path):
    t, v = _dump(tmp_path / "grain1.lammpstrj")
    sig = read_signal(tmp_path / "grain1.lammpstrj")
    np.testing.assert_array_equal(sig.t, t)
    np.testing.assert_array_equal(sig.v, v)
    assert sig.units == "program"
    _dump(tmp_path / "plain.dump", units=None)                   # recognised by content, no units declared
    assert read_signal(tmp_path / "plain.dump", units="si").units == "si"


def test_recognition_leaves_other_formats_alone(tmp_path):
    assert is_lammps_output(b"ITEM: TIMESTEP\n0\n")
    assert is_lammps_output(b"\xef\xbb\xbf# Fix print output for fix x\n1 2\n")
    assert is_lammps_output(b"", ".lammpstrj")
    assert not is_lammps_output(b"t,v\n0,-0.1\n")
    assert not is_lammps_output(b"# a comment\nt,v\n0,-0.1\n")
