"""Tests of minefinder._atomic: files appear complete or not at all."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from minefinder import _atomic
from minefinder._atomic import atomic_path, atomic_write_bytes, atomic_write_text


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
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o666 & ~_atomic._UMASK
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
