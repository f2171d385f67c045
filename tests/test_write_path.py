"""The write path's guarantees (foundation/atomic.py, issue 29 cases 1-4 and 6): a special file is
never replaced, an annotation file is an input, a partial file is never written through a planted
symbolic link, two runs on one output do not mix, and an interrupted run keeps the old outputs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from caftrack.foundation.atomic import PartialFile, atomic_write_text, check_target
from caftrack.foundation.errors import OutputError
from caftrack.io.video import AnnotatedVideoWriter
from test_cli_track import CLIP, StubTracker, copy_clip, one_line_error, run


@pytest.fixture
def stub(monkeypatch):
    import caftrack.cli.track as track_mod

    StubTracker.made = []
    monkeypatch.setattr(track_mod, "make_tracker", StubTracker)
    return StubTracker


def test_a_fifo_or_a_device_is_refused_never_replaced(stub, tmp_path, capfd):
    """Case 1: ``--out D/null --log D/fifo`` used to rename regular files over both."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="is a FIFO"):
        PartialFile(fifo, "log")
    with pytest.raises(OutputError, match="is a FIFO"):
        atomic_write_text(fifo, "x\n")
    with pytest.raises(OutputError, match="is a FIFO"):
        check_target(fifo, "video")
    code, _, err = run(["track", CLIP / "img", "--box", "10,20,30,40", "--frames", 3,
                        "--out", tmp_path / "b.txt", "--log", fifo], capfd)
    assert code == 2 and "is a FIFO" in one_line_error(err)
    assert Path(fifo).is_fifo() and not (tmp_path / "b.txt").exists()
    assert not list(tmp_path.glob(".*partial*"))
    with pytest.raises(OutputError, match="character device"):
        check_target("/dev/null", "results file")  # what root's --out /dev/null used to replace
    assert Path("/dev/null").is_char_device()


def test_a_video_onto_a_fifo_is_refused(tmp_path):
    fifo = tmp_path / "v.mp4"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="is a FIFO"):
        AnnotatedVideoWriter(fifo, 10, (64, 48))
    assert fifo.is_fifo()


def test_an_output_onto_the_ground_truth_is_refused(stub, tmp_path, capfd):
    """Case 2: ``track Seq --out Seq/groundtruth_rect.txt`` overwrote the ground truth."""
    seq = copy_clip(tmp_path, 4)
    gt = seq / "groundtruth_rect.txt"
    before = gt.read_bytes()
    for opt in ("--out", "--log"):
        code, _, err = run(["track", seq, "--frames", 3, opt, gt], capfd)
        line = one_line_error(err)
        assert code == 2 and "must not overwrite what is read" in line and "annotation" in line
        assert gt.read_bytes() == before


def test_a_planted_link_at_the_partial_file_is_not_followed(tmp_path):
    """Case 3: ``OUT/.r.txt.partial -> ../victim.txt`` made the run overwrite the victim."""
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    os.symlink("../victim.txt", out / ".r.txt.partial")
    f = PartialFile(out / "r.txt", "results file")
    f.write("1,2,3,4\n")
    f.commit()
    assert victim.read_text() == "precious\n"
    assert (out / "r.txt").read_text() == "1,2,3,4\n" and not (out / "r.txt").is_symlink()
    # the same for the video's partial file
    os.symlink("../victim.txt", out / ".v.avi.partial.avi")
    with AnnotatedVideoWriter(out / "v.avi", 10, (64, 48)) as vw:
        import numpy as np

        vw.write(np.zeros((48, 64, 3), np.uint8))
    assert victim.read_text() == "precious\n" and not (out / "v.avi").is_symlink()


def test_a_second_run_on_one_output_is_refused_and_the_first_keeps_its_lines(tmp_path):
    """Case 4: two runs on one ``--out``: the first reported success over the second's boxes."""
    target = tmp_path / "r.txt"
    first = PartialFile(target, "results file")
    first.write("first\n")
    with pytest.raises(OutputError, match="being written by another run"):
        PartialFile(target, "results file")
    first.write("first again\n")
    first.commit()
    assert target.read_text() == "first\nfirst again\n"
    second = PartialFile(target, "results file")  # once the first is done, a new run may write it
    second.write("second\n")
    second.commit()
    assert target.read_text() == "second\n"


_SLOW_TRACK = """
import sys, time
sys.path.insert(0, {tests!r})
from test_cli_track import StubTracker
import caftrack.cli.track as track_mod
from caftrack.cli import main

class Slow(StubTracker):
    def update(self, frame):
        time.sleep(0.05)
        return super().update(frame)

track_mod.make_tracker = Slow
sys.exit(main(["track", {clip!r}, "--box", "10,20,30,40", "--out", {out!r}, "--log", {log!r}]))
"""


def test_ctrl_c_keeps_the_earlier_outputs_and_says_where_the_new_lines_are(tmp_path):
    """Case 6: Ctrl-C during ``track --out EXISTING`` replaced the complete outputs by the truncated run."""
    out, log = tmp_path / "b.txt", tmp_path / "f.csv"
    out.write_text("old boxes\n")
    log.write_text("old log\n")
    code = _SLOW_TRACK.format(tests=str(Path(__file__).parent), clip=str(CLIP / "img"), out=str(out), log=str(log))
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True)
    partial = tmp_path / ".b.txt.partial"
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not (partial.exists() and len(partial.read_text().splitlines()) >= 3):
            time.sleep(0.01)
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert out.read_text() == "old boxes\n" and log.read_text() == "old log\n"
    assert len(partial.read_text().splitlines()) >= 3
    assert "interrupted after" in err and f"{out} kept" in err and str(partial) in err


def _track_under_file_size_limit(tmp_path, blocks: int, *outputs: str) -> subprocess.CompletedProcess:
    """``caftrack track`` (OpenCV KCF: no torch) on the bundled clip with files capped at ``blocks``
    KiB (``ulimit -f``, as a full disk would stop them); Python ignores SIGXFSZ, so writes fail with EFBIG."""
    import resource

    def cap():
        resource.setrlimit(resource.RLIMIT_FSIZE, (blocks * 1024, blocks * 1024))

    entry = "import sys; from caftrack.cli import main; sys.exit(main())"
    cmd = [sys.executable, "-c", entry, "track", str(CLIP), "--tracker", "opencv-kcf", *outputs]
    return subprocess.run(cmd, capture_output=True, text=True, preexec_fn=cap, timeout=120, cwd=tmp_path)


def test_a_log_that_cannot_grow_names_its_file_and_where_its_lines_are(tmp_path):
    """Issue 29 case 19: 'File too large' named no file and left the .partial file unmentioned."""
    out, log = tmp_path / "b.txt", tmp_path / "f.csv"
    res = _track_under_file_size_limit(tmp_path, 1, "--out", str(out), "--log", str(log))
    assert res.returncode == 2
    line = one_line_error(res.stderr)
    assert f"log {log}" in line and "File too large" in line and str(tmp_path / ".f.csv.partial") in line
    assert not log.exists() and (tmp_path / ".f.csv.partial").stat().st_size > 0


def test_a_video_that_cannot_be_written_is_an_error_and_keeps_the_old_one(tmp_path):
    """Issue 29 case 18: FFmpeg's 'Failed to write frame', the truncated video moved onto the target, exit 0."""
    video = tmp_path / "v.mp4"
    video.write_bytes(b"an older video")
    res = _track_under_file_size_limit(tmp_path, 2, "--video", str(video))
    assert res.returncode == 2
    line = one_line_error(res.stderr)
    assert f"video {video}: frame" in line and "could not be written" in line and ".v.mp4.partial.mp4" in line
    assert video.read_bytes() == b"an older video"


def test_vot_log_onto_a_fifo_is_refused(tmp_path):
    from caftrack.integrations.vot import _FrameLog

    fifo = tmp_path / "log.csv"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="is a FIFO"):
        _FrameLog(fifo, ("gray",))
