"""The medium a coloured record is read in: the table's or the one its head wave fits, chosen by evidence under
the record's own noise model.

A sensor's coloured noise (1/f, AR) or drift makes the head wave a poor witness of the medium. Judged as white
noise (σ from first differences, far below a red noise's), every head wave "differs from every ordered medium":
the free fit chases the noise (a Hertz record under AR(0.97) noise of 2.4 % of vᵢ was fitted as n = 4,
s = 680, γ = 1, then refused with its impulse outside the table), and the medium is called disordered, whose
clutter test then drops a real echo. The record's noise model (:mod:`.noise_model`: drift + AR) says what the
head wave can tell. Both descriptions of the medium are judged on the record's first time unit
(:data:`~.headwave.HEAD_END`), its residual whitened by that AR model (independent samples, σ the model's
innovation):

* ``M0``, the table's medium: the estimate in it with the coloured noise model, ``vᵢ`` its one medium parameter;
* ``M1``, the fitted medium (:func:`~.medium_estimate.estimate_in_medium`'s reading): stiffness, damping,
  ``vᵢ`` (and the exponent when none was given).

When both report the same objects the fitted medium's reading stands (a disordered medium's scattering is
coloured too, and its clutter model says what it hides), with the floor the record's noise sets
(``noise_floor``), which holds in either medium. Otherwise, BIC: ``M1`` is kept when
``χ²(M0) − χ²(M1) > Δk·ln N`` (``N`` whitened samples, ``Δk`` the extra parameters),
else the table's medium is read, and each depth interval widened by the stiffness the head wave leaves open:
``σ_ln s`` of the table exponent's head-wave fit (correlation-inflated) combined with the prior
(:data:`~.medium_select.PRIOR_LOG_S`), through ``∂d/∂ln s``. A white record is read as before (one reading).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..base.errors import EstimateError
from ..base.stats import Z90
from ..io.signal import as_signal
from ..tables.model import table_model
from .codes import CodedWarning
from .headwave import HEAD_END
from .known_medium import load_estimate_table
from .medium_fit import fit_medium
from .medium_select import PRIOR_LOG_S
from .noise_model import record_noise_model, with_note
from .noise_prior import model_residual
from .result import widened_depths


def whitened_head_chi2(residual, t, nm) -> tuple[float, int]:
    """``(χ², N)`` of a residual's first time unit whitened by the noise model ``nm`` (``residual``, ``t``: shape
    (M,)); the filter's first ``p`` outputs, which need samples before the record, are left out."""
    r = np.asarray(residual, float)
    m = min(int(np.searchsorted(t, HEAD_END, side="right")), r.size)
    p = nm.ar.size - 1
    w = nm.whiten(r[:m])[p:]
    sigma = max(float(nm.innovation_sigma), 1e-300)
    return float(np.sum((w / sigma) ** 2)), int(w.size)


def evidence_prefers(chi2_simple: float, chi2_rich: float, extra: float, samples: int) -> bool:
    """The one BIC rule of the medium's choices: a richer description is kept when it lowers the whitened χ² by
    more than ``extra·ln N`` (``extra`` the parameters it adds, ``N`` the whitened samples); a near tie keeps the
    simpler one."""
    return chi2_simple - chi2_rich > extra * math.log(max(samples, 2))


def readings_agree(a, b) -> bool:
    """Whether two estimates report the same objects: as many, shallowest first, each depth inside the other's
    interval."""
    if len(a.echoes) != len(b.echoes):
        return False
    for x, y in zip(a.echoes, b.echoes):
        (xl, xh), (yl, yh) = x.depth_interval, y.depth_interval
        if not (xl <= y.depth <= xh or yl <= x.depth <= yh):
            return False
    return True


def read_coloured(signal, vi, fitted, table_reading, build, *, table=None, exponent=None):
    """The fitted medium's reading of a record, or, for a coloured record whose head wave does not establish
    another medium, the table medium's (see the module docstring).

    Parameters
    ----------
    signal : Signal or (t, v)
        The record (table program units, from the impulse).
    vi : float or None
        The told impulse.
    fitted : callable
        ``fitted()`` → the :class:`~.medium_estimate.MediumEstimate` of the fitted medium; may raise
        :class:`EstimateError`.
    table_reading : callable
        ``table_reading()`` → the estimate in the table's medium with the record's noise model (an Estimate).
    build : callable
        ``build(estimate, medium, clutter)`` → the MediumEstimate of the table medium's reading.
    table, exponent
        As for :func:`~minefinder.inversion.estimate`.

    Returns
    -------
    MediumEstimate
        ``fitted()``'s, or one holding the table medium's reading (``medium.stiffness_basis = "table"``, with the
        ``medium_unresolved`` note).
    """
    sig = as_signal(signal)
    found = record_noise_model(sig, vi, table=table)
    if found is None:
        return fitted()
    t, v, vi0, _, _, nm, _ = found
    try:
        res, failure = fitted(), None
    except EstimateError as e:
        res, failure = None, e
    est0 = table_reading()
    vd = v - nm.baseline
    r0 = model_residual(est0, vd) if est0 is not None else None
    if r0 is None:
        if failure is not None:
            raise failure
        return res
    if res is not None and readings_agree(res.estimate, est0):
        # the medium's choice changes nothing the record says; the floor its noise sets holds in either medium
        floors = [w for w in est0.warnings if getattr(w, "code", None) == "noise_floor"]
        if floors and "noise_floor" not in res.estimate.warning_codes:
            return replace(res, estimate=with_note(res.estimate, floors[0]))
        return res
    chi0, n = whitened_head_chi2(r0, t, nm)
    if res is not None:
        r1 = model_residual(res.estimate, vd - res.offset, res.medium.time_factor)
        chi1 = whitened_head_chi2(r1, t, nm)[0] if r1 is not None else math.inf
        extra = res.medium.head_parameters - 1 + (exponent is None and table is None)
        if evidence_prefers(chi0, chi1, extra, n):
            return res
    tab = load_estimate_table(table, 2.5 if exponent is None else exponent)
    head = fit_medium((t, vd), est0.vi or vi0, tab.exponent, table_scene=tab.base_scene)
    sigma = head.sigma_log_s
    sigma_post = 1.0 / math.sqrt(1.0 / PRIOR_LOG_S ** 2 + (1.0 / sigma ** 2 if sigma > 0 else math.inf))
    w = Z90 * sigma_post
    medium = replace(head, stiffness_scale=1.0, stiffness_scale_interval=(math.exp(-w), math.exp(w)),
                     sigma_log_s=sigma_post, stiffness_basis="table", head_wave_stiffness=head.stiffness_scale,
                     damping=0.0, damping_interval=(0.0, 0.0), warnings=(), message="")
    note = CodedWarning(
        f"under the record's coloured noise its head wave does not establish a medium other than the table's "
        f"(whitened chi2 {chi0:.4g} over {n} samples"
        + (f", {chi1:.4g} for the fitted medium" if res is not None else f"; the fitted medium failed: {failure}")
        + f"): read in the table's medium, the depth intervals carrying the stiffness the head wave leaves open "
        f"(sigma_ln s {sigma_post:.2g})", "medium_unresolved")
    est = widened_depths(est0, lambda d: w * abs(medium.depth_log_s(d)), table_model(tab).depth_in_metres)
    return build(with_note(est, note), medium, res.clutter if res is not None else None)
