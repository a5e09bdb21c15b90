"""`minefinder plot` never replaces what it reads: an output that is one of the command's inputs (the same path,
another spelling of it, a hard link) is refused with one `error:` line and exit code 2 before any work, and the
input keeps its bytes."""

import os
import shutil

import numpy as np
import pytest

from minefinder.cli import run
from minefinder.io import write_signal


def _refused(argv, capsys, keep):
    before = keep.read_bytes()
    rc = run(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2, err
    assert len(err) == 1 and err[0].startswith("error:") and "same file" in err[0], err
    assert keep.read_bytes() == before


@pytest.fixture()
def signal_svg(tmp_path):
    """A signal CSV under a figure's name: readable as a record, writable as a picture."""
    t = np.arange(200) * 0.002
    return write_signal(tmp_path / "record.svg", t, -0.1 * np.exp(-t))


def test_plot_signal_refuses_to_overwrite_its_record(signal_svg, tmp_path, capsys):
    _refused(["plot", "signal", str(signal_svg), "-o", str(signal_svg)], capsys, signal_svg)
    # the same file by another spelling and by a hard link
    other = tmp_path / "sub"
    other.mkdir()
    _refused(["plot", "signal", str(signal_svg), "-o", str(other / ".." / "record.svg")], capsys, signal_svg)
    link = tmp_path / "link.svg"
    os.link(signal_svg, link)
    _refused(["plot", "signal", str(signal_svg), "-o", str(link)], capsys, signal_svg)


def test_plot_signal_refuses_to_overwrite_its_table(signal_svg, tmp_path, capsys):
    from minefinder.tables import available_default_tables, default_table_path

    if 2.5 not in available_default_tables():
        pytest.skip("no shipped Hertz table")
    table = tmp_path / "table.png"
    shutil.copyfile(default_table_path(2.5), table)
    _refused(["plot", "signal", str(signal_svg), "--estimate", "--table", str(table), "-o", str(table)], capsys,
             table)


def test_plot_table_refuses_to_overwrite_its_table(tmp_path, capsys):
    from minefinder.tables import available_default_tables, default_table_path

    if 2.5 not in available_default_tables():
        pytest.skip("no shipped Hertz table")
    table = tmp_path / "table.pdf"
    shutil.copyfile(default_table_path(2.5), table)
    _refused(["plot", "table", str(table), "-o", str(table)], capsys, table)


def test_plot_snapshots_refuses_to_overwrite_its_archive(tmp_path, capsys):
    snap = tmp_path / "snap.png"
    with open(snap, "wb") as fh:     # a snapshot archive under a picture's name
        np.savez(fh, t=np.arange(3.0), v=np.zeros((3, 10)))
    _refused(["plot", "snapshots", str(snap), "-o", str(snap)], capsys, snap)


def test_bench_results_refused_before_the_first_is_written(tmp_path):
    """A results directory where one output cannot be written (a link in its place) gets none of them."""
    from minefinder.base.errors import OutputError
    from minefinder.bench import write_results
    from minefinder.bench.runs import COLUMNS

    out = tmp_path / "results"
    out.mkdir()
    target = tmp_path / "precious.png"
    target.write_bytes(b"mine")
    (out / "accuracy_cost.png").symlink_to(target)
    summary = {"rows": [{c: "" for c in COLUMNS}]}
    with pytest.raises(OutputError):
        write_results(summary, out)
    assert sorted(p.name for p in out.iterdir()) == ["accuracy_cost.png"] and target.read_bytes() == b"mine"
