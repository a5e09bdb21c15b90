"""WAV records read header first: every chunk header is checked against the file before a sample is read.

scipy decodes the samples, but only after the RIFF structure (chunk sizes within the file, a ``fmt `` chunk of
at least 16 bytes with at least one channel, a ``data`` chunk after it) and the sample count
(:data:`~minefinder.base.limits.MAX_SIGNAL_SAMPLES`) have passed, so a damaged or oversized file is refused
with a :class:`~minefinder.base.errors.SignalError` naming what is wrong, never a traceback from inside scipy
and never an allocation the file's size does not justify. What scipy would have warned about (a chunk it
skips, a file that ends early) comes back as notes.
"""

from __future__ import annotations

import os
import struct
import warnings
from dataclasses import dataclass

import numpy as np

from ..base.errors import SignalError
from ..base.limits import MAX_SIGNAL_BYTES, MAX_SIGNAL_SAMPLES, open_regular

__all__ = ["WavHeader", "read_wav", "wav_header"]

_FORMATS = {1: "PCM", 3: "float", 0xFFFE: "extensible"}


@dataclass(frozen=True)
class WavHeader:
    """What a WAV file's chunk headers declare.

    Attributes
    ----------
    channels, rate, bits, block_align : int
        From the ``fmt `` chunk: channels, samples per second (or per time unit), bits per sample, bytes per
        frame.
    frames : int
        Frames (samples per channel) the ``data`` chunk holds.
    notes : tuple of str
        What is irregular but readable (chunks skipped, a declared size longer than the file).
    """

    channels: int
    rate: int
    bits: int
    block_align: int
    frames: int
    notes: tuple[str, ...] = ()


def wav_header(fh, size: int, name: str) -> WavHeader:
    """Walk the RIFF chunk headers of the open file ``fh`` of ``size`` bytes; refuse what scipy cannot read.

    Raises
    ------
    SignalError
        A file cut inside a header, a ``fmt `` chunk that is missing, too small or longer than the file, declares no
        channel, no sample rate or an inconsistent frame size, a ``data`` chunk missing or before ``fmt ``,
        or more than :data:`~minefinder.base.limits.MAX_SIGNAL_SAMPLES` samples.
    """
    head = fh.read(12)
    if len(head) < 12 or head[:4] not in (b"RIFF", b"RIFX", b"RF64") or head[8:12] != b"WAVE":
        raise SignalError(f"record {name}: not a WAV file (no RIFF/WAVE header in the first 12 bytes)")
    order = ">" if head[:4] == b"RIFX" else "<"
    notes, fmt, data_bytes, ds64_data = [], None, None, None
    at = 12
    while at + 8 <= size and data_bytes is None:
        fh.seek(at)
        chunk = fh.read(8)
        cid, length = chunk[:4], struct.unpack(order + "I", chunk[4:])[0]
        body = at + 8
        if cid == b"ds64" and length >= 16:
            ds64_data = struct.unpack(order + "Q", fh.read(16)[8:16])[0]
        elif cid == b"fmt ":
            if length < 16:
                raise SignalError(f"record {name}: the WAV fmt chunk declares {length} bytes; it needs 16")
            if body + length > size:
                raise SignalError(f"record {name}: the WAV file is cut short: its fmt chunk declares {length} "
                                  f"bytes, {size - body} remain")
            fmt = struct.unpack(order + "HHIIHH", fh.read(16))
        elif cid == b"data":
            if fmt is None:
                raise SignalError(f"record {name}: the WAV data chunk comes before the fmt chunk")
            data_bytes = ds64_data if (head[:4] == b"RF64" and length == 0xFFFFFFFF and ds64_data) else length
            if body + data_bytes > size:
                notes.append(f"the data chunk declares {data_bytes} bytes but the file ends after {size - body}; "
                             "the samples present were read")
                data_bytes = size - body
        elif cid not in (b"fact", b"LIST", b"JUNK", b"Fake"):
            notes.append(f"chunk {cid.decode('latin-1')!r} of {length} bytes skipped")
        at = body + length + (length & 1)
    if fmt is None:
        raise SignalError(f"record {name}: no WAV fmt chunk in the file's {size} bytes (cut short or not a WAV)")
    if data_bytes is None:
        raise SignalError(f"record {name}: no WAV data chunk in the file's {size} bytes (cut short?)")
    tag, channels, rate, _, block_align, bits = fmt
    if channels < 1 or rate < 1 or bits < 1:
        raise SignalError(f"record {name}: the WAV fmt chunk declares {channels} channel(s), {rate} samples per "
                          f"second and {bits} bits per sample; each must be at least 1")
    if block_align != channels * ((bits + 7) // 8):
        raise SignalError(f"record {name}: the WAV fmt chunk declares {block_align} bytes per frame; "
                          f"{channels} channel(s) of {bits} bits take {channels * ((bits + 7) // 8)}")
    if tag not in _FORMATS:
        raise SignalError(f"record {name}: WAV sample format {tag:#x} is not PCM or float")
    frames = data_bytes // block_align
    if frames * channels > MAX_SIGNAL_SAMPLES:
        raise SignalError(f"record {name}: the WAV file declares {frames * channels} samples; the limit is "
                          f"{MAX_SIGNAL_SAMPLES}")
    return WavHeader(channels, rate, bits, block_align, frames, tuple(notes))


def read_wav(path, name: str) -> tuple[int, np.ndarray, WavHeader]:
    """The sample rate, samples (shape (frames,) or (frames, channels)) and header of a WAV file.

    The file is opened as a regular file of at most :data:`~minefinder.base.limits.MAX_SIGNAL_BYTES`, its
    header checked by :func:`wav_header`, then decoded by :func:`scipy.io.wavfile.read`; scipy's warnings
    become notes of the returned header.
    """
    fh = open_regular(path, MAX_SIGNAL_BYTES, "record", SignalError)
    with fh:
        size = os.fstat(fh.fileno()).st_size
        header = wav_header(fh, size, name)
        from scipy.io import wavfile      # imported after the checks: a refusal costs no scipy import

        fh.seek(0)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", wavfile.WavFileWarning)
            try:
                rate, data = wavfile.read(fh)
            except MemoryError:
                raise
            except Exception as exc:   # scipy's struct/value errors on what the header check let through
                text = str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__
                raise SignalError(f"record {name}: not a readable WAV file ({text})") from None
    notes = list(header.notes)
    for w in caught:
        if issubclass(w.category, wavfile.WavFileWarning):
            notes.append(" ".join(str(w.message).split()))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    header = WavHeader(header.channels, header.rate, header.bits, header.block_align, header.frames,
                       tuple(dict.fromkeys(notes)))
    return rate, np.asarray(data), header

