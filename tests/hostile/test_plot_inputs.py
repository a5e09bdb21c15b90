"""Absurd records given to the plot commands: one error line and exit 2, never a traceback."""

from __future__ import annotations

from minefinder.cli import run


def test_plot_signal_of_values_near_1e308_is_one_error_line(tmp_path, capsys):
    rec = tmp_path / "big.csv"
    rec.write_text("t,v\n0,-0.1\n1,1e308\n2,-1e308\n3,0.5\n")
    code = run(["plot", "signal", str(rec), "-o", str(tmp_path / "big.png")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("error: ") and "1e+308" in err[0]
    assert not (tmp_path / "big.png").exists()
