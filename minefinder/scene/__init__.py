"""Scene layer: the scene schema (chain, layers, impurities, impulse, sensor, solver), its materials and disorder.

``from minefinder.scene import Scene, paper_scene`` is the public path; the definitions live in
:mod:`minefinder.scene.schema`.
"""

from .chain import DAMPING_LAWS
from .layers import Layer
from .schema import (INTEGRATORS, METHODS, METHOD_ALIASES, UNIT_SYSTEMS, Chain, Impulse, Impurity, Scene, Sensor,
                     Solver, paper_scene)

__all__ = ["DAMPING_LAWS", "INTEGRATORS", "METHODS", "METHOD_ALIASES", "UNIT_SYSTEMS", "Chain", "Impulse",
           "Impurity", "Layer", "Scene", "Sensor", "Solver", "paper_scene"]
