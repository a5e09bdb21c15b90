"""The SI bench experiment (steel beads, PTFE intruder) runs end to end in its quick mode."""

import importlib.util
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "steel_ptfe_si.py"


@pytest.mark.slow   # 12 s on an idle 2-core machine (a 1000-grain SI simulation and two estimates)
def test_steel_ptfe_si_quick(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("steel_ptfe_si", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(["--quick", "--out", str(tmp_path)])
    est = out["estimate"]
    lo, hi = est["depth_interval"]
    assert abs(est["depth"] - out["truth"]) < 0.5 and lo <= out["truth"] <= hi
    assert est["reflector"] == "light" and abs(est["mass_ratio"] - 0.282) < 0.03
    assert 0.13 < est["depth_m"] < 0.14                    # bead 137 of 1 mm beads, in metres
    # the mass-only shipped table cannot describe PTFE's soft contacts, and says so
    assert "model_mismatch" in out["shipped"]["warning_codes"]
    # its reading is wrong (heavy, 8 grains shallow): more than a note says so
    assert any(w["severity"] == "warning" for w in out["shipped"]["warnings"])
    assert (tmp_path / "steel.png").stat().st_size > 10_000
