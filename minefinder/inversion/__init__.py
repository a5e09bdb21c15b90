"""The inversion: from a surface record to what is buried, how deep, with honest intervals.

:func:`estimate` (a record in the table's units) and :func:`estimate_from_features` (an echo's features
measured elsewhere) return an :class:`Estimate`; :func:`estimate_record` and
:func:`estimate_record_from_features` do the same for a record in its own units and medium (SI, or another
medium of the table's contact exponent), as ``minefinder estimate`` does. :func:`estimate_in_medium`
(``estimate(..., medium="fit")``) first fits the record's medium (stiffness, damping, vᵢ) to its head wave and
estimates in it; ``minefinder estimate`` does so by default (``--medium fit``), while :func:`estimate` keeps
``medium=None``, the table's own medium.
"""

from .detection import FALSE_ALARM
from .estimate import estimate, estimate_from_features
from .medium import RecordEstimate, RecordMapping, estimate_record, estimate_record_from_features
from .medium_estimate import MediumEstimate, estimate_in_medium
from .medium_fit import MediumFit, fit_medium
from .refine import Refinement, refine, refine_record
from .result import Estimate

__all__ = [
    "FALSE_ALARM",
    "Estimate",
    "MediumEstimate",
    "MediumFit",
    "RecordEstimate",
    "RecordMapping",
    "Refinement",
    "estimate",
    "estimate_from_features",
    "estimate_in_medium",
    "estimate_record",
    "estimate_record_from_features",
    "fit_medium",
    "refine",
    "refine_record",
]
