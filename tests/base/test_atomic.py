"""Tests of minefinder.base.atomic: files appear complete or not at all."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from minefinder.base.atomic import atomic_path, atomic_paths, atomic_write_bytes, atomic_write_text, check_outputs
from minefinder.base.errors import OutputError


def listing(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def test_atomic_path_success_and_suffix(tmp_path: Path) -> None:
    target = tmp_path / "plot.png"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path
        assert tmp.suffix == ".png"
        assert tmp.name.startswith(".plot.")
        assert tmp.exists() and not target.exists()
        tmp.write_bytes(b"data")
    assert target.read_bytes() == b"data"
    assert listing(tmp_path) == ["plot.png"]


@pytest.mark.parametrize("exc_type", [ValueError, KeyboardInterrupt])
def test_atomic_path_failure_cleans_up(tmp_path: Path, exc_type: type[BaseException]) -> None:
    target = tmp_path / "table.npz"
    target.write_bytes(b"old")
    with pytest.raises(exc_type):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"half written")
            raise exc_type("boom")
    assert target.read_bytes() == b"old"
    assert listing(tmp_path) == ["table.npz"]


def test_atomic_path_body_removed_temp(tmp_path: Path) -> None:
    target = tmp_path / "x.bin"
    with pytest.raises(FileNotFoundError):
        with atomic_path(target) as tmp:
            tmp.unlink()
    assert listing(tmp_path) == []


def test_atomic_write_bytes_and_text(tmp_path: Path) -> None:
    target = tmp_path / "out.bin"
    assert atomic_write_bytes(target, b"one") == target
    assert atomic_write_bytes(target, b"two") == target
    assert target.read_bytes() == b"two"
    text_target = tmp_path / "out.txt"
    atomic_write_text(text_target, "caf\xe9\nline\n")
    assert text_target.read_bytes() == "caf\xe9\nline\n".encode()
    assert listing(tmp_path) == ["out.bin", "out.txt"]
    with pytest.raises(FileNotFoundError):
        atomic_write_bytes(tmp_path / "no" / "such" / "dir.bin", b"x")


@pytest.mark.skipif(os.name != "posix", reason="POSIX permission bits")
def test_atomic_permissions(tmp_path: Path) -> None:
    fresh = atomic_write_bytes(tmp_path / "fresh", b"x")
    probe = tmp_path / "probe"                 # the kernel applies the umask to a plain 0o666 creation
    os.close(os.open(probe, os.O_CREAT | os.O_WRONLY, 0o666))
    assert stat.S_IMODE(fresh.stat().st_mode) == stat.S_IMODE(probe.stat().st_mode)
    kept = tmp_path / "kept"
    kept.write_bytes(b"old")
    kept.chmod(0o640)
    atomic_write_bytes(kept, b"new")
    assert stat.S_IMODE(kept.stat().st_mode) == 0o640
    readonly = tmp_path / "readonly"
    readonly.write_bytes(b"old")
    readonly.chmod(0o444)
    atomic_write_bytes(readonly, b"new")  # replacing a read-only file works (directory is writable)
    assert readonly.read_bytes() == b"new"
    assert stat.S_IMODE(readonly.stat().st_mode) == 0o444


# -- outputs that are not plain files ------------------------------------------------------------------------
def test_symlink_target_is_refused_and_kept(tmp_path: Path) -> None:
    (tmp_path / "precious").write_bytes(b"keep")
    os.symlink("precious", tmp_path / "link")
    with pytest.raises(OSError, match="symbolic link"):
        atomic_write_bytes(tmp_path / "link", b"new")
    assert os.readlink(tmp_path / "link") == "precious" and (tmp_path / "precious").read_bytes() == b"keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "precious"]


def test_directory_target_is_refused(tmp_path: Path) -> None:
    (tmp_path / "d").mkdir()
    with pytest.raises(IsADirectoryError, match="directory"):
        atomic_write_bytes(tmp_path / "d", b"x")


def test_fifo_with_reader_is_written_through(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)     # a reader exists: the writer streams into the pipe
    try:
        atomic_write_bytes(fifo, b"through the pipe")
        got.append(os.read(fd, 100))
    finally:
        os.close(fd)
    assert got == [b"through the pipe"] and stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def test_fifo_without_reader_is_refused_not_waited_on(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="no reader"):
        atomic_write_bytes(fifo, b"x")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_errors_name_the_target_not_the_temporary_file(tmp_path: Path) -> None:
    with pytest.raises(OSError) as exc:
        atomic_write_bytes(tmp_path / "missing" / "out.csv", b"x")
    assert exc.value.filename == str(tmp_path / "missing" / "out.csv") and ".tmp" not in str(exc.value)


def test_char_device_is_written_through_and_enospc_names_it(tmp_path: Path) -> None:
    dev = tmp_path / "full"
    try:
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 7))      # a clone of /dev/full, in tmp_path
    except OSError as exc:
        pytest.skip(f"cannot create a device node here ({exc})")
    with pytest.raises(OSError) as exc:
        atomic_write_bytes(dev, b"x" * 100_000)
    assert exc.value.filename == str(dev) and "space" in exc.value.strerror.lower()
    assert stat.S_ISCHR(os.lstat(dev).st_mode) and os.lstat(dev).st_rdev == os.makedev(1, 7)


@pytest.mark.parametrize("outputs,inputs,match", [
    ({"out": "s.toml"}, {"scene": "s.toml"}, "same file as the input"),
    ({"out": "sub/../s.toml"}, {"scene": "s.toml"}, "same file as the input"),
    ({"out": "hard.toml"}, {"scene": "s.toml"}, "same file as the input"),
    ({"out": "x.npz", "snapshots": "x.npz"}, {}, "same file as the output"),
    ({"out": "new/"}, {}, "names a directory"),
    ({"out": "missing/x.csv"}, {}, "does not exist"),
    ({"out": "s.toml/x.csv"}, {}, "not a directory"),
])
def test_check_outputs_refuses(tmp_path: Path, monkeypatch, outputs, inputs, match) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text("x")
    (tmp_path / "sub").mkdir()
    os.link(tmp_path / "s.toml", tmp_path / "hard.toml")
    with pytest.raises(OutputError, match=match) as exc:
        check_outputs(outputs, inputs)
    assert exc.value.parameter in outputs


def test_check_outputs_accepts_fresh_names_and_shared_devices(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    check_outputs({"out": "a.csv", "snapshots": "b.npz"}, {"scene": "s.toml", "table": None})
    check_outputs({"out": os.devnull, "snapshots": os.devnull})      # only looked at, never written


def test_import_changes_no_process_state():
    """Importing the module sets no umask (another thread could create files under a wrong mask meanwhile)."""
    code = ("import os\n"
            "calls = []\n"
            "real = os.umask\n"
            "os.umask = lambda m: calls.append(m) or real(m)\n"
            "import minefinder.base.atomic\n"
            "print(len(calls))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "0"


@pytest.mark.skipif(not hasattr(signal, "pthread_kill"), reason="POSIX signals")
@pytest.mark.parametrize("other_thread", [False, True], ids=["alone", "beside-a-thread"])
@pytest.mark.parametrize("nested", [False, True], ids=["one", "inside-atomic_paths"])
def test_a_signal_right_after_the_temporary_is_made_leaves_no_file(tmp_path: Path, monkeypatch, nested,
                                                                   other_thread) -> None:
    """``^C`` (or SIGTERM made an interrupt) the instant the temporary exists: it is raised where the
    cleanup sees it, so no temporary file stays behind (a fresh-clone CI run once found one). With another
    thread alive (a worker pool's), the kernel hands the signal to that thread, and Python still runs its
    handler in the main thread at once: a signal mask of the main thread alone did not hold it."""
    import threading

    stop = threading.Event()
    worker = threading.Thread(target=stop.wait, daemon=True)
    if other_thread:
        worker.start()
    real = tempfile.mkstemp

    def mkstemp_then_interrupt(*args, **kwargs):
        made = real(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGINT)        # delivered before the caller's next line runs
        return made

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        if nested:
            with atomic_paths(tmp_path / "a.csv", tmp_path / "b.png"):
                pass
        else:
            with atomic_path(tmp_path / "a.csv"):
                pass
    stop.set()
    assert list(tmp_path.iterdir()) == []
