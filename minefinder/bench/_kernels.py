"""The benchmark's own numba kernel: the floor of the simulator's speed (plain arrays in and out).

Imported only when a benchmark measures that floor, so ``import minefinder.bench`` loads no numba.
"""

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def sqrt_sweeps(x, out, sweeps):
    """``out[k] = sqrt(x[k])`` for every element, ``sweeps`` times over (``x`` and ``out`` shape (n,))."""
    # One exact sqrt per element per sweep: the least work a Hertz force pass does per contact.
    # Touching x[0] between sweeps keeps the compiler from hoisting the loop.
    n = x.shape[0]
    for _ in range(sweeps):
        for k in range(n):
            out[k] = np.sqrt(x[k])
        x[0] += 1e-300
    return out
