"""The VOT toolkit drives caftrack over TraX (caftrack.integrations.vot).

The real ``vot`` command (vot-toolkit 0.9.0, its update check against the network turned off)
runs ``caftrack vot`` from a workspace built in a temporary folder: ``vot test caf`` on the
toolkit's synthetic sequence and on a VOT-format copy of the bundled CarDark clip, and ``vot
evaluate`` of an OpenCV tracker through the ``traxpython`` protocol. The boxes must follow the
target (mean IoU against the ground truth; a box left where it started scores 0.10 on the
synthetic sequence and 0.22 on the clip). Malformed TraX input and tracker errors must close
the connection with a reason, well within a timeout.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from caftrack.foundation.boxes import iou_many
from caftrack.integrations.vot import check_line

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"
BIN = Path(sys.executable).parent


def _need_trax():
    pytest.importorskip("trax", reason="vot-trax not installed (pip install 'caftrack[toolkits]')")


def _need_vot():
    _need_trax()
    pytest.importorskip("vot", reason="vot-toolkit not installed (pip install 'caftrack[toolkits]')")


def _server_cmd(*args: str) -> list[str]:
    """``caftrack vot ARGS`` (the console script where installed, else the module)."""
    script = BIN / "caftrack"
    if script.is_file():
        return [str(script), "vot", *args]
    return [sys.executable, "-m", "caftrack.integrations.vot", *args]


def _vot(args: list[str], cwd: Path, timeout: float = 240) -> str:
    """Run the real ``vot`` CLI (its GitHub update check disabled) and return its output."""
    code = "import sys, vot.utilities.cli as c; c.check_updates = lambda: (False, None); sys.exit(c.main())"
    env = {**os.environ, "TMPDIR": str(cwd), "VOT_RESULTS_BINARY": "false", "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, env=env, capture_output=True,
                       text=True, timeout=timeout)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out[-3000:]
    return out


def _clip_sequence():
    from caftrack.bench.datasets import load_folder_sequence

    return load_folder_sequence(CLIP / "img", CLIP / "groundtruth_rect.txt", name="CarDark")


def _read_log(path: Path) -> np.ndarray:
    from caftrack.io.track_log import read_track_log

    return np.array([r.box for r in read_track_log(path)], dtype=float)


@pytest.fixture
def workspace(tmp_path):
    """A VOT workspace: trackers.ini (caf over trax, opencv-kcf over traxpython), a stack with
    one unsupervised experiment, and the clip as its dataset in VOT format."""
    _need_vot()
    from caftrack.integrations.vot_sequences import write_vot_dataset

    ws = tmp_path / "ws"
    ws.mkdir()
    write_vot_dataset([_clip_sequence()], ws / "sequences")
    cmd = " ".join(_server_cmd("--tracker", "caf", "--threads", "1", "--log", str(ws / "caf-log.csv")))
    (ws / "trackers.ini").write_text(
        "[caf]\nlabel = CAF\nprotocol = trax\n"
        f"command = {cmd}\n\n"
        "[kcf]\nlabel = KCF\nprotocol = traxpython\ncommand = caftrack.integrations.vot\n"
        f"python = {sys.executable}\nenv_caftrack_tracker = opencv-kcf\n"
    )
    (ws / "stack.yaml").write_text(
        "title: caftrack test stack\nexperiments:\n  baseline:\n    type: unsupervised\n    repetitions: 1\n"
    )
    (ws / "config.yaml").write_text("stack: stack.yaml\nregistry:\n- .\n")
    (ws / "results").mkdir()
    return ws


@pytest.mark.slow
def test_vot_test_caf_synthetic_and_clip(workspace):
    log = workspace / "caf-log.csv"
    out = _vot(["--registry", str(workspace), "test", "caf"], cwd=workspace)
    assert "Test concluded successfuly" in out and "Error" not in out, out[-2000:]
    boxes = _read_log(log)
    gt = np.loadtxt(next(workspace.glob("vot_dummy_50_*/groundtruth.txt")), delimiter=",")
    assert boxes.shape == (50, 4) and np.isfinite(boxes).all()
    iou = iou_many(boxes, gt).mean()
    assert iou > 0.6, f"CAF over TraX on the synthetic sequence: mean IoU {iou:.3f}"

    out = _vot(["--registry", str(workspace), "test", "caf", "--sequence", str(workspace / "sequences" / "CarDark")],
               cwd=workspace)
    assert "Test concluded successfuly" in out and "Error" not in out, out[-2000:]
    boxes = _read_log(log)
    seq = _clip_sequence()
    assert boxes.shape == (100, 4)
    # the first reply is the ground truth (VOT's 0-based rectangle = caftrack's box)
    np.testing.assert_allclose(boxes[0], seq.ground_truth[0], atol=1e-3)
    iou = iou_many(boxes, seq.ground_truth).mean()
    assert iou > 0.6, f"CAF over TraX on CarDark-100: mean IoU {iou:.3f}"


@pytest.mark.slow
def test_vot_evaluate_traxpython_results(workspace):
    """``vot evaluate`` writes what the client received: the toolkit's own results file."""
    out = _vot(["evaluate", "--workspace", str(workspace), "kcf"], cwd=workspace)
    assert "Evaluation concluded successfuly" in out, out[-2000:]
    from caftrack.integrations.vot_sequences import read_vot_rectangles

    res = read_vot_rectangles(workspace / "results" / "kcf" / "baseline" / "CarDark" / "CarDark_001.txt")
    seq = _clip_sequence()
    assert res.shape == (100, 4)
    assert np.isnan(res[0]).all()  # VOT writes the init frame as the special code 1
    iou = iou_many(res[1:], seq.ground_truth[1:]).mean()
    assert iou > 0.6, f"opencv-kcf through vot evaluate: mean IoU {iou:.3f}"


# ----------------------------------------------------------------------------- errors


class _Server:
    """``caftrack vot`` on pipes, spoken to line by line as a TraX client would."""

    def __init__(self, *args: str):
        self.p = subprocess.Popen(_server_cmd("--tracker", "opencv-kcf", *args), stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.hello = self.readline(60)
        assert self.hello.startswith(b"@@TRAX:hello"), self.hello

    def readline(self, timeout: float = 20) -> bytes:
        ready, _, _ = select.select([self.p.stdout], [], [], timeout)
        assert ready, "no TraX line from the server"
        return self.p.stdout.readline()

    def send(self, text: str, close: bool = False) -> None:
        self.p.stdin.write(text.encode())
        self.p.stdin.flush()
        if close:
            self.p.stdin.close()

    def finish(self, timeout: float = 20) -> tuple[int, bytes, str]:
        t0 = time.monotonic()
        try:
            rc = self.p.wait(timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            pytest.fail(f"the server hung (still running after {timeout} s)")
        out = self.p.stdout.read()
        err = self.p.stderr.read().decode()
        assert time.monotonic() - t0 < timeout
        return rc, out, err


@pytest.fixture
def frame_file(tmp_path):
    import shutil

    dst = tmp_path / "0001.jpg"
    shutil.copyfile(CLIP / "img" / "0001.jpg", dst)
    return dst


def _reason(out: bytes) -> str:
    quit_lines = [ln for ln in out.decode().splitlines() if ln.startswith("@@TRAX:quit")]
    assert quit_lines, f"no quit message: {out!r}"
    return quit_lines[-1]


@pytest.mark.parametrize(
    "message, close, expect",
    [
        ('@@TRAX:initialize garbage\n', False, "not a TraX message"),  # libtrax alone waits for ever
        ('@@TRAX:initialize "72,125,29,23"\n', True, "in the middle of a request"),  # libtrax alone spins
        ('@@TRAX:frobnicate "x"\n', False, "unknown TraX command"),
        ('@@TRAX:initialize "72,125,29,23"\n@@TRAX:frame "file:///x.jpg" "a=b" "extra"\n', False,
         "malformed TraX message"),
        ('hello\n', False, "not a TraX message"),
    ],
)
def test_malformed_message_closes_with_reason(message, close, expect):
    _need_trax()
    s = _Server()
    s.send(message, close=close)
    rc, out, err = s.finish()
    assert rc == 1
    assert expect in _reason(out), out
    assert expect in err and "closing the connection" in err


def test_tracker_errors_close_with_reason(frame_file, tmp_path):
    _need_trax()
    # a box that lies outside the frame: the tracker's BoxError becomes the quit reason
    s = _Server()
    s.send(f'@@TRAX:initialize "500,500,10,10"\n@@TRAX:frame "file://{frame_file}"\n')
    rc, out, err = s.finish()
    assert rc == 1 and "tracker error on frame 1: BoxError" in _reason(out) and "BoxError" in err

    # a good start, then a frame whose image does not exist: FrameError on frame 2
    log = tmp_path / "log.csv"
    s = _Server("--log", str(log))
    s.send(f'@@TRAX:initialize "72,125,29,23"\n@@TRAX:frame "file://{frame_file}"\n')
    state = s.readline()
    assert state.startswith(b'@@TRAX:state "72.0000,125.0000,29.0000,23.0000"'), state
    s.send(f'@@TRAX:frame "file://{tmp_path / "missing.jpg"}"\n')
    rc, out, err = s.finish()
    assert rc == 1 and "tracker error on frame 2: FrameError" in _reason(out) and "missing.jpg" in err
    assert _read_log(log).shape == (1, 4)  # the frame served before the error is in the log

    # a frame before initialize is a bad request, not a crash
    s = _Server()
    s.send(f'@@TRAX:frame "file://{frame_file}"\n')
    rc, out, err = s.finish()
    assert rc == 1 and "bad request on frame 1: TraxRequestError: a frame before initialize" in _reason(out)


def test_clean_quit_and_unknown_tracker(frame_file):
    _need_trax()
    s = _Server()
    s.send(f'@@TRAX:initialize "72,125,29,23"\n@@TRAX:frame "file://{frame_file}"\n')
    assert s.readline().startswith(b"@@TRAX:state")
    s.send("@@TRAX:quit\n")
    rc, _, err = s.finish()
    assert rc == 0 and "client quit after 1 frames" in err

    p = subprocess.run(_server_cmd("--tracker", "nope"), stdin=subprocess.DEVNULL, capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2 and p.stderr.strip().startswith("caftrack: error: unknown tracker 'nope'")
    assert "@@TRAX" not in p.stdout  # refused before the handshake


def test_check_line_grammar():
    assert check_line(b'@@TRAX:frame "file:///a b.jpg" "k=v"') == ("frame", ["file:///a b.jpg", "k=v"])
    assert check_line(b'@@TRAX:initialize "1,2,3,4" \r') == ("initialize", ["1,2,3,4"])
    assert check_line(b'@@TRAX:frame "with \\"quote\\""')[1] == ['with \\"quote\\"']
    assert check_line(b"@@TRAX:quit") == ("quit", [])
    for bad in (b'@@TRAX:frame "unterminated', b"@@TRAX:frame bare", b"@@TRAX:frame", b"@@TRAX:initialize",
                b"@@TRAX:state \"1,2,3,4\"", b"\xff\xfe", b"frame \"x\""):
        with pytest.raises(ValueError):
            check_line(bad)


def test_request_images_of_every_kind_read_as_the_file_reader_reads_them():
    """File, memory (RGB) and buffer images give the same BGR frame; a truncated buffer
    is refused with the project's image check, as a truncated file is."""
    _need_trax()
    import cv2
    import trax

    from caftrack.foundation.errors import FrameError
    from caftrack.integrations.vot import request_frame
    from caftrack.io.frames import read_image

    path = CLIP / "img" / "0001.jpg"
    want = read_image(path)
    want = cv2.cvtColor(want, cv2.COLOR_GRAY2BGR) if want.ndim == 2 else want
    data = path.read_bytes()
    rgb = cv2.cvtColor(want, cv2.COLOR_BGR2RGB)
    for img in (trax.FileImage.create(str(path)), trax.BufferImage.create(data), trax.MemoryImage.create(rgb)):
        assert np.array_equal(request_frame({"color": img}), want), type(img).__name__
    with pytest.raises(FrameError, match="TraX buffer image is a truncated JPEG"):
        request_frame({"color": trax.BufferImage.create(data[: len(data) // 2])})
