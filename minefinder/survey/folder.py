"""A survey's output folder: whose it is, the lock of the survey writing it, one file per finished record.

Layout of ``out/``:

``survey.json``
    The manifest: the survey's identity (:func:`~minefinder.survey.inputs.survey_identity`, its probes' names and
    positions), when and where it was created, the minefinder version. A folder whose manifest names another
    survey is refused: results of two surveys never mix.
``records/<key>.json``
    One finished record (its estimate, or its error), written atomically the moment it comes back, named by its
    key (content digest + options), so a survey killed at any instant resumes with every finished record, and a
    changed option runs again only the records it changes.
``results.csv``, ``results.jsonl``, ``objects.csv``, ``map.png``
    Rewritten (atomically) from ``records/`` as the survey runs and when it ends.
``lock``
    Held (``fcntl.flock``) by the running survey; a second survey on the folder is refused naming its process.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import socket
import time
from pathlib import Path

from ..base.atomic import atomic_write_text
from ..base.errors import OutputError
from ..base.validate import shown

MANIFEST = "survey.json"
LOCK = "lock"
RECORDS = "records"
FORMAT = "minefinder-survey"


class SurveyFolder:
    """The output folder of one survey, locked while this object holds it.

    Parameters
    ----------
    out : path
        The folder; made if missing (its parent must exist).
    identity : str
        The survey's identity (hex digest).
    records : int
        Number of probes (stored in the manifest for humans).
    kind : str
        What writes the folder (``"survey"``, ``"pod"``), named in messages and in the manifest.

    Raises
    ------
    OutputError
        ``parameter="out"``: not a folder, not writable, in use by a running survey, holding another survey's
        results, or holding files of something else.
    """

    def __init__(self, out, identity: str, *, records: int = 0, kind: str = "survey"):
        self.path = Path(os.fspath(out))
        self.identity, self.kind = identity, kind
        self._fd = None
        where = shown(str(self.path), 200)
        if os.path.islink(self.path) or (self.path.exists() and not self.path.is_dir()):
            raise OutputError(f"{where} is not a folder: give a folder for the {kind}'s results", parameter="out")
        if not self.path.parent.is_dir():
            raise OutputError(f"cannot write {where}: folder {shown(str(self.path.parent), 200)} does not exist",
                              parameter="out")
        self._made_dir = not os.path.lexists(self.path)
        try:
            self.path.mkdir(exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create {where}: {exc.strerror or exc}", parameter="out") from None
        self._made_lock = not os.path.lexists(self.path / LOCK)
        try:
            self._lock()
            self._adopt(records)
            (self.path / RECORDS).mkdir(exist_ok=True)
        except BaseException:
            self.release()
            if self._made_lock:      # a refused start leaves the folder as it found it
                with contextlib.suppress(OSError):
                    (self.path / LOCK).unlink()
            if self._made_dir:
                with contextlib.suppress(OSError):
                    os.rmdir(self.path)
            raise

    def _lock(self) -> None:
        import fcntl

        where = shown(str(self.path), 200)
        try:
            fd = os.open(self.path / LOCK, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o644)
        except OSError as exc:
            raise OutputError(f"cannot lock {where}: {exc.strerror or exc}", parameter="out") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                holder = json.loads(os.pread(fd, 4096, 0) or b"{}")
            except (OSError, ValueError):
                holder = {}
            os.close(fd)
            holder = holder if isinstance(holder, dict) else {}
            raise OutputError(f"{where} is in use by a running {self.kind} (pid {holder.get('pid', '?')} on "
                              f"{holder.get('host', '?')}, started {holder.get('started', '?')}); wait for it or "
                              "stop it", parameter="out") from None
        info = {"pid": os.getpid(), "host": socket.gethostname(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
        self._fd = fd

    def _adopt(self, records: int) -> None:
        where = shown(str(self.path), 200)
        manifest = self.path / MANIFEST
        try:
            text = manifest.read_text(encoding="utf-8")
        except FileNotFoundError:
            others = sorted(p.name for p in self.path.iterdir() if p.name != LOCK)
            if others:
                shown_names = ", ".join(others[:3])
                raise OutputError(f"{where} holds files that are not a {self.kind}'s ({shown_names}) and no "
                                  f"{MANIFEST}: give an empty or new folder", parameter="out") from None
            atomic_write_text(manifest, json.dumps(self._manifest(records), indent=1) + "\n")
            return
        except OSError as exc:
            raise OutputError(f"cannot read {where}/{MANIFEST}: {exc.strerror or exc}", parameter="out") from None
        try:
            found = json.loads(text)
        except ValueError:
            found = None
        if not isinstance(found, dict) or found.get("format") != FORMAT:
            raise OutputError(f"{where}/{MANIFEST} is not a minefinder survey manifest: give another folder",
                              parameter="out")
        if found.get("kind", "survey") != self.kind or found.get("identity") != self.identity:
            raise OutputError(
                f"{where} holds the results of another {found.get('kind', 'survey')} ({found.get('records', '?')} "
                f"records, created {found.get('created', '?')} on {found.get('host', '?')}; identity "
                f"{str(found.get('identity'))[:12]}, this {self.kind} {self.identity[:12]}): give another folder "
                "or delete it", parameter="out")
        for stale in (self.path / RECORDS).glob(".*.tmp*"):      # left by a kill during a write
            with contextlib.suppress(OSError):
                stale.unlink()

    def _manifest(self, records: int) -> dict:
        from .. import __version__

        return {"format": FORMAT, "kind": self.kind, "identity": self.identity, "records": records,
                "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "host": socket.gethostname(),
                "minefinder": __version__}

    def entry_path(self, key: str) -> Path:
        return self.path / RECORDS / f"{key}.json"

    def load(self, key: str) -> dict | None:
        """A finished record's entry, or None (missing, or damaged: then it is run again)."""
        try:
            entry = json.loads(self.entry_path(key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        return entry if isinstance(entry, dict) and entry.get("key") == key else None

    def save(self, key: str, entry: dict) -> None:
        """Write a finished record's entry: to a hidden temporary file renamed into place complete.

        A killed process leaves complete entries and temporary files (removed on the next start), never a
        partial entry. Entries are not synced one by one (that would wait ~5-50 ms for the disk per record): after
        a power failure an entry whose data had not reached the disk does not parse, and its record runs again.
        """
        path = self.entry_path(key)
        tmp = path.with_name(f".{key}.{os.urandom(4).hex()}.tmp.json")
        try:
            with open(tmp, "x", encoding="utf-8") as fh:
                fh.write(json.dumps(finite(entry), allow_nan=False) + "\n")
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise

    def release(self) -> None:
        """Release the lock (the folder and its results stay)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def finite(obj):
    """``obj`` with every non-finite float as None (strict JSON), recursively."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj
