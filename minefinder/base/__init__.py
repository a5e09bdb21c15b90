"""Base layer: typed errors, validators, atomic writes, resource limits, TOML and shared statistics.

Imports nothing else of minefinder; every other layer may import it.
"""
