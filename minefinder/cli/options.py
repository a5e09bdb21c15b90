"""Option types shared by several commands."""

from __future__ import annotations

from enum import Enum


class Units(str, Enum):
    """Unit system of a record or of written numbers."""

    program = "program"
    si = "si"


class Backend(str, Enum):
    """Where the runs of a calibration sweep execute."""

    serial = "serial"
    loky = "loky"
    threads = "threads"
    dask = "dask"


#: Help text of the grid flags: the grammar of a grid string.
GRID_HELP = ("a list a,b,c; a:b:s (from a to b inclusive in steps of s, e.g. 50:900:50); or a:b:Ng (N values "
             "spaced geometrically from a to b, e.g. 20:950:24g; depths are rounded to whole grains and "
             "duplicates dropped).")
