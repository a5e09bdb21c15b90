"""Deprecated import path, kept for one release: use :mod:`minefinder.io`.

A re-export shim; importing it warns with a :class:`DeprecationWarning`.
"""

import warnings

from .io import (IMPULSE_FRACTION, MIN_PRE_TRIGGER, TRIGGER_SNR, RecordInfo, read_record)

__all__ = ["IMPULSE_FRACTION", "MIN_PRE_TRIGGER", "TRIGGER_SNR", "RecordInfo", "read_record"]

warnings.warn("minefinder.records is deprecated; import from minefinder.io", DeprecationWarning, stacklevel=2)
