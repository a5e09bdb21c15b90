"""Echo layer: the features of a surface record (leading extremum, echo window, first echo).

The definitions live in :mod:`minefinder.echo.features`.
"""

from .features import (BOTTOM_GUARD, POLARITY_NAMES, PREDICTED_ONSET_FRACTION, THRESHOLD_FRACTION, EchoFeatures,
                       echo_features, first_echo, leading_extremum, predicted_bottom_onset, search_end)

__all__ = ["BOTTOM_GUARD", "POLARITY_NAMES", "PREDICTED_ONSET_FRACTION", "THRESHOLD_FRACTION", "EchoFeatures",
           "echo_features", "first_echo", "leading_extremum", "predicted_bottom_onset", "search_end"]
