"""Sub-sample location of a sampled extremum: the vertex of the parabola through three neighbouring samples.

The echo's leading peak, the inversion's lead time and the simulator's sub-step leading peaks all use
:func:`parabolic_vertex`.
"""

from __future__ import annotations

import numpy as np


def parabolic_vertex(y0, y1, y2, *, clip: float | None = 1.0, maxima_only: bool = False):
    """Vertex of the parabola through ``(-1, y0)``, ``(0, y1)``, ``(1, y2)`` (samples one step apart).

    Parameters
    ----------
    y0, y1, y2 : float or ndarray (broadcastable)
        The samples before, at and after the extremum.
    clip : float or None
        The offset is clipped to ``[-clip, clip]`` steps (None: not clipped).
    maxima_only : bool
        Refine only where the parabola opens downward (a maximum) and ``y0``, ``y2`` are finite; elsewhere
        the offset is 0 and the value ``y1``. Without it only a flat parabola (zero curvature) is left as is.

    Returns
    -------
    offset, value : float or ndarray
        The vertex's offset from the middle sample (in steps) and its value (the samples' unit); arrays of the
        broadcast shape, 0-d inputs give numpy scalars.
    """
    y0, y1, y2 = (np.asarray(y, dtype=float) for y in (y0, y1, y2))
    den = y0 - 2.0 * y1 + y2
    refine = (np.isfinite(y0) & np.isfinite(y2) & (den < 0)) if maxima_only else (den != 0.0)
    offset = np.zeros(np.broadcast(y0, y1, y2).shape)
    np.divide(0.5 * (y0 - y2), den, out=offset, where=refine)
    if clip is not None:
        offset = np.clip(offset, -clip, clip)
    with np.errstate(invalid="ignore"):
        value = np.where(refine, y1 - 0.25 * (y0 - y2) * offset, y1)
    return offset[()], value[()]
