"""Documented size limits of every input and run, and the one way to open an input file within them.

The limits keep a refusal cheap: a file, a table or a run that would not fit is refused with its numbers
before anything is read or allocated. Defaults are sized for a 24 GiB, 2-core machine (README "Command line").
"""

from __future__ import annotations

import os
import stat

#: Signal files (CSV or NPZ): 15 000 samples are 0.45 MB; 256 MiB is about 8 million CSV rows.
MAX_SIGNAL_BYTES = 256 << 20
#: Samples of one record (WAV frames × channels, scope-CSV rows): 16.8 M, 268 MB as a float64 (t, v) pair.
MAX_SIGNAL_SAMPLES = 1 << 24
#: Arrays of an NPZ signal once decompressed: no more than an uncompressed file within MAX_SIGNAL_BYTES holds.
MAX_SIGNAL_ARRAY_BYTES = MAX_SIGNAL_BYTES
#: Scene and spec TOML files: the schema has fewer than 40 keys.
MAX_TOML_BYTES = 1 << 20
#: Calibration table files on disk, and the total size of their arrays once decompressed.
MAX_TABLE_FILE_BYTES = 256 << 20
MAX_TABLE_ARRAY_BYTES = 1 << 30
#: Snapshot archives (``plot snapshots``), file and decompressed arrays.
MAX_SNAPSHOT_FILE_BYTES = 2 << 30
MAX_SNAPSHOT_ARRAY_BYTES = 2 << 30
#: Values per calibration grid axis, and simulations per calibration.
MAX_GRID_POINTS = 10_000
MAX_RUNS = 100_000
#: Template samples per calibrated echo.
MAX_TEMPLATE_SAMPLES = 100_000
#: Integration work of one simulation (grain-steps: grains integrated, summed over steps); about 10 min of
#: srkn4 at ~6 ns per grain-step on one core. The paper's chain needs ~2e7.
MAX_GRAIN_STEPS = 1e11
#: Runs above this many grain-steps get a warning with their estimated time.
WARN_GRAIN_STEPS = 1e10
#: Seconds per grain-step used for time estimates (srkn4 on one core of a 2020s laptop).
SECONDS_PER_GRAIN_STEP = 6e-9


def _physical_memory() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 24 << 30


#: Default memory limit of one simulation or calibration: 8 GiB, or a third of the RAM if that is less.
DEFAULT_MAX_MEMORY = min(8 << 30, _physical_memory() // 3)


def size_text(n: float) -> str:
    """Bytes as a short human-readable size (``"7.5 GiB"``)."""
    for unit, shift in (("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if n >= 1 << shift:
            return f"{n / (1 << shift):.3g} {unit}"
    return f"{n:.0f} B"


def open_regular(path, limit: int, what: str, error: type[Exception]):
    """Open ``path`` for reading as a binary file object, refusing non-regular files and oversized ones.

    The file is opened without blocking (a FIFO with no writer neither hangs nor is read), then checked on its
    descriptor, so what is checked is what is read.

    Parameters
    ----------
    path : path-like
    limit : int
        Largest size accepted (bytes).
    what : str
        What the file is, for messages (``"scene file"``).
    error : type
        The typed error to raise.

    Returns
    -------
    file object
        Opened ``rb``; the caller closes it.
    """
    name = repr(os.fspath(path))
    if len(name) > 200:
        name = name[:199] + "…"
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{what} {name} does not exist (no such file)") from None
    except IsADirectoryError:
        raise error(f"{what} {name} is a directory, not a file") from None
    except OSError as exc:
        raise error(f"cannot read {what} {name}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise error(f"{what} {name} is a directory, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{what} {name} is not a regular file (a device, FIFO or socket); give a file")
        if st.st_size > limit:
            raise error(f"{what} {name} is {size_text(st.st_size)}; the limit is {size_text(limit)}")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular(path, limit: int, what: str, error: type[Exception]) -> bytes:
    """The bytes of the regular file ``path`` (at most ``limit``), see :func:`open_regular`; a read error
    (``EIO``, ...) raises ``error`` naming the file."""
    fh = open_regular(path, limit, what, error)
    try:
        with fh:
            # Sized by the file, not the limit: read(limit + 1) would allocate the whole limit for any file.
            size = os.fstat(fh.fileno()).st_size
            data = fh.read(min(size, limit) + 1)
            if len(data) > size:
                data += fh.read(limit + 1 - len(data))
    except OSError as exc:
        name = repr(os.fspath(path))[:200]
        raise error(f"cannot read {what} {name}: {exc.strerror or exc}") from None
    if len(data) > limit:       # grew while we read it
        raise error(f"{what} {os.fspath(path)!r} is larger than the limit {size_text(limit)}")
    return data


def npz_members(fh, what: str, error: type[Exception]) -> dict:
    """Shape and dtype of every ``.npy`` member of an open ``.npz`` file, read from the headers only.

    Lets a reader check shapes against what it expects, and the total size against a limit, before numpy
    allocates what a (possibly tiny, compressed) file declares.

    Returns
    -------
    dict
        Member name (without ``.npy``) → ``(shape, dtype)``; an empty dict if ``fh`` is not a zip archive.
    """
    import zipfile

    import numpy as np

    out = {}
    try:
        with zipfile.ZipFile(fh) as zf:
            for info in zf.infolist():
                if not info.filename.endswith(".npy"):
                    continue
                with zf.open(info) as member:
                    version = np.lib.format.read_magic(member)
                    if version == (1, 0):
                        shape, _, dtype = np.lib.format.read_array_header_1_0(member)
                    else:
                        shape, _, dtype = np.lib.format.read_array_header_2_0(member)
                out[info.filename[:-4]] = (tuple(int(x) for x in shape), dtype)
    except zipfile.BadZipFile:
        return {}
    except (ValueError, OSError, EOFError, RuntimeError, NotImplementedError) as exc:
        raise error(f"{what} is not a readable archive ({str(exc).splitlines()[0] if str(exc) else exc!r})"
                    ) from None
    finally:
        fh.seek(0)
    return out


def members_bytes(members: dict) -> int:
    """Total decompressed size of the members returned by :func:`npz_members` (bytes)."""
    import math

    return sum(math.prod(shape) * dtype.itemsize for shape, dtype in members.values())
