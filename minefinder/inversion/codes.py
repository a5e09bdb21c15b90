"""The warnings an estimate carries: :data:`WARNING_CODES`, each code's severity and meaning, and
:class:`CodedWarning`, a warning's words with its code.

Severity comes from this one table, keyed by code: a warning is created with its words and its code only.
"""

from __future__ import annotations

from typing import NamedTuple


class WarningKind(NamedTuple):
    """What a warning code means and how much it weighs."""

    #: ``"warning"``: a reported number (or the absence of one) may be wrong; ``"note"``: the answer stands as
    #: reported, and this says how it was obtained or where it is limited (a widened interval is still honest).
    severity: str
    meaning: str


#: The two severities, lowest first.
WARNING_SEVERITIES = ("note", "warning")

#: Every warning an estimate can carry, by code: its severity and what it says. The severity of a warning is
#: its code's, here and nowhere else (a warning is created with its code only). An estimate's JSON gives each
#: warning's code, severity and words; code and tests act on the code, never on the words.
WARNING_CODES = {
    # the given values and the medium
    "vi_replaced": WarningKind("warning", "a given vi is contradicted by the head wave beyond its uncertainty; "
                                          "the fitted one was used"),
    "exponent_replaced": WarningKind("warning", "a given contact exponent is contradicted by the head wave, which "
                                                "another exponent fits clearly better; that one was used"),
    "noise_contradicted": WarningKind("warning", "a given noise σ is contradicted by the white noise of the "
                                                 "record's residual; the measured one was used"),
    "noise_coloured": WarningKind("note", "the record's noise is coloured or its baseline drifts: the drift was "
                                          "removed and detection and intervals use the echo band's noise"),
    "medium_unresolved": WarningKind("note", "under the record's coloured noise the head wave does not establish "
                                             "a medium other than the table's (evidence): read in the table's "
                                             "medium, the depth intervals carrying the stiffness left open"),
    "noise_floor": WarningKind("warning", "under the record's coloured noise the echo of a light object (mass "
                                          "0.5) from part of the searched depths falls below the detection "
                                          "threshold: such objects may be missed"),
    "head_wave_misfit": WarningKind("warning", "the head wave fits worse than the noise allows: the medium may "
                                               "differ from the table's"),
    "medium_disordered": WarningKind("note", "the head wave differs from every modelled ordered medium: the "
                                             "medium is read as disordered and the depth intervals carry its "
                                             "spread"),
    "source_unresolved": WarningKind("warning", "the record's head wave does not resolve its source (a striker's "
                                                "mass): the objects are read with the fitted source, which may be "
                                                "wrong"),
    "sensor_unresolved": WarningKind("warning", "the record's head wave does not resolve its sensor's low-pass "
                                                "cutoff: the objects are read through the fitted sensor, which may "
                                                "be wrong"),
    "sensor_gain_in_vi": WarningKind("warning", "the sensor's gain and the kick's vi scale the head wave alike and "
                                                "no vi was given: the gain is taken as 1 and the fitted vi carries "
                                                "it; the objects' depths and masses assume it (their intervals do "
                                                "not hold a gain other than 1)"),
    "table_stiffness": WarningKind("note", "the head wave's stiffness is consistent with the table's: the record "
                                           "is read with the table's stiffness, the intervals carry the spread"),
    # what was searched
    "nothing_searched": WarningKind("warning", "the record ends before an echo from the shallowest searchable "
                                               "depth could arrive: nothing was searched"),
    "search_limited": WarningKind("note", "objects deeper than the searched range cannot be seen in this record "
                                          "(the range is in searched_depths)"),
    "clutter_floor": WarningKind("note", "a detection floor: echoes weaker than a stated level are hidden by the "
                                         "medium's own scattering"),
    "objects_limit": WarningKind("warning", "the search stopped at its largest number of objects with significant "
                                            "echoes left"),
    # the bottom
    "bottom_not_modelled": WarningKind("warning", "no bottom-echo data ship for the table's medium: the bottom "
                                                  "was not searched, and an echo from it would be fitted as an "
                                                  "object"),
    "bottom_unresolved": WarningKind("warning", "a wall alone does not explain the bottom's echo: the bottom and "
                                                "objects just above it could not be separated"),
    "bottom_or_object": WarningKind("warning", "an echo taken for the bottom is fitted about as well by an object"),
    "interface_suspected": WarningKind("warning", "an echo fitted as an object is fitted about as well by an "
                                                  "interface (a change of grain mass and stiffness below a grain)"),
    "object_below_bottom": WarningKind("warning", "an echo first fitted as an object lies below the bottom found "
                                                  "later: it was dropped"),
    # each object's fit
    "residual_near_object": WarningKind("warning", "a significant echo remains next to an object already fitted "
                                                   "(objects closer than their echoes' length are reported as "
                                                   "one)"),
    "model_mismatch": WarningKind("note", "the record differs from the table's model near an echo (by more than "
                                          "its noise, as another integrator's or a real medium's does): its "
                                          "intervals were widened"),
    "fit_unconverged": WarningKind("warning", "an object's fit had not fully converged"),
    "fit_singular": WarningKind("warning", "an object's fit does not constrain its depth and mass (singular "
                                           "normal equations): its intervals are nominal"),
    "depth_unexplained": WarningKind("warning", "the model misses an object's echo by far more than the noise: "
                                                "its depth is known only to within the unexplained echo"),
    "mass_unconstrained": WarningKind("note", "the record does not constrain an object's mass: its interval is "
                                              "unbounded"),
    "mass_off_grid": WarningKind("note", "an object's mass ratio lies outside the table's grid (simulated, but "
                                         "not calibrated there)"),
    "stiffness_unresolved": WarningKind("note", "the record does not resolve an object's contact stiffness (its "
                                                "interval is wide, or spans the host's while the fit moved off it, "
                                                "or a shaped fit did not beat the table's): its depth stands"),
    "length_unresolved": WarningKind("note", "the record does not resolve an object's length in grains: several "
                                             "lengths fit about as well, traded against its mass and stiffness"),
    "count_fitted": WarningKind("note", "an echo is explained by an object of another grain count than the "
                                        "table's (its depth is that object's shallowest grain)"),
    # candidates judged against the medium's own clutter (a fitted medium), not reported as objects
    "echo_on_shoulder": WarningKind("note", "a weak fit on the shoulder of a far stronger echo is that echo's "
                                            "shape differing from the model's: not reported as an object"),
    "echo_in_clutter": WarningKind("note", "an echo-like residual lies within the medium's own clutter: not "
                                           "reported as an object"),
    "echo_below_floor": WarningKind("note", "a fit's echo is weaker than the medium's scattering lets through at "
                                            "its depth: not reported as an object"),
    # estimates read back
    "uncoded": WarningKind("warning", "a warning read from an estimate written before warnings carried codes "
                                      "(or given without one): its kind is unknown"),
}


class CodedWarning(str):
    """A warning's words (for people) with its code in :data:`WARNING_CODES` (for code, which acts on it).

    A ``str``, so it prints, joins and serialises as the words; ``code`` and ``depth`` survive copies and
    pickling. An unknown code is refused: no warning exists without one.

    Parameters
    ----------
    message : str
        The words.
    code : str
        A key of :data:`WARNING_CODES`; the severity is that code's.
    depth : float, optional
        Depth (grains) of the object the warning concerns, if one; an estimate's JSON gives it as ``echo``,
        the index of that object in ``echoes`` (null when it is not among them).
    """

    def __new__(cls, message: str, code: str, *, depth: float | None = None):
        if code not in WARNING_CODES:
            raise ValueError(f"unknown warning code {code!r}")
        self = super().__new__(cls, message)
        self.code = code
        self.depth = None if depth is None else float(depth)
        return self

    @property
    def severity(self) -> str:
        """``"warning"`` or ``"note"``: the code's (see :class:`WarningKind`)."""
        return WARNING_CODES[self.code].severity

    def __reduce__(self):
        return (_coded_warning, (str(self), self.code, self.depth))


def _coded_warning(message, code, depth):
    return CodedWarning(message, code, depth=depth)


def coded(warning) -> CodedWarning:
    """``warning`` as a :class:`CodedWarning`: itself, or a plain string as one of code ``"uncoded"``; anything
    else (None, a number) is a TypeError, never a warning reading "None"."""
    if isinstance(warning, CodedWarning):
        return warning
    if not isinstance(warning, str):
        raise TypeError(f"a warning is a string, not {type(warning).__name__}")
    return CodedWarning(warning, "uncoded")


def warning_code(warning) -> str | None:
    """The code of a warning (a :class:`CodedWarning`), or None for one without."""
    return getattr(warning, "code", None)


def warning_severity(warning) -> str:
    """The severity of a warning: its code's, ``"warning"`` for one without a code."""
    return coded(warning).severity


def warning_codes(warnings) -> tuple:
    """The codes of ``warnings`` that carry one, each once, in order (``Estimate.warning_codes``)."""
    return tuple(dict.fromkeys(c for c in map(warning_code, warnings) if c))


def highest_severity(warnings) -> str | None:
    """``"warning"`` if any of ``warnings`` is one, else ``"note"`` if there are any, else None."""
    found = {warning_severity(w) for w in warnings}
    return next((s for s in reversed(WARNING_SEVERITIES) if s in found), None)
