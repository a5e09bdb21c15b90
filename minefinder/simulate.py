"""Deprecated import path, kept for one release: use :mod:`minefinder.forward`.

A re-export shim: everything is defined in :mod:`minefinder.forward` (:class:`ChainModel` in
``forward/model.py``, solver resolution in ``forward/solver.py``, :class:`SimulationResult` in
``forward/result.py``, :func:`simulate` and :func:`pristine_twin` in ``forward/simulate.py``). Like the
package, importing it loads no numba; it warns with a :class:`DeprecationWarning`.
"""

import warnings

from .forward import (AUTO_METHOD, AUTO_SAFETY, AUTO_SAFETY_OPENING, OPENING_FORCE_RATIO, STABILITY_LIMIT,
                      ChainModel, SimulationResult, pristine_twin, resolve_duration, resolve_solver, simulate)

__all__ = ["AUTO_METHOD", "AUTO_SAFETY", "AUTO_SAFETY_OPENING", "OPENING_FORCE_RATIO", "STABILITY_LIMIT",
           "ChainModel", "SimulationResult", "pristine_twin", "resolve_duration", "resolve_solver", "simulate"]

warnings.warn("minefinder.simulate is deprecated; import from minefinder.forward", DeprecationWarning, stacklevel=2)
