"""Snapshot archives: every grain's displacement and velocity at regular times (``simulate --snapshots``).

An archive is an ``.npz`` with ``t`` (K,), ``u`` (K, N), ``v`` (K, N) and ``scene``, the scene's TOML text.
"""

from __future__ import annotations

import io
import zipfile

import numpy as np

from ..base.atomic import atomic_write_bytes
from ..base.limits import (MAX_SNAPSHOT_ARRAY_BYTES, MAX_SNAPSHOT_FILE_BYTES, members_bytes, npz_members,
                           open_regular, size_text)
from ..base.errors import MinefinderError, SignalError


def write_snapshots(path, t, u, v, scene_toml: str) -> None:
    """Write a snapshot archive atomically.

    Parameters
    ----------
    path : path
        The ``.npz`` to write.
    t : ndarray, shape (K,)
        Snapshot times.
    u, v : ndarray, shape (K, N)
        Displacements from equilibrium and velocities of every grain.
    scene_toml : str
        The simulated scene as TOML text.
    """
    # A zip archive needs a seekable file; build it in memory so a device or pipe can be written through.
    buffer = io.BytesIO()
    np.savez_compressed(buffer, t=t, u=u, v=v, scene=np.array(scene_toml))
    atomic_write_bytes(path, buffer.getvalue())


def read_snapshots(path) -> dict:
    """Read a snapshot archive: ``t`` (K,), ``v`` (K, N), optionally ``u``, ``scene`` and ``impurities``.

    Returns
    -------
    dict
        ``t`` and ``v`` as float arrays; ``impurities`` a list of ``(first, last)`` grains from the archive's
        scene (empty when it has none); ``scene`` the :class:`~minefinder.scene.Scene` when it parses.

    Raises
    ------
    SignalError
        A missing, unreadable or malformed file (the message names it and the problem).
    """
    name = str(path)
    fh = open_regular(path, MAX_SNAPSHOT_FILE_BYTES, "snapshots file", SignalError)
    try:
        with fh:
            members = npz_members(fh, f"snapshots file {name!r}", SignalError)
            if members_bytes(members) > MAX_SNAPSHOT_ARRAY_BYTES:
                raise SignalError(f"snapshots file {name!r} holds {size_text(members_bytes(members))} of arrays; "
                                  f"the limit is {size_text(MAX_SNAPSHOT_ARRAY_BYTES)}")
            data = _load(fh, name)
    except SignalError:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SignalError(f"{name!r} is not a readable snapshots archive ({msg})") from None
    return _checked(data, name)


def _load(fh, name):
    with np.load(fh, allow_pickle=False) as z:
        if not hasattr(z, "files"):
            raise SignalError(f"{name!r} is not a snapshots archive (a single .npy array, not an .npz)")
        missing = [k for k in ("t", "v") if k not in z.files]
        if missing:
            raise SignalError(f"{name!r} is not a snapshots archive (no array {missing[0]!r})")
        return {k: z[k] for k in z.files}


def _checked(data, name):
    t, v = np.asarray(data["t"]), np.asarray(data["v"])
    if t.ndim != 1 or v.ndim != 2 or v.shape[0] != t.size or t.size == 0:
        raise SignalError(f"{name!r}: snapshots need t of shape (K,) and v of shape (K, N), got {t.shape} and "
                          f"{v.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise SignalError(f"{name!r}: snapshots contain NaN or inf")
    out = {"t": t.astype(float), "v": v.astype(float), "impurities": []}
    if "u" in data:
        out["u"] = np.asarray(data["u"], dtype=float)
    if "scene" in data and data["scene"].dtype.kind == "U" and data["scene"].ndim == 0:
        from ..scene.schema import Scene

        try:
            sc = Scene.from_toml_string(str(data["scene"][()]))
            out["impurities"] = [(imp.depth, imp.last) for imp in sc.impurities]
            out["scene"] = sc
        except MinefinderError:
            pass   # a picture does not need the scene; it only shades the impurities
    return out
