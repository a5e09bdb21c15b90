"""The NPZ layout of a surface signal (see :mod:`minefinder.io.signal` for the format).

Pickled arrays are refused on reading; writing stores the members one by one, never pickling.
"""

from __future__ import annotations

import io
import zipfile
from functools import partial
from pathlib import Path

import numpy as np
from numpy.lib import format as _npy_format

from ..base.atomic import atomic_path
from ..base.errors import SignalError
from ..base.limits import MAX_SIGNAL_ARRAY_BYTES, members_bytes, npz_members, size_text
from .checks import as_column, check_name, check_samples, exc_text, fail, quote, refuse_bad_samples, resolve_units


ZIP_MAGIC = b"PK\x03\x04"
EMPTY_ZIP_MAGIC = b"PK\x05\x06"


def read_npz(raw: bytes, name: str, units: str | None) -> tuple[dict[str, np.ndarray], str]:
    """Load NPZ bytes into checked columns ``{"t": .., "v": .., **extra}`` (shape (n,) each) and units.

    ``name`` is the quoted file name for messages; ``units`` the requested unit system, if any.
    """
    if not raw.startswith((ZIP_MAGIC, EMPTY_ZIP_MAGIC)):
        raise fail(name, "not a valid .npz archive (no zip signature)")
    # The members' headers declare what decompression would allocate: check that before numpy does it.
    members = npz_members(io.BytesIO(raw), f"signal file {name}", SignalError)
    total = members_bytes(members)
    if total > MAX_SIGNAL_ARRAY_BYTES:
        shapes = ", ".join(f"{key} {shape}" for key, (shape, _) in list(members.items())[:4])
        raise fail(name, f"the .npz arrays ({shapes}) hold {size_text(total)} once decompressed; the limit is "
                         f"{size_text(MAX_SIGNAL_ARRAY_BYTES)}")
    try:
        archive = np.load(io.BytesIO(raw), allow_pickle=False)
    except MemoryError:
        raise
    except Exception as exc:  # zipfile.BadZipFile, ValueError, OSError, EOFError, ...
        raise fail(name, f"corrupt .npz archive ({exc_text(exc)})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):  # pragma: no cover - zip magic checked above
        raise fail(name, "not a valid .npz archive")
    with archive:
        keys = list(archive.files)
        for required in ("t", "v"):
            if required not in keys:
                shown = ", ".join(map(repr, keys[:10])) or "none"
                raise fail(name, f".npz archive has no array {required!r} (arrays: {shown})")
        arrays: dict[str, np.ndarray] = {}
        for key in keys:
            try:
                arrays[key] = archive[key]
            except MemoryError:
                raise
            except ValueError as exc:
                if "pickle" in str(exc).lower():
                    raise fail(
                        name,
                        f"array {quote(key)} is a pickled object array, which is refused for safety",
                    ) from None
                raise fail(name, f"corrupt array {quote(key)} in .npz archive ({exc_text(exc)})") from None
            except Exception as exc:  # zlib.error, BadZipFile (CRC), EOFError, ...
                raise fail(name, f"corrupt array {quote(key)} in .npz archive ({exc_text(exc)})") from None

    declared: list[tuple[str, str]] = []
    for meta in ("units", "comment"):
        if meta in arrays:
            value = arrays.pop(meta)
            if value.ndim != 0 or value.dtype.kind != "U":
                raise fail(name, f"array {meta!r} must be a 0-d string array, has dtype {value.dtype} "
                                  f"and shape {value.shape}")
            if meta == "units":
                declared.append(("array 'units'", str(value[()])))
    resolved_units = resolve_units(name, declared, units)

    with refuse_bad_samples(partial(fail, name)):
        columns = {"t": as_column("t", arrays.pop("t")), "v": as_column("v", arrays.pop("v"))}
        for key, value in arrays.items():
            columns[check_name(key)] = as_column(key, value)
        check_samples(columns)
    return columns, resolved_units


def write_npz(target: Path, signal, header_comment: str | None) -> None:
    arrays: dict[str, np.ndarray] = dict(signal.columns)
    arrays["units"] = np.array(signal.units)
    if header_comment is not None:
        arrays["comment"] = np.array(header_comment)
    # Written member by member (as numpy.savez does) into an open file: no '.npz' is appended to the
    # temporary name, member names cannot clash with savez keyword arguments, and no pickling happens.
    with atomic_path(target) as tmp, open(tmp, "wb") as fh:
        with zipfile.ZipFile(fh, mode="w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            for key, value in arrays.items():
                with zf.open(key + ".npy", mode="w", force_zip64=True) as member:
                    _npy_format.write_array(member, value, allow_pickle=False)
