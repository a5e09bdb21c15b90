"""What one probe of a survey computes: its record read and estimated once, or the error that stopped it.

:func:`estimate_probe` runs in a worker (a process of a pool, a dask worker): it is a top-level function whose
arguments and result are plain data. It reads the record the way ``minefinder estimate`` does (a signal CSV/NPZ,
or an instrument record when it is a WAV or a record option is given) and returns the estimate as the JSON
object ``minefinder estimate --json`` prints.
"""

from __future__ import annotations

import time
from pathlib import Path

from ..base.errors import MinefinderError, SignalError
from ..inversion.runcache import limited_threads
from .inputs import file_digest

#: Options that make a file an instrument record (read by :func:`minefinder.io.read_record`).
RECORD_OPTIONS = ("time_column", "value_column", "scale", "trigger")


def read_probe(path: str, options: dict):
    """The record at ``path`` as a Signal, read as ``minefinder estimate`` reads it."""
    units = options.get("units")
    if Path(path).suffix.lower() != ".wav" and all(options.get(k) is None for k in RECORD_OPTIONS):
        from ..io.signal import read_signal

        return read_signal(path, units=units)
    from ..io.records import read_record

    trigger = options.get("trigger")
    if trigger is not None and trigger != "auto":
        try:
            trigger = float(trigger)
        except ValueError:
            raise SignalError(f"trigger must be 'auto' or a time, got {trigger!r}", parameter="trigger") from None
    signal, _ = read_record(path, time_column=options.get("time_column"), value_column=options.get("value_column"),
                            scale=options.get("scale"), trigger=trigger, units=units or "program")
    return signal


def estimate_signal(signal, options: dict, scene=None) -> dict:
    """The ``estimate --json`` object of a signal under the survey's options (``scene``: the loaded medium)."""
    from ..inversion import estimate_record

    units = options.get("units") or getattr(signal, "units", None) or "program"
    model = options.get("medium") or ("table" if scene is not None else "fit")
    result = estimate_record(signal, options.get("vi"), table=options.get("table"), exponent=options.get("exponent"),
                             units=units, medium=scene, noise=options.get("noise"),
                             false_alarm=options.get("false_alarm", 1e-3), medium_model=model)
    return result.record


def estimate_probe(path: str, digest: str, options: dict, scene=None, threads: int | None = None) -> dict:
    """Read and estimate one record; never raises for a bad record (the error is the result).

    Parameters
    ----------
    path : str
        The record file.
    digest : str
        sha256 of its bytes when the survey was planned: a file changed since is reported, not estimated.
    options : dict
        Its estimate options (:data:`minefinder.survey.inputs.OPTIONS` and ``table``).
    scene : minefinder.scene.Scene, optional
        The record's medium (the ``scene`` option, loaded once by the parent).
    threads : int, optional
        Most simulations the estimate runs at once (:func:`minefinder.inversion.runcache.limited_threads`);
        None: as many as the process allows.

    Returns
    -------
    dict
        ``estimate`` (the JSON object, or None), ``error`` (None, or ``{"type", "message", "final"}``:
        ``final`` is true for a typed input error, which a rerun would only repeat) and ``seconds``.
    """
    start = time.perf_counter()
    try:
        if file_digest(path) != digest:      # read in chunks: the reader below enforces the size limits
            raise SignalError(f"record {path!r} changed while the survey ran: survey it again")
        with limited_threads(threads):
            estimate = estimate_signal(read_probe(path, options), options, scene)
        error = None
    except MinefinderError as exc:
        estimate, error = None, {"type": type(exc).__name__, "message": _line(exc), "final": True}
    except Exception as exc:        # noqa: BLE001 - a record must never stop the survey; a rerun retries it
        estimate, error = None, {"type": type(exc).__name__, "message": _line(exc), "final": False}
    return {"estimate": estimate, "error": error, "seconds": time.perf_counter() - start}


def _line(exc: BaseException, limit: int = 500) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 1] + "…"
