"""``--video`` is protected like ``--out`` and ``--log`` (issue 16 case 5): it is written to a hidden
``.<name>.partial<suffix>`` and moved onto the target at the end, so an existing video survives a
run that fails before its first frame and a killed run; and every output is checked for being a
file of its own (and not an input) before anything is opened, whatever the spelling."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from caftrack.foundation.atomic import PartialFile, check_distinct
from caftrack.foundation.errors import BoxError, OutputError
from caftrack.io.frames import open_source
from caftrack.io.run_loop import run_tracker
from caftrack.io.video import AnnotatedVideoWriter
from test_cli_track import CLIP, StubTracker, copy_clip, one_line_error, run, video_frames


@pytest.fixture
def stub(monkeypatch):
    import caftrack.cli.track as track_mod

    StubTracker.made = []
    monkeypatch.setattr(track_mod, "make_tracker", StubTracker)
    return StubTracker


def an_old_video(path: Path, frames: int = 3) -> bytes:
    with AnnotatedVideoWriter(path, 10, (64, 48)) as vw:
        for i in range(frames):
            vw.write(np.full((48, 64, 3), 40 * i, np.uint8))
    return path.read_bytes()


def test_the_video_is_written_to_a_partial_file_and_moved_at_the_end(tmp_path):
    path = tmp_path / "v.mp4"
    old = an_old_video(path)
    vw = AnnotatedVideoWriter(path, 10, (64, 48))
    assert vw.partial == tmp_path / ".v.mp4.partial.mp4" and vw.partial.exists()
    vw.write(np.zeros((48, 64, 3), np.uint8))
    assert path.read_bytes() == old  # still the old video while the new one is written
    vw.close()
    assert not vw.partial.exists() and video_frames(path) == 1
    empty = AnnotatedVideoWriter(path, 10, (64, 48))
    empty.close()  # no frame written: the target is left as it was
    assert video_frames(path) == 1 and not empty.partial.exists()


class FailsInInit(StubTracker):
    def init(self, frame, box):
        raise BoxError("this box cannot be tracked")


def test_a_run_that_fails_before_its_first_frame_keeps_the_old_video(tmp_path):
    video, out = tmp_path / "v.avi", tmp_path / "o.txt"
    old = an_old_video(video)
    out.write_text("older boxes\n")
    with pytest.raises(BoxError):
        run_tracker(FailsInInit(), open_source(CLIP), max_frames=4, results_path=out, video_path=video,
                    progress=False)
    assert video.read_bytes() == old and out.read_text() == "older boxes\n"
    assert not list(tmp_path.glob(".*partial*"))
    res = run_tracker(StubTracker(), open_source(CLIP), max_frames=4, video_path=video, progress=False)
    assert res.outputs["video"] == video and video_frames(video) == 4  # a run that tracks replaces it


_SLOW_RUN = """
import sys, time
sys.path.insert(0, {tests!r})
from test_cli_track import StubTracker
from caftrack.io.frames import open_source
from caftrack.io.run_loop import run_tracker

class Slow(StubTracker):
    def update(self, frame):
        time.sleep(0.05)
        return super().update(frame)

run_tracker(Slow(), open_source({clip!r}), video_path={video!r}, progress=False)
"""


def test_a_killed_run_leaves_the_old_video_intact(tmp_path):
    video = tmp_path / "v.avi"
    old = an_old_video(video)
    partial = tmp_path / ".v.avi.partial.avi"
    code = _SLOW_RUN.format(tests=str(Path(__file__).parent), clip=str(CLIP), video=str(video))
    proc = subprocess.Popen([sys.executable, "-c", code])
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not (partial.exists() and partial.stat().st_size > 20000):
            time.sleep(0.01)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert partial.exists() and video.read_bytes() == old


@pytest.mark.parametrize("outputs", [
    {"--out": "s.mp4", "--video": "s.mp4"},
    {"--out": "same.txt", "--log": "same.txt"},
    {"--out": "same.txt", "--log": "link.txt"},  # a symbolic link to same.txt
    {"--out": "same.txt", "--log": "sub/../same.txt"},
    {"--log": "f.csv", "--video": "hard.avi", "--out": "o.txt", "extra": "hard link"},
    {"--out": "seq/img/0002.jpg"},  # a frame of the source (a copy of the clip)
])
def test_outputs_that_are_one_file_are_refused_before_anything_is_opened(stub, tmp_path, capfd, monkeypatch,
                                                                          outputs):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    (tmp_path / "same.txt").write_text("kept\n")
    os.symlink("same.txt", tmp_path / "link.txt")
    outputs = dict(outputs)
    if outputs.pop("extra", None):
        an_old_video(tmp_path / "hard.avi")
        os.link(tmp_path / "hard.avi", tmp_path / "f.csv")  # --log is the video, under another name
    seq = copy_clip(tmp_path, 5)
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    args = ["track", seq, "--frames", 3]
    for opt, p in outputs.items():
        args += [opt, p]
    code, _, err = run(args, capfd)
    line = one_line_error(err)
    assert code == 2 and ("are one file" in line or "must not overwrite what is read" in line)
    assert ".partial" not in line
    assert not stub.made or not hasattr(stub.made[0], "box")  # nothing tracked
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before
    assert not list(tmp_path.rglob(".*"))


def test_check_distinct_accepts_distinct_outputs(tmp_path):
    check_distinct({"results file": tmp_path / "a.txt", "log": tmp_path / "a.csv", "video": None},
                   {"source video": tmp_path / "clip.mp4"})
    with pytest.raises(OutputError, match="the results file and the log are one file"):
        check_distinct({"results file": tmp_path / "a.txt", "log": tmp_path / "x" / ".." / "a.txt"})


def test_a_commit_never_names_a_partial_file_that_is_not_there(tmp_path):
    f = PartialFile(tmp_path / "o.txt", "results file")
    f.write("1,2,3,4\n")
    f.partial.unlink()  # e.g. removed by another program
    with pytest.raises(OutputError) as info:
        f.commit()
    assert "is gone" in str(info.value) and "kept in" not in str(info.value)


def test_the_summary_shows_the_init_apart_from_the_frame_rate():
    """The first frame's seconds are the tracker's init (first-frame training included): the summary
    shows them apart, and the frame rate is over the frames after it (issue 27: a multi-second init
    folded into frames/s made short clips read 2-3 frames/s)."""
    from caftrack.io.run_loop import RunResult
    from caftrack.io.track_log import LogRow

    rows = [LogRow(1, 0, 0, 10, 10, seconds=2.0)] + [LogRow(i, 0, 0, 10, 10, seconds=0.01) for i in range(2, 12)]
    result = RunResult(name="clip", rows=rows, settings={"autoencoder.precision": "float32 (auto)"})
    assert result.init_seconds == 2.0
    assert result.update_fps == pytest.approx(100.0)
    assert result.mean_fps == pytest.approx(11 / 2.1)  # init and updates together, as before
    line = result.summary()
    assert "init 2000 ms" in line and "100.0 frames/s after it" in line
    assert "autoencoder.precision=float32 (auto)" in line and "\n" not in line
    single = RunResult(name="clip", rows=rows[:1])
    assert single.summary() == "clip: 1 frames, init 2000 ms"
