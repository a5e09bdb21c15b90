"""Deprecated import path, kept for one release: use :mod:`minefinder.io`.

A re-export shim; importing it warns with a :class:`DeprecationWarning`.
"""

import warnings

from .io import (MIN_SAMPLES, UNIFORM_RTOL, UNITS, Signal, as_signal, read_signal, write_signal)

__all__ = ["MIN_SAMPLES", "UNIFORM_RTOL", "UNITS", "Signal", "as_signal", "read_signal", "write_signal"]

warnings.warn("minefinder.signal_io is deprecated; import from minefinder.io", DeprecationWarning, stacklevel=2)
