"""minefinder: pulse-echo detection of objects buried in a gravitationally compacted granular chain.

Layers, each importing only those below it: base (errors, atomic writes, validators, TOML) → physics (units,
materials, equilibrium) → scene → forward → echo, signal I/O → tables, table model → calibrate → inversion →
plotting → bench → cli. ``import minefinder`` loads none of them.
"""

__version__ = "0.1.0"
