"""Physics layer: unit systems, characteristic scales, materials and the static equilibrium of the chain."""
