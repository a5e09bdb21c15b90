"""Deprecated import path, kept for one release: use :mod:`minefinder.base.errors`.

A re-export shim; importing it warns with a :class:`DeprecationWarning`.
"""

import warnings

from .base.errors import (CalibrationError, EstimateError, LimitError, MinefinderError, OutputError, SceneError,
                          SignalError, TableError)

__all__ = ["CalibrationError", "EstimateError", "LimitError", "MinefinderError", "OutputError", "SceneError",
           "SignalError", "TableError"]

warnings.warn("minefinder.errors is deprecated; import from minefinder.base.errors", DeprecationWarning, stacklevel=2)
