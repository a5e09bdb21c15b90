"""Option types shared by several commands."""

from __future__ import annotations

from enum import Enum


class Units(str, Enum):
    """Unit system of a record or of written numbers."""

    program = "program"
    si = "si"
