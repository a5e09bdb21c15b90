"""The inversion: from a surface record to what is buried, how deep, with honest intervals.

:func:`estimate` (a record in the table's units) and :func:`estimate_from_features` (an echo's features
measured elsewhere) return an :class:`Estimate`; :func:`estimate_record` and
:func:`estimate_record_from_features` do the same for a record in its own units and medium (SI, or another
medium of the table's contact exponent), as ``minefinder estimate`` does.
"""

from .detection import FALSE_ALARM
from .estimate import estimate, estimate_from_features
from .medium import RecordEstimate, RecordMapping, estimate_record, estimate_record_from_features
from .result import Estimate

__all__ = [
    "FALSE_ALARM",
    "Estimate",
    "RecordEstimate",
    "RecordMapping",
    "estimate",
    "estimate_from_features",
    "estimate_record",
    "estimate_record_from_features",
]
