"""Signal I/O layer: the :class:`Signal` container and its CSV / NPZ files, lab records, snapshots.

``from minefinder.io import read_signal, write_signal, read_record`` is the public path.
"""

from .signal import (MIN_SAMPLES, UNIFORM_RTOL, UNITS, Signal, as_signal, read_signal, write_signal)
from .records import (IMPULSE_FRACTION, MIN_PRE_TRIGGER, TRIGGER_SNR, RecordInfo, read_record)

__all__ = ["MIN_SAMPLES", "UNIFORM_RTOL", "UNITS", "Signal", "as_signal", "read_signal", "write_signal",
           "IMPULSE_FRACTION", "MIN_PRE_TRIGGER", "TRIGGER_SNR", "RecordInfo", "read_record"]
