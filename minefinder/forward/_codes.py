"""Plain integer codes shared by the numba kernels and the Python layer (importable without numba).

The kernels receive the integrator, the exponent mode and the resumable state as integers; the Python
layer needs the same numbers to build those arguments, without importing numba to get them.
"""

import numpy as np

#: Integrator codes (the ``method`` argument of :func:`minefinder.forward._kernels.advance`).
METHOD_VERLET = 0
METHOD_GEAR = 1
METHOD_SRKN = 2
METHOD_CODE = {"verlet": METHOD_VERLET, "gear3": METHOD_GEAR, "srkn4": METHOD_SRKN}

#: Force evaluations per step, by method code; the disturbance front advances at most one grain per evaluation.
EVALS_PER_STEP = np.array([1, 1, 6])

#: Exponent modes of the force law ``c·d**p``: a specialised loop for each of these ``p``; any other ``p``
#: takes :data:`MODE_GENERAL` (``d**p``, several times slower).
EXPONENT_MODES = {1.5: 0, 2.0: 1, 2.5: 2, 3.0: 3, 1.0: 4}
MODE_GENERAL = 5

#: Layout of the integer state vector that lets a run be advanced in chunks.
IS_STEP, IS_WFRONT, IS_WCONE, IS_NEXT_SAMPLE, IS_GRAIN_STEPS, IS_NEXT_SNAP, IS_LEN = 0, 1, 2, 3, 4, 5, 6

#: Contact damping laws (the ``law`` argument of :func:`minefinder.forward._kernels.advance`), by
#: ``chain.damping_law``.
LAW_DASHPOT = 0
LAW_VISCOELASTIC = 1
DAMPING_LAW_CODE = {"dashpot": LAW_DASHPOT, "viscoelastic": LAW_VISCOELASTIC}
