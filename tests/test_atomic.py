"""caftrack.foundation.atomic: temporary file in the same folder, then os.replace."""

from __future__ import annotations

import os
import stat

import pytest

from caftrack.foundation.atomic import atomic_path, atomic_write_text


def test_target_appears_only_on_success(tmp_path):
    target = tmp_path / "Seq.txt"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path
        assert tmp.name.startswith(".Seq.txt.") and tmp.name.endswith(".tmp")
        tmp.write_text("new\n")
        assert not target.exists()  # nothing at the target while the block runs
        assert tmp.is_file()
    assert target.read_text() == "new\n"
    assert os.listdir(tmp_path) == ["Seq.txt"]
    assert stat.S_IMODE(target.stat().st_mode) == 0o644


def test_exception_keeps_old_file_and_removes_tmp(tmp_path):
    target = tmp_path / "Seq.txt"
    target.write_text("old\n")
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_path(target) as tmp:
            tmp.write_text("half-writ")
            raise RuntimeError("boom")
    assert target.read_text() == "old\n"
    assert os.listdir(tmp_path) == ["Seq.txt"]


def test_exception_without_old_file_leaves_nothing(tmp_path):
    target = tmp_path / "x.png"
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target):
            raise KeyboardInterrupt
    assert os.listdir(tmp_path) == []


def test_tmp_name_matches_runner_leftover_cleanup(tmp_path):
    # the benchmark runner removes ".<Seq>.*" in a job folder before rerunning the job
    with atomic_path(tmp_path / "SynB.times.txt") as tmp:
        assert tmp in set(tmp_path.glob(".SynB.*"))


def test_atomic_write_text_replaces_and_mkdir(tmp_path):
    target = tmp_path / "a" / "b" / "report.md"
    with pytest.raises(FileNotFoundError):
        atomic_write_text(target, "x")
    assert not (tmp_path / "a").exists()
    assert atomic_write_text(target, "line 1\nline 2\n", mkdir=True) == target
    assert target.read_bytes() == b"line 1\nline 2\n"
    atomic_write_text(target, "\u00e9\n")
    assert target.read_bytes() == "\u00e9\n".encode("utf-8")
    assert os.listdir(target.parent) == ["report.md"]
