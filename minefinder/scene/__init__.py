"""Scene layer: the scene schema (chain, layers, impurities, impulse, sensor, solver), its materials and disorder.

``from minefinder.scene import Scene, paper_scene`` is the public path; the definitions live in
:mod:`minefinder.scene.schema`, the source and the sensor (:class:`Impulse`, :class:`Sensor`,
:class:`SensorResponse`) in :mod:`minefinder.scene.probe`.
"""

from .chain import DAMPING_LAWS
from .layers import Layer
from .probe import SensorResponse
from .schema import (INTEGRATORS, METHODS, METHOD_ALIASES, UNIT_SYSTEMS, Chain, Impulse, Impurity, Scene, Sensor,
                     Solver, paper_scene)

__all__ = ["DAMPING_LAWS", "INTEGRATORS", "METHODS", "METHOD_ALIASES", "UNIT_SYSTEMS", "Chain", "Impulse",
           "Impurity", "Layer", "Scene", "Sensor", "SensorResponse", "Solver", "paper_scene"]
