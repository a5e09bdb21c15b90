"""A fitted medium that leaves an object's echo unexplained: refine on the waveform and adopt what explains it.

The medium fit sees only the head wave. Under noise its stiffness scale can be off by a couple of its own
standard deviations; the depths read in that medium then carry an interval that misses the truth, and the
echo itself shows it: the fitted object leaves a significant residual beside its echo. The echo holds
information on the medium that the head wave lacks, so the record is then refined jointly on the head wave
and the echoes (:func:`~minefinder.inversion.refine.refine_record`), and the refined depths, masses and
intervals replace the first reading only when the refinement converged and explains the echoes' window.
Otherwise the first reading stays, with its warning.

Each ``result`` here is a :class:`~.medium.RecordEstimate` (not imported: :mod:`.medium` imports this module).
"""

from __future__ import annotations

from dataclasses import replace

from ..base.errors import EstimateError
from ..tables.model import table_model
from .refine import Refinement, refine_record
from .result import CodedWarning, warning_code

#: Largest reduced χ² in the echoes' window for a refinement to count as explaining the record.
EXPLAINED_RCHI2 = 3.0


def unexplained_near_objects(result) -> bool:
    """Whether ``result`` found objects and a significant residual remains beside one of them."""
    est = result.estimate
    return bool(est.echoes) and any(warning_code(w) == "residual_near_object" for w in est.warnings)


def explains(ref: Refinement | None, n_objects: int) -> bool:
    """A converged refinement of ``n_objects`` objects, with intervals, whose echoes' misfit is noise-like."""
    return (ref is not None and ref.converged and ref.depth_intervals is not None
            and len(ref.depths) == n_objects and ref.rchi2_echoes <= EXPLAINED_RCHI2)


def adopt(result, ref: Refinement):
    """``result`` with every object's depth, mass and their intervals taken from ``ref``.

    The residual warnings the refinement explains become a note; the refinement is kept in
    ``RecordEstimate.refinement`` and in the record's ``refinement`` block. The posterior grid of the first
    reading no longer applies and is dropped.
    """
    est = result.estimate
    model = table_model(result.table)
    echoes = []
    for e, d, div, m, miv in zip(est.echoes, ref.depths, ref.depth_intervals, ref.mass_ratios,
                                 ref.mass_ratio_intervals):
        echoes.append(replace(e, depth=float(d), depth_interval=tuple(map(float, div)),
                              depth_m=float(model.depth_in_metres(d)), mass_ratio=float(m),
                              mass_ratio_interval=tuple(map(float, miv)), reflector="heavy" if m > 1 else "light"))
    first = echoes[0]
    note = (f"the fitted medium left a significant echo beside an object; depths and masses come from the joint "
            f"refinement of the objects and the medium on the waveform (reduced chi2 {ref.rchi2_echoes:.2f} in "
            f"the echoes' window, stiffness scale {ref.stiffness_scale:.5f})")
    # the residual is explained now; a warning about an object follows it to its refined depth
    moved = {e.depth: n.depth for e, n in zip(est.echoes, echoes)}
    kept = tuple(CodedWarning(w, w.code, depth=moved.get(w.depth, w.depth)) for w in est.warnings
                 if warning_code(w) != "residual_near_object")
    new = replace(est, echoes=tuple(echoes), depth=first.depth, depth_interval=first.depth_interval,
                  depth_m=first.depth_m,
                  depth_m_interval=tuple(float(model.depth_in_metres(x)) for x in first.depth_interval),
                  mass_ratio=first.mass_ratio, mass_ratio_interval=first.mass_ratio_interval,
                  reflector=first.reflector, polarity=1 if first.mass_ratio > 1 else -1,
                  warnings=kept, warning_codes=tuple(c for c in est.warning_codes if c != "residual_near_object"),
                  notes=tuple(est.notes) + (note,), posterior_depth=None, posterior_pdf=None)
    record = result.mapping.from_table(new.to_dict())
    record["refinement"] = ref.to_dict()
    return replace(result, estimate=new, record=record, refinement=ref)


def refine_if_unexplained(result, *, noise: float | None = None):
    """:func:`adopt` the refinement of ``result`` when a residual beside an object calls for it and the
    refinement explains the record; ``result`` unchanged otherwise (``noise``: σ in the record's units)."""
    if not unexplained_near_objects(result) or result.t is None:
        return result
    try:
        ref = refine_record(result, noise=noise)
    except EstimateError:        # a record the refinement cannot model: the first reading stays, with its warning
        return result
    return adopt(result, ref) if explains(ref, len(result.estimate.echoes)) else result
