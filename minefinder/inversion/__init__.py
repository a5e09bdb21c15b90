"""The inversion: from a surface record to what is buried, how deep, with honest intervals."""

from .core import (  # noqa: F401
    AMPLITUDE_MODEL_ERROR,
    TIME_MODEL_ERROR,
    FALSE_ALARM,
    MISFIT_NOTE,
    WALL_MARGIN,
    Estimate,
    _robust_sigma,
    _threshold,
    _scan,
    _fit_features,
    _posterior,
    _quantiles,
    _load,
    estimate,
    estimate_from_features,
)
