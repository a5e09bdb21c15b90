"""The first release's import path of the simulator: ``from minefinder.simulate import simulate``.

Everything is defined in :mod:`minefinder.forward`; this module re-exports its public names.
"""

from .forward import (AUTO_METHOD, AUTO_SAFETY, AUTO_SAFETY_OPENING, OPENING_FORCE_RATIO, STABILITY_LIMIT,
                      ChainModel, SimulationResult, pristine_twin, resolve_duration, resolve_solver, simulate)

__all__ = ["AUTO_METHOD", "AUTO_SAFETY", "AUTO_SAFETY_OPENING", "OPENING_FORCE_RATIO", "STABILITY_LIMIT",
           "ChainModel", "SimulationResult", "pristine_twin", "resolve_duration", "resolve_solver", "simulate"]
