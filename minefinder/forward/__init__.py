"""The forward model: the chain's arrays and frequencies, the integrators, and the simulation of a scene."""

from .simulate import (AUTO_METHOD, AUTO_SAFETY, AUTO_SAFETY_OPENING, OPENING_FORCE_RATIO, STABILITY_LIMIT,
                       ChainModel, SimulationResult, pristine_twin, resolve_duration, resolve_solver, simulate)

__all__ = ["AUTO_METHOD", "AUTO_SAFETY", "AUTO_SAFETY_OPENING", "OPENING_FORCE_RATIO", "STABILITY_LIMIT",
           "ChainModel", "SimulationResult", "pristine_twin", "resolve_duration", "resolve_solver", "simulate"]
