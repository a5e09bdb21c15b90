"""The chain's damping law, chosen by evidence from the head wave: a dashpot or Kuwabara–Kono's viscoelastic law.

Two laws of contact loss are modelled (``chain.damping_law``): the dashpot, ``γ·dδ/dt``, and the viscoelastic
law of Kuwabara & Kono (1987) (Brilliantov et al. 1996), ``η·√δ·dδ/dt`` with the total force kept ``≥ 0``: how
real beads dissipate, the loss growing with the overlap. :func:`~.medium_fit.fit_medium` fits the dashpot
with the stiffness and ``vᵢ``. When the head wave establishes a loss (:attr:`~.medium_fit.MediumFit.damped`),
:func:`choose_damping_law` fits the viscoelastic law's ``η`` the same way (the simulator in the loop, the
same head-wave span, started from the dashpot's medium) and weighs the two by the medium's one evidence rule
(:func:`~.medium_evidence.evidence_prefers`):

* both fits' residuals on the common head-wave samples are whitened by one σ, the better fit's residual σ
  (or the record's white noise or a given one, if larger) with the model-error floor
  :data:`~.medium_fit.MODEL_ERROR`·vᵢ; a correlated residual (a smooth model error) counts as
  ``N / inflation`` independent samples (the better fit's inflation ``1 + 2Σρ``), its χ² shrunk by the same;
* the viscoelastic law is kept when it lowers that χ² by more than :data:`LAW_PARAMETERS`·ln N (the law is
  charged as one more parameter: both have one coefficient); a near tie keeps the dashpot, and says nothing.

An undamped record is not weighed (both laws are then the elastic chain). The result is a
:class:`DampingLawFit`: the chosen law's medium (its stiffness, ``vᵢ`` and coefficient; ``damping`` is that
law's coefficient, as ``chain.damping`` is in a scene), with both coefficients and the evidence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .headwave import HEAD_GRAINS
from .medium_evidence import evidence_prefers
from .medium_fit import MODEL_ERROR, MediumFit, fit_medium

#: The laws, as ``chain.damping_law`` names them; the first is the default and the near tie's choice.
DAMPING_LAWS = ("dashpot", "viscoelastic")
#: Parameters the viscoelastic law is charged in the evidence rule against the dashpot (same count, one choice).
LAW_PARAMETERS = 1


@dataclass(frozen=True)
class DampingLawFit(MediumFit):
    """A damped medium's fit with its damping law chosen by evidence (:func:`choose_damping_law`).

    The law is the one of ``table_scene.chain.damping_law`` (every scene of the fit is simulated with it);
    ``damping``, ``damping_interval`` and ``sigma_damping`` are its coefficient's.

    Attributes
    ----------
    damping_law_evidence : float
        ``χ²(dashpot) − χ²(viscoelastic)`` on the whitened head wave (> 0 favours the viscoelastic law).
    damping_law_threshold : float
        :data:`LAW_PARAMETERS`·ln N: the evidence the viscoelastic law had to exceed.
    dashpot_damping, dashpot_damping_interval : float, (float, float)
        The dashpot's γ (force per overlap rate), 90 % interval.
    viscoelastic_damping, viscoelastic_damping_interval : float, (float, float)
        The viscoelastic law's η (force per overlap rate per √overlap), 90 % interval.
    """

    damping_law_evidence: float = 0.0
    damping_law_threshold: float = 0.0
    dashpot_damping: float = 0.0
    dashpot_damping_interval: tuple = (0.0, 0.0)
    viscoelastic_damping: float = 0.0
    viscoelastic_damping_interval: tuple = (0.0, 0.0)

    @property
    def damping_law(self) -> str:
        """The law the record is read with: ``"dashpot"`` or ``"viscoelastic"``."""
        return self.table_scene.chain.damping_law

    def to_dict(self) -> dict:
        """The ``medium`` block, with ``damping_law``, its evidence and threshold, and both laws' coefficients."""
        return {**super().to_dict(), "damping_law": self.damping_law,
                "damping_law_evidence": self.damping_law_evidence, "damping_law_threshold": self.damping_law_threshold,
                "dashpot_damping": self.dashpot_damping,
                "dashpot_damping_interval": list(self.dashpot_damping_interval),
                "viscoelastic_damping": self.viscoelastic_damping,
                "viscoelastic_damping_interval": list(self.viscoelastic_damping_interval)}

    def summary(self) -> str:
        """The medium's line, with the damping law and its evidence."""
        return (f"{super().summary()}; damping law {self.damping_law} (evidence {self.damping_law_evidence:.3g}, "
                f"threshold {self.damping_law_threshold:.3g})")


def _head_residual(fit: MediumFit, t, v, m: int) -> np.ndarray:
    """The fitted medium's head wave minus the record on samples ``1 .. m−1`` (shape (m−1,)): a
    :data:`~.headwave.HEAD_GRAINS`-grain chain, as the fit simulates it (``v(0) = −vᵢ`` is the convention)."""
    from ..forward.simulate import simulate

    ds = float(t[1] - t[0])
    sc = fit.scene(duration=(m - 1) * ds, sample_interval=ds)
    sc = replace(sc, chain=replace(sc.chain, grains=min(HEAD_GRAINS, sc.chain.grains)))
    return simulate(sc).v[1:m] - np.asarray(v, float)[1:m]


def choose_damping_law(fit: MediumFit, t, v, noise: float | None = None) -> MediumFit:
    """The damping law a damped record is read with (see the module docstring).

    Parameters
    ----------
    fit : MediumFit
        The dashpot's head-wave fit (:func:`~.medium_fit.fit_medium`).
    t, v : ndarray, shape (M,)
        The record it was fitted to (the table's program units, from the impulse, its baseline removed).
    noise : float, optional
        A given white-noise σ (velocity units), as the fit took it.

    Returns
    -------
    MediumFit
        ``fit`` itself when it establishes no loss (or another law is already its own); else a
        :class:`DampingLawFit` of the chosen law.
    """
    if not fit.damped or fit.table_scene.chain.damping_law != DAMPING_LAWS[0]:
        return fit
    ch = fit.table_scene.chain
    visco_scene = replace(fit.table_scene, chain=replace(ch, damping_law=DAMPING_LAWS[1]))
    visco = fit_medium((t, v), fit.vi, fit.exponent, table_scene=visco_scene, noise=noise, start=fit)
    m = min(fit.head_samples, visco.head_samples) + 1
    r_dash, r_visco = _head_residual(fit, t, v, m), _head_residual(visco, t, v, m)
    best_fit, best_r = (visco, r_visco) if r_visco @ r_visco < r_dash @ r_dash else (fit, r_dash)
    white = max(float(noise or 0.0), fit.white_noise)
    sigma2 = max(float(best_r @ best_r) / max(best_r.size - fit.head_parameters, 1), white ** 2) \
        + (MODEL_ERROR * fit.vi) ** 2
    inflation = max(best_fit.inflation, 1.0)
    chi2_dash, chi2_visco = (float(r @ r) / sigma2 / inflation for r in (r_dash, r_visco))
    samples = best_r.size / inflation
    viscoelastic = visco.damped and evidence_prefers(chi2_dash, chi2_visco, LAW_PARAMETERS, samples)
    chosen = visco if viscoelastic else fit
    base = {f.name: getattr(chosen, f.name) for f in fields(MediumFit)}
    base.update(n_evaluations=fit.n_evaluations + visco.n_evaluations, wall_time=fit.wall_time + visco.wall_time)
    return DampingLawFit(**base, damping_law_evidence=chi2_dash - chi2_visco,
                         damping_law_threshold=LAW_PARAMETERS * math.log(max(samples, 2)),
                         dashpot_damping=fit.damping, dashpot_damping_interval=fit.damping_interval,
                         viscoelastic_damping=visco.damping, viscoelastic_damping_interval=visco.damping_interval)
