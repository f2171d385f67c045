"""``caftrack track`` never loses what it tracked: every output is checked before the first
frame, boxes and log rows are written (flushed) as the run goes and moved onto the targets at
the end, a truncated JPEG stops the run with one line, and the small crashes of issue 8 are
one-line errors. Uses the stand-in tracker of test_cli_track."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from caftrack.foundation.errors import OutputError
from caftrack.io.frames import open_source
from caftrack.io.results import read_boxes
from caftrack.io.run_loop import run_tracker
from caftrack.io.track_log import read_track_log
from test_cli_track import CLIP, StubTracker, copy_clip, one_line_error, run, stub_line


@pytest.fixture
def stub(monkeypatch):
    """test_cli_track's stand-in tracker, patched in for ``caftrack.cli.track.make_tracker``."""
    import caftrack.cli.track as track_mod

    StubTracker.made = []
    monkeypatch.setattr(track_mod, "make_tracker", StubTracker)
    return StubTracker


def test_truncated_jpeg_stops_the_run_and_keeps_the_boxes_before_it(stub, tmp_path, capfd):
    """Issue 8 case 3: 20 frames of the clip, the 10th cut to 2000 bytes."""
    seq = copy_clip(tmp_path, 20)
    frame = seq / "img" / "0010.jpg"
    frame.write_bytes(frame.read_bytes()[:2000])
    out, log = tmp_path / "o.txt", tmp_path / "f.csv"
    code, so, err = run(["track", seq, "--out", out, "--log", log], capfd)
    assert code == 2
    line = one_line_error(err)
    assert "frame 10" in line and "0010.jpg is a truncated JPEG" in line
    assert out.read_text().splitlines() == [stub_line(i) for i in range(9)]
    assert len(read_track_log(log)) == 9
    assert not list(tmp_path.glob(".*.partial"))


@pytest.mark.parametrize("which", ["--out", "--log", "--video"])
def test_unwritable_output_fails_before_the_first_frame(stub, tmp_path, capfd, which):
    """Issue 8 case 2: the check comes before tracking, and no other output is left behind."""
    blocker = tmp_path / "a-file"
    blocker.write_text("a file, so nothing can be created under it\n")
    paths = {"--out": tmp_path / "o.txt", "--log": tmp_path / "f.csv", "--video": tmp_path / "v.avi"}
    paths[which] = blocker / ("x" + paths[which].suffix)
    args = ["track", CLIP, "--frames", 5]
    for opt, p in paths.items():
        args += [opt, p]
    code, _, err = run(args, capfd)
    assert code == 2
    line = one_line_error(err)
    assert str(paths[which]) in line and ("cannot be written" in line or "cannot be opened" in line)
    assert not hasattr(stub.made[0], "box")  # never initialised: nothing was tracked
    assert not any(p.exists() for opt, p in paths.items() if opt != which)
    assert not list(tmp_path.glob(".*.partial"))


def test_out_that_is_a_folder_is_refused_up_front(stub, tmp_path, capfd):
    (tmp_path / "d").mkdir()
    code, _, err = run(["track", CLIP, "--frames", 3, "--out", tmp_path / "d"], capfd)
    assert code == 2 and "is a directory" in one_line_error(err)  # click's check
    assert not stub.made
    with pytest.raises(OutputError, match="is a folder"):  # the library's own check
        run_tracker(StubTracker(), open_source(CLIP), results_path=tmp_path / "d", progress=False)


class _Watcher(StubTracker):
    """Checks at each frame that the boxes so far are already on disk (flushed)."""

    partial: Path
    seen: list

    def update(self, frame):
        self.seen.append(len(self.partial.read_text().splitlines()))
        return super().update(frame)


def test_boxes_are_on_disk_as_the_run_goes_and_an_interrupt_keeps_them(tmp_path):
    out = tmp_path / "o.txt"
    out.write_text("an older result\n")
    tracker = _Watcher()
    tracker.partial, tracker.seen = tmp_path / ".o.txt.partial", []
    src = open_source(CLIP)
    run_tracker(tracker, src, max_frames=6, results_path=out, progress=False)
    assert tracker.seen == [1, 2, 3, 4, 5]  # frame k+1 starts with k boxes written
    assert len(read_boxes(out)) == 6 and not tracker.partial.exists()

    class Interrupted(StubTracker):
        def update(self, frame):
            if self.box[0] >= 74:  # the 4th frame (the first box is at x = 72, 0-based)
                raise KeyboardInterrupt
            return super().update(frame)

    complete = out.read_text()
    with pytest.raises(KeyboardInterrupt):
        run_tracker(Interrupted(), src, results_path=out, progress=False)
    # the complete earlier results are kept (issue 29, case 6); the interrupted run's boxes are in the partial file
    assert out.read_text() == complete
    assert tracker.partial.read_text().splitlines() == [stub_line(i) for i in range(3)]
    (tmp_path / ".o.txt.partial").unlink()
    fresh = tmp_path / "new.txt"  # without an earlier file the interrupted run's boxes are the results
    with pytest.raises(KeyboardInterrupt):
        run_tracker(Interrupted(), src, results_path=fresh, progress=False)
    assert fresh.read_text().splitlines() == [stub_line(i) for i in range(3)]


def test_a_failing_move_keeps_the_lines_in_the_partial_file(tmp_path, monkeypatch):
    out = tmp_path / "o.txt"

    def refuse(src, dst):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(os, "replace", refuse)
    res = run_tracker(StubTracker(), open_source(CLIP), max_frames=4, results_path=out, progress=False)
    assert isinstance(res.error, OutputError) and ".o.txt.partial" in str(res.error) and "4 lines" in str(res.error)
    assert len((tmp_path / ".o.txt.partial").read_text().splitlines()) == 4 and not out.exists()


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

run_tracker(Slow(), open_source({clip!r}), results_path={out!r}, progress=False)
"""


def test_a_killed_run_leaves_the_boxes_it_tracked(tmp_path):
    out = tmp_path / "o.txt"
    partial = tmp_path / ".o.txt.partial"
    code = _SLOW_RUN.format(tests=str(Path(__file__).parent), clip=str(CLIP), out=str(out))
    proc = subprocess.Popen([sys.executable, "-c", code])
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not (partial.exists() and len(partial.read_text().splitlines()) >= 5):
            time.sleep(0.01)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    lines = partial.read_text().splitlines()
    assert 5 <= len(lines) < 100 and not out.exists()
    assert lines == [stub_line(i) for i in range(len(lines))]


def test_huge_seed_is_a_one_line_error(stub, capfd):
    code, _, err = run(["track", CLIP, "--seed", "99999999999999999999", "--frames", 2], capfd)
    assert code == 2 and "--seed must be in 0..2147483647" in one_line_error(err)
    code, _, err = run(["track", CLIP, "--seed", "-1", "--frames", 2], capfd)
    assert code == 2 and "--seed" in one_line_error(err)


def test_usage_errors_are_one_line(capfd):
    code, _, err = run(["track", CLIP, "--particles", "1"], capfd)
    assert code == 2 and "--particles" in one_line_error(err)
