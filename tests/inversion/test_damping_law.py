"""The damping law chosen by evidence in a fitted medium: a viscoelastic (Kuwabara–Kono) record is read with its
law and its η, a dashpot record keeps the dashpot, an undamped record gets no verdict."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from minefinder.forward.simulate import simulate
from minefinder.inversion import estimate_record
from minefinder.inversion.damping_law import DampingLawFit, choose_damping_law
from minefinder.inversion.medium_fit import fit_medium
from minefinder.scene import paper_scene
from minefinder.tables import load_default_table

VI = 0.1
#: η for a loss of the leading peak by mid-chain (grain 500 of the paper's chain, vᵢ = 0.1), as the forward
#: tests measure it (tests/forward/test_viscoelastic.py).
LOSS_BY_ETA = {0.3805: 0.02, 0.9897: 0.05, 2.094: 0.10, 4.709: 0.20, 8.109: 0.30}
GAMMA_5, GAMMA_20 = 0.19723, 0.94048     # dashpots of 5 % and 20 % leading-peak loss over 500 grains at vᵢ = 0.1
#: The fine step damped records are simulated at (the automatic step's damping is validated only undamped).
FINE = {"method": "srkn4", "dt": 5e-4}
MEDIUM_KEYS = {"stiffness_scale", "stiffness_scale_interval", "damping", "damping_interval", "exponent", "vi",
               "clutter_level", "fitted_window", "stiffness_basis"}
LAW_KEYS = {"damping_law", "damping_law_evidence", "damping_law_threshold", "dashpot_damping",
            "dashpot_damping_interval", "viscoelastic_damping", "viscoelastic_damping_interval"}


def eta_for_loss(loss: float) -> float:
    """η of a mid-chain leading-peak loss ``loss`` (log-linear between the measured ones)."""
    return float(np.exp(np.interp(loss, list(LOSS_BY_ETA.values()), np.log(list(LOSS_BY_ETA)))))


@pytest.fixture(scope="module")
def tab():
    return load_default_table(2.5)


def _head(law: str, damping: float, **chain):
    sc = paper_scene(depth=None, velocity=VI, damping=damping, damping_law=law, **chain)
    r = simulate(sc.with_(sensor={"duration": 1.2}, solver=FINE if damping else {}))
    return r.t, r.v


def _chosen(tab, t, v):
    return choose_damping_law(fit_medium((t, v), VI, 2.5, table_scene=tab.base_scene), t, v)


@pytest.mark.parametrize("loss", [0.02, 0.30])
def test_a_viscoelastic_head_wave_is_read_with_its_law(tab, loss):
    """The dashpot fits a viscoelastic head wave only roughly (residual 1e-5–2e-4·vᵢ); η is fitted inside its
    interval and the law chosen far beyond the threshold. Without the choice the medium is a dashpot's."""
    eta = eta_for_loss(loss)
    t, v = _head("viscoelastic", eta)
    fit = _chosen(tab, t, v)
    assert isinstance(fit, DampingLawFit) and fit.damping_law == "viscoelastic"
    assert fit.damping_law_evidence > 10 * fit.damping_law_threshold > 0
    lo, hi = fit.viscoelastic_damping_interval
    assert lo <= eta <= hi and fit.damping == fit.viscoelastic_damping
    assert fit.stiffness_scale_interval[0] <= 1.0 <= fit.stiffness_scale_interval[1]
    assert fit.dashpot_damping < fit.damping          # γ ≈ η·√δ at the head's overlaps, δ << 1
    d = fit.to_dict()
    assert set(d) == MEDIUM_KEYS | LAW_KEYS and d["damping_law"] == "viscoelastic" and d["damping"] == fit.damping
    for sc in (fit.scene(), fit.mapped_scene()):
        assert sc.chain.damping_law == "viscoelastic" and sc.chain.damping > 0


@pytest.mark.parametrize("gamma", [GAMMA_5, GAMMA_20])
def test_a_dashpot_head_wave_keeps_the_dashpot(tab, gamma):
    t, v = _head("dashpot", gamma)
    fit = _chosen(tab, t, v)
    assert fit.damping_law == "dashpot" and fit.damping_law_evidence < 0
    assert fit.damping == fit.dashpot_damping and fit.damping_interval[0] <= gamma <= fit.damping_interval[1]
    assert fit.mapped_scene().chain.damping_law == "dashpot"


@pytest.mark.parametrize("law, coef, sigma", [("viscoelastic", eta_for_loss(0.02), 1e-3), ("dashpot", GAMMA_5, 3e-3)])
def test_a_near_tie_keeps_the_dashpot(tab, law, coef, sigma):
    """White noise of σ per vᵢ hides the laws' difference (evidence 0.5 and 0.06 against a threshold of 6.1,
    noise ``default_rng(5)``): the dashpot stays, the evidence is reported, and no warning is added."""
    t, v = _head(law, coef)
    v = v + np.random.default_rng(5).normal(0.0, sigma * VI, v.size)
    fit = _chosen(tab, t, v)
    assert fit.damping_law == "dashpot" and abs(fit.damping_law_evidence) < fit.damping_law_threshold
    assert fit.damping == fit.dashpot_damping and fit.warnings == ()


def test_an_undamped_head_wave_gets_no_verdict(tab):
    """Both laws are the elastic chain there: nothing is weighed and the medium block is today's."""
    t, v = _head("dashpot", 0.0, contact_coefficient=5657 * 1.2)
    fit = fit_medium((t, v), VI, 2.5, table_scene=tab.base_scene)
    assert not fit.damped and choose_damping_law(fit, t, v) is fit
    assert set(fit.to_dict()) == MEDIUM_KEYS


def test_the_mapped_viscoelastic_medium_is_the_similarity_image(tab):
    """A medium s times stiffer seen on the table's grid (``t·f``, ``v·f``, overlaps ``f²``) has η/f², not the
    dashpot's γ/f: the record and the mapped scene's simulation agree to the integrator's error."""
    t, v = _head("viscoelastic", 4.0, contact_coefficient=5657 * 1.6)
    fit = replace(_chosen(tab, t, v), stiffness_scale=1.6, damping=4.0, vi=VI)
    assert fit.damping_law == "viscoelastic"
    f, ds, dur = fit.time_factor, 0.004, 3.0
    rec = simulate(fit.scene(duration=dur, sample_interval=ds).with_(chain={"grains": 200}))
    mapped = simulate(fit.mapped_scene().with_(chain={"grains": 200}, solver=FINE,
                                               sensor={"duration": dur * f, "sample_interval": ds * f}))
    n = min(rec.v.size, mapped.v.size)
    undamped = simulate(fit.mapped_scene().with_(chain={"grains": 200, "damping": 0.0},
                                                 sensor={"duration": dur * f, "sample_interval": ds * f}))
    loss = np.abs(undamped.v[:n] - mapped.v[:n]).max()
    assert np.abs(rec.v[:n] * f - mapped.v[:n]).max() < 1e-4 * loss, loss


# The family: records of the paper's chain (N = 1000) with one object, read as ``minefinder estimate`` reads them.
GRAINS = 1000


def _record(law: str, k: int):
    """Record ``k`` of a law's family: ``(t, v, truth)``, drawn from ``default_rng(2200 + k)`` (viscoelastic:
    a mid-chain loss U(2 %, 30 %); dashpot: γ between a 5 % and 20 % loss over 500 grains; none: undamped), an
    object of mass 0.5 or 2 (alternating) at a depth U{50, …, N − 30}."""
    rng = np.random.default_rng(2200 + k + {"viscoelastic": 0, "dashpot": 100, "none": 200}[law])
    depth = int(rng.integers(50, GRAINS - 30 + 1))
    mass = (0.5, 2.0)[k % 2]
    if law == "viscoelastic":
        loss = float(rng.uniform(0.02, 0.30))
        coef = eta_for_loss(loss)
    else:
        loss, coef = None, float(rng.uniform(GAMMA_5, GAMMA_20)) if law == "dashpot" else 0.0
    sc = paper_scene(depth=depth, velocity=VI, damping=coef, damping_law="dashpot" if law == "none" else law)
    sc = replace(sc, impurities=(replace(sc.impurities[0], mass=mass),))
    r = simulate(sc.with_(solver=FINE) if coef else sc)
    return r.t, r.v, dict(law=law, depth=depth, mass=mass, loss=loss, damping=coef)


#: Record 5 (a heavy object at 890, 110 grains above the wall, 22 % loss) is read right (890.17 [885.17, 895.17],
#: law viscoelastic) but with objects beyond the bottom (1000.94, 1006.94; fit_unconverged, ~460 s CPU): a
#: near-bottom limit of damped media, not of the law: the dashpot's record of a 20 % loss (γ = 0.9) with the
#: same object reads 889.88 and 1002.1 the same way.
NEAR_BOTTOM = pytest.mark.xfail(strict=True, reason="a heavy object 110 grains above the wall of a strongly damped "
                                "chain: the bottom's echo is fitted as objects beyond it (the dashpot's too)")
FAMILY = [("viscoelastic", k) if k != 5 else pytest.param("viscoelastic", k, marks=NEAR_BOTTOM) for k in range(8)] \
    + [("dashpot", k) for k in range(4)] + [("none", k) for k in range(2)]


@pytest.mark.slow
@pytest.mark.parametrize("law, k", FAMILY)
def test_family_reads_each_object_with_the_record_law(law, k):
    t, v, truth = _record(law, k)
    est = estimate_record((t, v), VI, medium_model="fit").estimate
    med = est.medium
    assert len(est.echoes) == 1, (truth, [(e.depth, e.mass_ratio) for e in est.echoes])
    e = est.echoes[0]
    assert abs(e.depth - truth["depth"]) <= 1.0 and e.depth_interval[0] <= truth["depth"] <= e.depth_interval[1], \
        (truth, e.depth, e.depth_interval)
    assert (e.mass_ratio > 1) == (truth["mass"] > 1)
    if law == "none":
        assert set(med) == MEDIUM_KEYS              # no law weighed: the block is today's
        return
    assert med["damping_law"] == law, (truth, med)
    lo, hi = med["damping_interval"]
    assert lo <= truth["damping"] <= hi, (truth, med)
    assert math.isfinite(med["damping_law_evidence"])


@pytest.mark.slow
def test_the_refinement_keeps_the_viscoelastic_law():
    """The full-waveform refinement starts from the estimate's medium block: ``damping`` is η there, refined with
    its own law (read as a dashpot's γ it would start 20× too lossy)."""
    from minefinder.inversion import refine_record

    t, v, truth = _record("viscoelastic", 3)
    ref = refine_record(estimate_record((t, v), VI, medium_model="fit"))
    assert ref.converged and abs(ref.depths[0] - truth["depth"]) <= 1.0
    assert ref.damping_interval[0] <= truth["damping"] <= ref.damping_interval[1], (ref.damping, truth)


def test_cli_json_reports_the_law(tmp_path, capsys):
    """``minefinder estimate --json`` of a 300-grain viscoelastic record (η = 3, object at 150): the medium block
    gains the law, its evidence and both coefficients, and the object is read with the law."""
    import json

    from minefinder.cli import run
    from minefinder.io import write_signal

    sc = paper_scene(depth=150, velocity=VI, damping=3.0, damping_law="viscoelastic", grains=300)
    r = simulate(sc.with_(solver=FINE))
    write_signal(tmp_path / "visco.csv", r.t, r.v)
    assert run(["estimate", str(tmp_path / "visco.csv"), "--vi", str(VI), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    med = out["medium"]
    assert set(med) == MEDIUM_KEYS | LAW_KEYS and med["damping_law"] == "viscoelastic"
    assert med["damping_law_evidence"] > med["damping_law_threshold"]
    assert med["viscoelastic_damping_interval"][0] <= 3.0 <= med["viscoelastic_damping_interval"][1]
    lo, hi = out["depth_interval"]
    assert abs(out["depth"] - 150) <= 1 and lo <= 150 <= hi
