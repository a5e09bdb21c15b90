"""What makes a folder a checkpoint folder of this tool, and its manifest.

A calibration keeps its finished runs in ``<table>.parts/`` (:class:`~.sweep.Checkpoint`). An existing folder
of that name is used only when it is this tool's:

* it is a real directory: a symbolic link is refused, never followed (it would write into, and later delete
  from, whatever folder it points to);
* every entry is one this tool writes: ``manifest.json``, ``lock``, checkpoint files (``*.npz``) and the
  hidden temporary files of an interrupted write (``.<name>.<random>.tmp.npz`` or ``.tmp.json``), each a
  regular file;
* it carries the manifest, a JSON object ``{"format": "minefinder-checkpoint", "version": 1, "digest": ...,
  "description": ..., "created": ...}`` (``digest`` identifies the spec the results belong to).

Earlier versions wrote the manifest without ``format`` and ``version`` (keys among ``digest``, ``description``
and ``created``): such a manifest is recognised as this tool's and rewritten in the current format when the
folder is used. They wrote it before any checkpoint, so a folder that holds checkpoint files but no manifest
was damaged or written by something else: it is refused rather than guessed at. A folder with no manifest and
no checkpoint is this tool's only when its ``lock`` holds this tool's lock record (a start killed before it
wrote its manifest). Anything else is refused with one message naming the folder; it is never emptied.
"""

from __future__ import annotations

import json
import os
import re
import stat
import time
from pathlib import Path

from ..base.atomic import atomic_write_text
from ..base.errors import CalibrationError
from ..base.validate import shown

MANIFEST = "manifest.json"
LOCK = "lock"
#: The ``format`` and ``version`` of the manifest this version writes.
FORMAT_NAME = "minefinder-checkpoint"
FORMAT_VERSION = 1
#: Keys of the manifest of earlier versions (no format name).
LEGACY_KEYS = frozenset({"digest", "description", "created"})
#: Bytes read from a manifest or lock file at most (a manifest is a few hundred bytes).
MAX_MANIFEST_BYTES = 64 << 10
_TEMPORARY = re.compile(r"^\..+\.tmp\.(npz|json)$")


def is_own_name(name: str) -> bool:
    """Whether ``name`` is a file name this tool writes in a checkpoint folder."""
    return (name in (MANIFEST, LOCK) or bool(_TEMPORARY.match(name))
            or (name.endswith(".npz") and not name.startswith(".")))


def is_temporary(name: str) -> bool:
    """Whether ``name`` is the temporary file of a write that did not finish."""
    return bool(_TEMPORARY.match(name))


def _where(directory: Path) -> str:
    return shown(str(directory), 200)


def _refuse(directory: Path, why: str) -> CalibrationError:
    return CalibrationError(f"{_where(directory)} is not a minefinder checkpoint folder ({why}); refusing to "
                            "use or empty it: move it away or write the table elsewhere", parameter="out")


def foreign_entries(directory: Path) -> list[str]:
    """Names in ``directory`` that this tool does not write (or that are not regular files), sorted."""
    foreign = []
    for entry in os.scandir(directory):
        if not is_own_name(entry.name) or not entry.is_file(follow_symlinks=False):
            foreign.append(entry.name)
    return sorted(foreign)


def _read_small(path: Path) -> str | None:
    """The text of a small regular file (None if absent); refuses links and files above the manifest size."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except FileNotFoundError:
        return None
    try:
        data = os.read(fd, MAX_MANIFEST_BYTES + 1)
    finally:
        os.close(fd)
    if len(data) > MAX_MANIFEST_BYTES:
        raise ValueError("too large")
    return data.decode("utf-8")


def read_manifest(directory: Path) -> dict | None:
    """The manifest of an existing checkpoint folder, or None when it has none.

    Returns
    -------
    dict or None
        The manifest's object; ``legacy`` is True for the format of earlier versions.

    Raises
    ------
    CalibrationError
        The manifest cannot be read, is not JSON, or is not this tool's (another format or version).
    """
    where = _where(directory)
    try:
        text = _read_small(directory / MANIFEST)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc) or type(exc).__name__
        raise CalibrationError(f"cannot read {where}/{MANIFEST}: {why}", parameter="out") from None
    if text is None:
        return None
    try:
        found = json.loads(text)
    except ValueError:
        found = None
    if not isinstance(found, dict):
        raise CalibrationError(f"{where}/{MANIFEST} is corrupt (not a minefinder manifest): delete the directory",
                               parameter="out")
    if "format" in found:
        if found.get("format") != FORMAT_NAME:
            raise _refuse(directory, f"its {MANIFEST} is of another format, {shown(str(found['format']), 60)}")
        version = found.get("version")
        if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= FORMAT_VERSION:
            told = version if isinstance(version, int) and not isinstance(version, bool) else shown(str(version), 20)
            raise CalibrationError(f"{where} is a checkpoint folder of manifest version {told}, which this "
                                   f"minefinder does not read (versions 1 to {FORMAT_VERSION}): finish it with the "
                                   "minefinder that started it, or delete it", parameter="out")
        legacy = False
    elif set(found) <= LEGACY_KEYS:
        legacy = True
    else:
        raise _refuse(directory, f"its {MANIFEST} is not this tool's")
    if "digest" in found and not isinstance(found["digest"], str):
        raise CalibrationError(f"{where}/{MANIFEST} is corrupt (not a minefinder manifest): delete the directory",
                               parameter="out")
    return dict(found, legacy=legacy)


def _own_lock_record(directory: Path) -> bool:
    """Whether the folder's ``lock`` holds this tool's lock record (pid, host, digest)."""
    try:
        info = json.loads(_read_small(directory / LOCK) or "null")
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(info, dict) and {"pid", "host", "digest"} <= set(info)


def check_folder(directory) -> dict | None:
    """Refuse an existing ``directory`` that is not this tool's checkpoint folder (see the module docstring).

    Reads only: nothing is created, changed or removed.

    Returns
    -------
    dict or None
        The folder's manifest (see :func:`read_manifest`); None when the folder does not exist, or is a start
        killed before it wrote its manifest.

    Raises
    ------
    CalibrationError
        Naming the folder: a link, not a directory, foreign entries, no manifest, a manifest not this tool's.
    """
    directory = Path(directory)
    try:
        st = os.lstat(directory)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise CalibrationError(f"cannot inspect {_where(directory)}: {exc.strerror or exc}", parameter="out"
                               ) from None
    if stat.S_ISLNK(st.st_mode):
        raise _refuse(directory, "it is a symbolic link, which is never followed")
    if not stat.S_ISDIR(st.st_mode):
        raise _refuse(directory, "it is not a directory")
    try:
        foreign = foreign_entries(directory)
    except OSError as exc:
        raise CalibrationError(f"cannot list {_where(directory)}: {exc.strerror or exc}", parameter="out") from None
    if foreign:
        listed = ", ".join(shown(name, 60) for name in foreign[:3]) + (", ..." if len(foreign) > 3 else "")
        raise _refuse(directory, f"it holds {len(foreign)} entr{'y' if len(foreign) == 1 else 'ies'} this tool "
                                 f"does not write: {listed}")
    manifest = read_manifest(directory)
    if manifest is not None:
        return manifest
    if any(p.suffix == ".npz" and not p.name.startswith(".") for p in directory.iterdir()):
        raise CalibrationError(f"{_where(directory)} holds checkpoints but no {MANIFEST} (not written by "
                               "minefinder, or damaged): delete the directory", parameter="out")
    if _own_lock_record(directory):
        return None
    raise _refuse(directory, f"it has no {MANIFEST}")


def write_manifest(directory: Path, digest: str, description: str, created: str | None = None) -> None:
    """Write the current manifest of ``directory`` (atomically)."""
    text = json.dumps({"format": FORMAT_NAME, "version": FORMAT_VERSION, "digest": digest,
                       "description": description, "created": created or time.strftime("%Y-%m-%dT%H:%M:%S%z")},
                      indent=1)
    atomic_write_text(directory / MANIFEST, text)


def remove_own(directory: Path) -> None:
    """Delete the files this tool wrote in ``directory``, then the directory if nothing else is left in it."""
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return
    for entry in entries:
        if is_own_name(entry.name) and entry.is_file(follow_symlinks=False):
            try:
                os.unlink(entry.path)
            except OSError:
                pass
    try:
        os.rmdir(directory)
    except OSError:
        pass
