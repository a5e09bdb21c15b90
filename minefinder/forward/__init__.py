"""The forward model: the chain's arrays and frequencies, the integrators, and the simulation of a scene.

* :mod:`~minefinder.forward.model` — :class:`ChainModel`, every per-grain array and frequency of a chain;
* :mod:`~minefinder.forward.solver` — what ``method = "auto"``, ``dt = "auto"`` and ``duration = "auto"``
  resolve to;
* :mod:`~minefinder.forward.result` — :class:`SimulationResult`;
* :mod:`~minefinder.forward.simulate` — :func:`simulate` and :func:`pristine_twin`;
* :mod:`~minefinder.forward.striker` — a striker scene's extra bodies in the kernel's column;
* :mod:`~minefinder.forward.sensor` — the instrument the record passes through (quantity, response, delay, gain);
* :mod:`~minefinder.forward._kernels` — the numba integrators, imported only when a simulation runs, so
  importing this package loads no numba.
"""

from .model import OPENING_FORCE_RATIO, ChainModel
from .result import SimulationResult
from .simulate import kernels_ready, pristine_twin, simulate
from .solver import (AUTO_ENVELOPE, AUTO_METHOD, AUTO_SAFETY, AUTO_SAFETY_OPENING, STABILITY_LIMIT, resolve_duration,
                     resolve_solver, tolerance_fraction)

__all__ = ["AUTO_ENVELOPE", "AUTO_METHOD", "AUTO_SAFETY", "AUTO_SAFETY_OPENING", "OPENING_FORCE_RATIO",
           "STABILITY_LIMIT",
           "ChainModel", "SimulationResult", "kernels_ready", "pristine_twin", "resolve_duration", "resolve_solver",
           "simulate", "tolerance_fraction"]
