"""The checkpoint folder's manifest: written at creation, earlier versions' recognised, others refused."""

from __future__ import annotations

import json

import pytest

from minefinder.base.errors import CalibrationError
from minefinder.calibrate import manifest, sweep

DIGEST = "a" * 64


def test_a_new_folder_carries_the_manifest_with_format_version_and_digest(tmp_path):
    parts = tmp_path / "t.npz.parts"
    ck = sweep.Checkpoint(parts, DIGEST, description="minefinder calibrate -> t.npz")
    try:
        found = json.loads((parts / "manifest.json").read_text())
        assert found["format"] == manifest.FORMAT_NAME == "minefinder-checkpoint"
        assert found["version"] == manifest.FORMAT_VERSION == 1
        assert found["digest"] == DIGEST and found["description"] == "minefinder calibrate -> t.npz"
    finally:
        ck.release()


def test_an_earlier_versions_folder_is_resumed_and_its_manifest_upgraded(tmp_path):
    parts = tmp_path / "t.npz.parts"
    ck = sweep.Checkpoint(parts, DIGEST)
    ck.save("point-000-0000-000", {"x": [1.0]})
    ck.release()
    legacy = {"digest": DIGEST, "description": "old", "created": "2025-01-01T00:00:00+0000"}
    (parts / "manifest.json").write_text(json.dumps(legacy))          # as earlier versions wrote it
    ck = sweep.Checkpoint(parts, DIGEST, resume=True)
    try:
        assert ck.load("point-000-0000-000")["x"].tolist() == [1.0]
        found = json.loads((parts / "manifest.json").read_text())
        assert found["format"] == manifest.FORMAT_NAME and found["created"] == legacy["created"]
    finally:
        ck.release()


def test_a_newer_manifest_version_is_refused_naming_the_folder(tmp_path):
    parts = tmp_path / "t.npz.parts"
    parts.mkdir()
    (parts / "manifest.json").write_text(json.dumps({"format": manifest.FORMAT_NAME, "version": 99,
                                                     "digest": DIGEST}))
    with pytest.raises(CalibrationError, match="version 99") as info:
        sweep.Checkpoint(parts, DIGEST)
    assert "t.npz.parts" in str(info.value) and info.value.parameter == "out"
    assert sorted(p.name for p in parts.iterdir()) == ["manifest.json"]       # no lock left in it


def test_a_start_killed_before_its_manifest_is_taken_over(tmp_path):
    parts = tmp_path / "t.npz.parts"
    parts.mkdir()
    (parts / "lock").write_text(json.dumps({"pid": 1, "host": "h", "digest": DIGEST, "started": "x"}))
    ck = sweep.Checkpoint(parts, DIGEST)
    try:
        assert json.loads((parts / "manifest.json").read_text())["digest"] == DIGEST
    finally:
        ck.release()


def test_a_lock_that_is_a_link_is_refused(tmp_path):
    parts = tmp_path / "t.npz.parts"
    sweep.Checkpoint(parts, DIGEST).release()
    target = tmp_path / "precious.txt"
    target.write_text("precious")
    (parts / "lock").unlink(missing_ok=True)
    (parts / "lock").symlink_to(target)
    with pytest.raises(CalibrationError, match="not a minefinder checkpoint folder"):
        sweep.Checkpoint(parts, DIGEST)
    assert target.read_text() == "precious"


def test_removing_the_folder_deletes_only_this_tools_files(tmp_path):
    parts = tmp_path / "t.npz.parts"
    ck = sweep.Checkpoint(parts, DIGEST)
    ck.save("pristine-000", {"x": [1.0]})
    (parts / "added-meanwhile.txt").write_text("someone's")          # appeared while the sweep ran
    ck.remove()
    assert sorted(p.name for p in parts.iterdir()) == ["added-meanwhile.txt"]
    ck = sweep.Checkpoint(tmp_path / "u.npz.parts", DIGEST)
    ck.save("pristine-000", {"x": [1.0]})
    ck.remove()
    assert not (tmp_path / "u.npz.parts").exists()
