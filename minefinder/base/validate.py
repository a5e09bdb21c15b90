"""The one set of validators: every number a user gives passes here before any arithmetic.

Each validator returns the clean value or raises the caller's typed error (a
:class:`~minefinder.base.errors.MinefinderError` subclass) with one line naming the field, the allowed range and
the value given (quoted and truncated, so a 20 MB value or a newline never reaches a terminal whole).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from .errors import MinefinderError

#: Longest value text quoted in a message.
MAX_SHOWN = 60


def shown(value: Any, limit: int = MAX_SHOWN) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters."""
    try:
        text = repr(value)
    except (ValueError, OverflowError):   # an integer with more digits than Python will print
        text = f"<{type(value).__name__} too large to print>"
    text = text.replace("\n", "\\n").replace("\r", "\\r")
    return text if len(text) <= limit else text[: limit - 1] + "…"


def shown_key(key: Any) -> str:
    """A TOML key as a message shows it: bare if it is a plain identifier, else as :func:`shown` quotes it."""
    return key if isinstance(key, str) and key.isidentifier() and len(key) <= MAX_SHOWN else shown(key)


def number(value: Any, name: str, *, error: type[MinefinderError] = MinefinderError, minimum: float | None = None,
           maximum: float | None = None, strict_min: bool = False, strict_max: bool = False,
           integer: bool = False, parameter: str | None = None) -> float | int:
    """A finite real number (never a bool) within ``[minimum, maximum]`` (open ends when ``strict_*``).

    Parameters
    ----------
    value : object
        What the user gave.
    name : str
        The field as the message names it, e.g. ``"chain.mass"``.
    error : type
        The typed error to raise.
    minimum, maximum : float, optional
        Bounds (inclusive unless ``strict_min`` / ``strict_max``).
    integer : bool
        Require a whole number; return ``int``.
    parameter : str, optional
        Passed to the error: the Python argument at fault.

    Returns
    -------
    float or int
    """
    kind = "an integer" if integer else "a number"

    def fail(problem: str):
        return error(f"{name} must be {problem}, got {shown(value)}", parameter=parameter)

    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise fail(kind)
    try:
        x = float(value)
    except OverflowError:
        raise fail(f"{kind} of at most {float.fromhex('0x1.fffffffffffffp+1023'):.3g} in size") from None
    if not math.isfinite(x):
        raise fail(f"finite ({kind})")
    if integer and not x.is_integer():
        raise fail("an integer")
    if minimum is not None and (x <= minimum if strict_min else x < minimum):
        raise fail(f"{'>' if strict_min else '>='} {minimum:g}")
    if maximum is not None and (x >= maximum if strict_max else x > maximum):
        raise fail(f"{'<' if strict_max else '<='} {maximum:g}")
    return int(x) if integer else x


def positive(value: Any, name: str, *, error: type[MinefinderError] = MinefinderError,
             maximum: float | None = None, parameter: str | None = None) -> float:
    """A finite number > 0 (and <= ``maximum``)."""
    return number(value, name, error=error, minimum=0.0, strict_min=True, maximum=maximum, parameter=parameter)


def positive_int(value: Any, name: str, *, error: type[MinefinderError] = MinefinderError,
                 maximum: int | None = None, parameter: str | None = None) -> int:
    """A whole number >= 1 (and <= ``maximum``)."""
    return number(value, name, error=error, minimum=1, maximum=maximum, integer=True, parameter=parameter)


def probability(value: Any, name: str, *, error: type[MinefinderError] = MinefinderError,
                minimum: float = 0.0, parameter: str | None = None) -> float:
    """A number strictly inside ``(minimum, 1)``."""
    return number(value, name, error=error, minimum=minimum, strict_min=True, maximum=1.0, strict_max=True,
                  parameter=parameter)
