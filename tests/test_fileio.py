"""Atomic writes: complete or absent, shared file mode, folders created."""

import os
import stat

import pytest

import learch.core.fileio as fileio


def test_write_atomic_writes_text_and_bytes(tmp_path):
    target = fileio.write_atomic(tmp_path / "sub" / "a.txt", "héllo")
    assert target.read_bytes() == "héllo".encode()
    fileio.write_atomic(target, b"\x00\x01")
    assert target.read_bytes() == b"\x00\x01"
    assert stat.S_IMODE(os.stat(target).st_mode) == fileio.FILE_MODE
    assert sorted(p.name for p in target.parent.iterdir()) == ["a.txt"]


def test_interrupted_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "model.json"
    target.write_text("old")

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(fileio.os, "replace", broken_replace)
    with pytest.raises(OSError, match="No space left"):
        fileio.write_atomic(target, "new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["model.json"]
