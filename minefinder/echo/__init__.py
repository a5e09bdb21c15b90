"""Echo layer: the features of a surface record (leading extremum, lead time, echo window, first echo) and its
noise level.

The definitions live in :mod:`minefinder.echo.features` and :mod:`minefinder.echo.noise`.
"""

from .features import (BOTTOM_GUARD, POLARITY_NAMES, PREDICTED_ONSET_FRACTION, THRESHOLD_FRACTION, EchoFeatures,
                       echo_features, first_echo, lead_time, leading_extremum, parabolic_peak, predicted_bottom_onset,
                       search_end)
from .noise import MAD_TO_SIGMA, block_noise, mad_sigma, robust_sigma

__all__ = ["BOTTOM_GUARD", "POLARITY_NAMES", "PREDICTED_ONSET_FRACTION", "THRESHOLD_FRACTION", "EchoFeatures",
           "MAD_TO_SIGMA", "block_noise", "echo_features", "first_echo", "lead_time", "leading_extremum", "mad_sigma",
           "parabolic_peak", "predicted_bottom_onset", "robust_sigma", "search_end"]
