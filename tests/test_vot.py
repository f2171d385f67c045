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

import base64
import math
import os
import re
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


_VOT_CLI = "import sys, vot.utilities.cli as c; c.check_updates = lambda: (False, None); sys.exit(c.main())"

#: vot-toolkit 0.9.0's SupervisedExperiment calls ``runtime.initialize(frame, ObjectStatus)`` and
#: ``runtime.update(frame)`` and reads one status back, while its TraxTrackerRuntime takes and
#: returns lists of objects (``update`` refuses ``new=None``): every TraX tracker stops there with
#: "Tracker does not support multiple objects, but multiple objects were provided for
#: initialization". These two calls corrected, as the experiment means them, and nothing else:
_SUPERVISED_FIX = """
from vot.tracker import ObjectStatus
from vot.tracker.trax import TraxTrackerRuntime
_init, _update = TraxTrackerRuntime.initialize, TraxTrackerRuntime.update
def initialize(self, frame, new=None, properties=None):
    if isinstance(new, ObjectStatus):
        status, t = _init(self, frame, [new], properties)
        return status[0], t
    return _init(self, frame, new, properties)
def update(self, frame, new=None, properties=None):
    if new is None:
        status, t = _update(self, frame, [], properties)
        return status[0], t
    return _update(self, frame, new, properties)
TraxTrackerRuntime.initialize, TraxTrackerRuntime.update = initialize, update
"""


def _vot(args: list[str], cwd: Path, timeout: float = 240, fix_supervised: bool = False,
         check: bool = True) -> str:
    """Run the real ``vot`` CLI (its GitHub update check disabled) and return its output."""
    code = (_SUPERVISED_FIX if fix_supervised else "") + _VOT_CLI
    env = {**os.environ, "TMPDIR": str(cwd), "VOT_RESULTS_BINARY": "false", "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, env=env, capture_output=True,
                       text=True, timeout=timeout)
    out = p.stdout + p.stderr
    if check:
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
    assert boxes.shape == (150, 4)  # --log appends: the synthetic run's 50 rows, then the clip's 100
    boxes = boxes[50:]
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

    def __init__(self, *args: str, tracker: str | None = "opencv-kcf", env: dict | None = None):
        cmd = _server_cmd(*(("--tracker", tracker) if tracker else ()), *args)
        self.p = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  env=env)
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
        # issue 29 case 22: initialize lines without a frame used to pile up without a bound
        ('@@TRAX:initialize "72,125,29,23"\n' * 65, False, "more than 64 initialize lines without a frame"),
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
    assert check_line(b'@@TRAX:frame "file:///a b.jpg" "k=v"') == ("frame", ["file:///a b.jpg"], {"k": "v"})
    assert check_line(b'@@TRAX:initialize "1,2,3,4" \r') == ("initialize", ["1,2,3,4"], {})
    assert check_line(b'@@TRAX:frame "with \\"quote\\".jpg"').arguments == ['with "quote".jpg']
    assert check_line(b"@@TRAX:quit") == ("quit", [], {})
    assert check_line(b'@@TRAX:initialize ') == ("initialize", [], {})  # TraX 4: reset the objects
    # an '=' after text that is no property key is data, as libtrax keeps it (base64 padding, a path)
    from caftrack.integrations.vot import _split_argument

    assert _split_argument("data:image/jpeg;QUJD9k=") == ("data:image/jpeg;QUJD9k=", None)
    assert _split_argument("image:1;1;gray8;AA==") == ("image:1;1;gray8;AA==", None)
    assert check_line(b'@@TRAX:frame "file:///a=b.jpg" "k=v"') == ("frame", ["file:///a=b.jpg"], {"k": "v"})
    for bad, needle in (
        (b'@@TRAX:frame "unterminated', "not a TraX message"),
        (b"@@TRAX:frame bare", "not a TraX message"),
        (b"@@TRAX:frame", "a frame line with 0 images"),
        (b'@@TRAX:frame "a.jpg" "b.jpg"', "a frame line with 2 images (caftrack asks for 1: color)"),
        (b'@@TRAX:initialize "file:///a.jpg" "1,2,3,4"', "an initialize line with 2 arguments"),
        (b'@@TRAX:quit "x"', "a quit line with 1 arguments"),
        (b'@@TRAX:state "1,2,3,4"', "unknown TraX command 'state'"),
        (b"\xff\xfe", "not UTF-8"),
        (b'frame "x"', "not a TraX message"),
    ):
        with pytest.raises(ValueError, match=re.escape(needle)):
            check_line(bad)


def test_regions_and_images_are_checked_as_libtrax_reads_them():
    """Each region and image a client can send is accepted, or refused with a reason naming it
    (libtrax itself gives 'Unknown', or turns 'abc' and 'nan,...' into a special region, or a
    mask into a wrong rectangle)."""
    from caftrack.integrations.vot import TraxRequestError, check_image, check_region

    assert check_region("72,125,29,23") == "rectangle"
    assert check_region("1,1,10,1,10,10,1,10") == "polygon"
    for text, exc, needle in (
        ("m72,125,4,4,0,16", TraxRequestError, "mask region 'm72,125,4,4,0,16' is not served"),
        ("nan,125,29,23", TraxRequestError, "region 'nan,125,29,23' has a NaN or infinite value"),
        ("72,125,inf,23", TraxRequestError, "NaN or infinite"),
        ("abc", ValueError, "region 'abc' is not a list of numbers"),
        ("72,125,29", ValueError, "region '72,125,29' has 3 numbers"),
        ("1", TraxRequestError, "region '1' is a special code"),
    ):
        with pytest.raises(exc, match=re.escape(needle)):
            check_region(text)

    rgb = base64.b64encode(bytes(2 * 3 * 3)).decode()
    assert check_image("file:///a/b.jpg") == "path" and check_image("/a/b.jpg") == "path"
    assert check_image(f"image:2;3;rgb;{rgb}") == "memory"
    assert check_image(f"data:image/png;{base64.b64encode(b'x' * 10).decode()}") == "buffer"
    for text, exc, needle in (
        ("image:10;10;rgb;AAAA", ValueError, "memory image of 10x10 rgb pixels holds 3 bytes, 300 expected"),
        ("image:10;10;rgb", ValueError, "is not image:WIDTH;HEIGHT;FORMAT;BASE64"),
        (f"image:2;3;bgr;{rgb}", ValueError, "memory image format 'bgr' is not one of rgb, gray8, gray16"),
        ("image:2;3;rgb;*not base64*", ValueError, "memory image data is not base64"),
        ("data:image/gif;AAAA", TraxRequestError, "buffer image of type 'image/gif'"),
        ("http://example.com/x.jpg", TraxRequestError, "image URL scheme 'http' is not served"),
        ("file://", ValueError, "an empty image path"),
    ):
        with pytest.raises(exc, match=re.escape(needle)):
            check_image(text)
    with pytest.raises(TraxRequestError, match=r"image path of 5000001 bytes, longer than the 4096") as info:
        check_image("file:///" + "a" * 5_000_000)
    assert len(str(info.value)) < 400 and "... (5000001 characters)" in str(info.value)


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


# ----------------------------------------------------------------------------- issue 16


def _frame(i: int) -> str:
    return f"file://{CLIP / 'img' / f'{i:04d}.jpg'}"


def _states(out: bytes) -> list[tuple[float, ...]]:
    """The rectangles of the server's state replies, in order."""
    boxes = []
    for ln in out.decode().splitlines():
        if ln.startswith("@@TRAX:state"):
            boxes.append(tuple(float(v) for v in ln.split('"')[1].split(",")))
    return boxes


@pytest.mark.parametrize("reset", ["@@TRAX:initialize\n", ""], ids=["trax4-reset-line", "hand-written"])
def test_second_initialize_on_one_connection_starts_a_fresh_tracker(reset):
    """A second initialization on the same connection: as TraX 4 clients send it (an empty
    initialize line first; before the fix: 'TraX initialize without a region') and as a TraX 1-3
    or hand-written client sends it (before: 'new objects in a frame request'). It must reply with
    its own region and then track as a fresh tracker does, not as the first one would go on."""
    _need_trax()
    a, b = "72,125,29,23", "60,120,40,30"
    s = _Server()
    replies = b""
    for msg in (f'@@TRAX:initialize "{a}"\n@@TRAX:frame "{_frame(1)}"\n', f'@@TRAX:frame "{_frame(2)}"\n',
                f'{reset}@@TRAX:initialize "{b}"\n@@TRAX:frame "{_frame(3)}"\n', f'@@TRAX:frame "{_frame(4)}"\n'):
        s.send(msg)
        replies += s.readline()
    s.send("@@TRAX:quit\n")
    rc, out, err = s.finish()
    assert rc == 0 and b"quit" not in replies, (replies, err)
    fresh = _Server()
    fresh.send(f'@@TRAX:initialize "{b}"\n@@TRAX:frame "{_frame(3)}"\n@@TRAX:frame "{_frame(4)}"\n@@TRAX:quit\n')
    rc2, out2, _ = fresh.finish()
    assert rc2 == 0
    got, want = _states(replies), _states(out2)
    assert len(got) == 4 and got[2] == (60.0, 120.0, 40.0, 30.0)
    assert got[2:] == want  # after the second initialize: exactly what a fresh tracker replies


def _short_vot_sequence(folder: Path, n: int = 20, values: dict | None = None) -> Path:
    """The first ``n`` frames of the clip as a VOT sequence folder."""
    from caftrack.bench.datasets import Sequence
    from caftrack.integrations.vot_sequences import write_vot_sequence

    seq = _clip_sequence()
    return write_vot_sequence(Sequence("CarDark", seq.frames[:n], seq.ground_truth[:n]), folder, values=values)


def _log_rows(path: Path):
    from caftrack.io.track_log import read_track_log

    return read_track_log(path)


@pytest.mark.parametrize("restart", ["false", "true"])
def test_toolkit_runtime_reinitialises_on_one_connection(tmp_path, restart):
    """The toolkit's own TraX client (vot.tracker.trax.TraxTrackerRuntime, a trax.client.Client
    on the process's pipes) drives caftrack vot as its re-initialising experiments do:
    initialize, update, update, update, initialize again (frame 5, then frame 0), on one process
    (restart = false: before the fix the second initialize closed the session with 'TraX
    initialize without a region') or on a new process for each (restart = true). Each
    initialization replies with its region, and the run from frame 0 gives the same boxes both
    times: every initialize starts a fresh tracker."""
    _need_vot()
    from vot.dataset import load_sequence
    from vot.tracker import ObjectStatus, Tracker

    seq = load_sequence(str(_short_vot_sequence(tmp_path / "seq", 12)))
    log = tmp_path / "log.csv"
    command = " ".join(_server_cmd("--tracker", "opencv-kcf", "--log", str(log)))
    tracker = Tracker("kcf", str(tmp_path / "trackers.ini"), command, protocol="trax", restart=restart)
    runtime = tracker.runtime()
    runs = []
    try:
        for start in (0, 5, 0):
            status, _ = runtime.initialize(seq.frame(start), [ObjectStatus(seq.groundtruth(start), {})])
            boxes = [status[0].region]
            for f in range(start + 1, start + 4):
                status, _ = runtime.update(seq.frame(f), [])
                boxes.append(status[0].region)
            runs.append([(r.x, r.y, r.width, r.height) for r in boxes])
    finally:
        runtime.stop()
    gt = seq.groundtruth
    for (start, run) in zip((0, 5, 0), runs):
        assert run[0] == pytest.approx((gt(start).x, gt(start).y, gt(start).width, gt(start).height), abs=1e-3)
    assert runs[2] == runs[0]
    assert runs[1] != runs[0]
    # the server's log: one connection (frame counts replies since it opened: 1..12) or three (1..4 each)
    frames = [r.frame for r in _log_rows(log)]
    assert frames == (list(range(1, 13)) if restart == "false" else list(range(1, 5)) * 3)


@pytest.mark.slow
def test_vot_experiments_that_reinitialise_run_over_caftrack_vot(tmp_path):
    """``vot evaluate`` over ``caftrack vot``, one process per sequence (``kcf``) and a process per
    initialization (``kcf_restart``, ``restart = true``), on a 20-frame VOT sequence:

    * ``unsupervised`` with 3 repetitions initialises one process three times;
    * ``supervised`` (failure below IoU 0.9, so that it fails and re-initialises often) stops in
      vot-toolkit 0.9.0 itself before any request reaches a TraX tracker, and with its two calls
      corrected (:data:`_SUPERVISED_FIX`) runs, re-initialising at every failure;
    * ``multistart`` stops in vot-toolkit 0.9.0 itself ('ObjectQuery.state must be a Region').

    Both tracker entries must give the same trajectories (a fresh tracker at each initialize)."""
    _need_vot()
    ws = tmp_path / "ws"
    n = 20
    anchor = [0.0] * n
    anchor[0] = anchor[10] = 1.0
    seq_dir = _short_vot_sequence(ws / "sequences" / "CarDark", n, values={"anchor": anchor})
    (ws / "sequences" / "list.txt").write_text("CarDark\n")
    server = " ".join(_server_cmd("--tracker", "opencv-kcf"))
    (ws / "trackers.ini").write_text(
        f"[kcf]\nlabel = KCF\nprotocol = trax\ncommand = {server} --log {ws / 'kcf.csv'}\n\n"
        f"[kcf_restart]\nlabel = KCF restart\nprotocol = trax\nrestart = true\n"
        f"command = {server} --log {ws / 'kcf_restart.csv'}\n")
    (ws / "config.yaml").write_text("stack: stack.yaml\nregistry:\n- .\n")
    (ws / "results").mkdir()

    def stack(experiments: str) -> None:
        (ws / "stack.yaml").write_text(f"title: reinitialisation\nexperiments:\n{experiments}")

    supervised = "  supervised:\n    type: supervised\n    failure_overlap: 0.9\n    skip_initialize: 1\n"
    stack(supervised)
    out = _vot(["evaluate", "--workspace", str(ws), "kcf"], cwd=ws, check=False)
    assert "Tracker does not support multiple objects, but multiple objects were provided" in out, out[-2000:]
    stack("  multistart:\n    type: multistart\n")
    out = _vot(["evaluate", "--workspace", str(ws), "kcf"], cwd=ws, check=False)
    assert "ObjectQuery.state must be a Region" in out, out[-2000:]
    assert not [r for r in _log_rows(ws / "kcf.csv")]  # the toolkit sent no request to either

    stack(supervised + "  unsupervised:\n    type: unsupervised\n    repetitions: 3\n")
    out = _vot(["evaluate", "--workspace", str(ws), "kcf", "kcf_restart"], cwd=ws, fix_supervised=True)
    assert "Evaluation concluded successfuly" in out, out[-2000:]

    from caftrack.integrations.vot_sequences import read_vot_rectangles

    gt = np.loadtxt(seq_dir / "groundtruth.txt", delimiter=",")
    results = {}
    for t in ("kcf", "kcf_restart"):
        res = ws / "results" / t
        lines = (res / "supervised" / "CarDark" / "CarDark_001.txt").read_text().split()
        assert len(lines) == n
        inits = lines.count("1")
        assert inits >= 3 and lines.count("2") >= 2, lines  # failed and re-initialised, several times
        boxes = read_vot_rectangles(res / "supervised" / "CarDark" / "CarDark_001.txt")
        ok = ~np.isnan(boxes).any(axis=1)
        assert iou_many(boxes[ok], gt[ok]).min() > 0.9  # every box kept is one the failure rule accepted
        unsup = [read_vot_rectangles(res / "unsupervised" / "CarDark" / f"CarDark_00{i}.txt") for i in (1, 2, 3)]
        assert iou_many(unsup[0][1:], gt[1:]).mean() > 0.6
        assert all(np.array_equal(u, unsup[0], equal_nan=True) for u in unsup)
        results[t] = (lines, unsup[0])
        # the server's log: an initialization replies with no confidence; a connection starts at frame 1
        rows = _log_rows(ws / f"{t}.csv")
        n_init = sum(1 for r in rows if math.isnan(r.confidence))
        n_conn = sum(1 for r in rows if r.frame == 1)
        assert n_init == inits + 3
        assert n_conn == (2 if t == "kcf" else n_init)  # one process per experiment, or one per initialize
    assert results["kcf"][0] == results["kcf_restart"][0]
    assert np.array_equal(results["kcf"][1], results["kcf_restart"][1], equal_nan=True)


_BIG_PATH = "file:///" + "a" * 5_000_000


@pytest.mark.parametrize(
    "init, frame, expect",
    [
        ("m72,125,4,4,0,16", _frame(1), "bad request (line 1): mask region 'm72,125,4,4,0,16' is not served"),
        ("72,125,29,23", "image:10;10;rgb;AAAA", "malformed TraX message (line 2): memory image of 10x10 rgb "
                                                "pixels holds 3 bytes, 300 expected"),
        ("72,125,29,23", "http://example.com/0001.jpg", "bad request (line 2): image URL scheme 'http' is not served"),
        ("nan,125,29,23", _frame(1), "bad request (line 1): region 'nan,125,29,23' has a NaN or infinite value"),
        ("abc", _frame(1), "malformed TraX message (line 1): region 'abc' is not a list of numbers"),
        ("72,125,29", _frame(1), "region '72,125,29' has 3 numbers"),
        ("72,125,29,23", _BIG_PATH, "bad request (line 2): image path of 5000001 bytes, longer than the 4096"),
    ],
    ids=["mask", "memory", "url", "nan", "abc", "three-numbers", "5MB-path"],
)
def test_unserved_requests_close_with_a_reason_naming_them(init, frame, expect):
    """Before: a mask was tracked as a wrong rectangle (exit 0), the memory image and the URL gave
    'Exception when waiting for command: Unknown', 'nan,...' and 'abc' 'unsupported region
    special', and a 5 MB path came back whole in the reason."""
    _need_trax()
    s = _Server()
    s.send(f'@@TRAX:initialize "{init}"\n@@TRAX:frame "{frame}"\n@@TRAX:quit\n')
    rc, out, err = s.finish()
    reason = _reason(out)
    assert rc == 1 and expect in reason, reason[:500]
    assert "Unknown" not in reason and "Traceback" not in err
    assert len(reason) < 600 and len(err) < 2000  # the 5 MB path is quoted as 200 characters and its length


def test_crlf_line_endings_are_read_as_lf(tmp_path):
    """A client that ends lines with CRLF is served (before: 'Exception when waiting for
    command: Unknown'), re-initialisation included."""
    _need_trax()
    s = _Server()
    s.send(f'@@TRAX:initialize "72,125,29,23"\r\n@@TRAX:frame "{_frame(1)}"\r\n@@TRAX:frame "{_frame(2)}"\r\n'
           f'@@TRAX:initialize\r\n@@TRAX:initialize "60,120,40,30"\r\n@@TRAX:frame "{_frame(3)}"\r\n@@TRAX:quit\r\n')
    rc, out, err = s.finish()
    assert rc == 0, err
    states = _states(out)
    assert len(states) == 3 and states[0] == (72, 125, 29, 23) and states[2] == (60, 120, 40, 30)


@pytest.mark.parametrize("tracker", [
    "opencv-kcf", "opencv-csrt", "opencv-mosse", "opencv-medianflow", "caf", "opencv-mil", "opencv-boosting",
])
def test_tiny_region_is_tracked_or_refused_never_a_hang(tracker):
    """A 0.5 x 0.5 px region through TraX: the tracker tracks it (replies for every frame) or its
    init raises and the server quits with exit 1 and the one-line reason in trax.reason; within
    10 s either way, never a traceback."""
    _need_trax()
    s = _Server("--threads", "1", tracker=tracker)
    s.send(f'@@TRAX:initialize "72,125,0.5,0.5"\n@@TRAX:frame "{_frame(1)}"\n@@TRAX:frame "{_frame(2)}"\n'
           "@@TRAX:quit\n")
    rc, out, err = s.finish(timeout=10)
    assert "Traceback" not in err
    if rc == 0:
        states = _states(out)
        assert len(states) == 2 and all(math.isfinite(v) for b in states for v in b)
    else:
        reason = _reason(out)
        assert rc == 1 and reason.startswith('@@TRAX:quit "trax.reason=tracker error on frame 1: '), reason
        assert "\n" not in reason.strip()


@pytest.mark.parametrize("threads", ["-1", "0"])
def test_threads_below_one_is_a_usage_error_before_the_handshake(tmp_path, threads):
    """``caftrack vot --threads -1`` (before: a torch RuntimeError traceback from building CAF):
    one line, exit 2, no TraX hello. The toolkit sees the process end before its hello and reports
    'Unable to connect to tracker' with the server's line in the tracker log."""
    _need_vot()
    p = subprocess.run(_server_cmd("--threads", threads), stdin=subprocess.DEVNULL, capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2 and "@@TRAX" not in p.stdout
    assert p.stderr.strip() == (f"caftrack: error: Invalid value for '--threads': {threads} is not in the range "
                                "x>=1. (see 'caftrack vot --help')")

    from vot.tracker import Tracker, TrackerException

    command = " ".join(_server_cmd("--threads", threads))
    runtime = Tracker("caf", str(tmp_path / "trackers.ini"), command, protocol="trax").runtime()
    with pytest.raises(TrackerException, match="Unable to connect to tracker") as info:
        runtime.restart()  # what initialize does first: start the process and read its hello
    assert "Invalid value for '--threads'" in (info.value.log or "")

    from caftrack.foundation.errors import CaftrackError
    from caftrack.integrations.vot import serve

    with pytest.raises(CaftrackError, match="threads must be a whole number >= 1"):
        serve("caf", threads=int(threads))


def test_default_tracker_is_caf_plus_and_the_environment_overrides_it():
    """With neither --tracker nor $CAFTRACK_TRACKER the server serves caf-plus, the recommended
    preset (before: caf); the variable still chooses, and --help says so."""
    _need_trax()
    env = {k: v for k, v in os.environ.items() if k != "CAFTRACK_TRACKER"}
    s = _Server("--threads", "1", tracker=None, env=env)
    assert b'"trax.name=caf-plus"' in s.hello and b'"caftrack.tracker=caf-plus"' in s.hello
    s.send("@@TRAX:quit\n")
    assert s.finish()[0] == 0
    s = _Server(tracker=None, env={**env, "CAFTRACK_TRACKER": "opencv-kcf"})
    assert b'"trax.name=opencv-kcf"' in s.hello
    s.send("@@TRAX:quit\n")
    assert s.finish()[0] == 0
    p = subprocess.run(_server_cmd("--help"), capture_output=True, text=True, timeout=60)
    assert "else caf-plus (the recommended preset; the paper's CAF is --tracker caf)" in " ".join(p.stdout.split())


def test_vot_sequence_values_are_written_as_the_toolkit_reads_them(tmp_path):
    """``write_vot_sequence(values=...)`` writes NAME.value files (multi-start anchors); a wrong
    length or a name that is no file name is refused."""
    _need_vot()
    from vot.dataset import load_sequence

    from caftrack.foundation.errors import DatasetError

    anchor = [1.0, 0, 0, -1.0]
    seq = load_sequence(str(_short_vot_sequence(tmp_path / "s", 4, values={"anchor": anchor})))
    assert [seq.values(i)["anchor"] for i in range(4)] == anchor
    with pytest.raises(DatasetError, match="3 anchor values for 4 frames"):
        _short_vot_sequence(tmp_path / "t", 4, values={"anchor": [1, 0, 0]})
    with pytest.raises(DatasetError, match="value name '../x' is not a file name"):
        _short_vot_sequence(tmp_path / "u", 4, values={"../x": anchor})


def test_the_toolkits_own_client_sends_every_image_kind(tmp_path):
    """Issue 29 case 5: vot-trax's ``trax.client.Client`` (what vot-toolkit's runtime drives) sending
    a ``data:`` JPEG buffer or an ``image:`` gray8 / rgb memory image was refused for about two image
    sizes in three: the base64 padding's '=' tripped the guard (libtrax keeps it as data). Every kind
    the client can send, at three sizes (every padding), is initialised and tracked on."""
    _need_trax()
    import cv2
    from trax.client import Client
    from trax.image import BufferImage, FileImage, MemoryImage
    from trax.region import Rectangle

    err = open(tmp_path / "server.err", "w")
    p = subprocess.Popen(_server_cmd("--tracker", "opencv-kcf"), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         stderr=err)
    try:
        client = Client(stream=(p.stdin.fileno(), p.stdout.fileno()), timeout=30, log=lambda *a: None)
        assert set(client.image_formats) >= {"path", "memory", "buffer"}
        frame = cv2.imread(str(CLIP / "img" / "0001.jpg"))
        paddings = set()
        # (w, h) with every base64 padding of the gray image (0, 1, 2 '='). Not 78, 82 or 86 x 60: on
        # memory-image lines of those sizes libtrax 4.0.2's own server corrupts its heap ("malloc():
        # invalid next size"), with or without caftrack's guard; see docs/threat-model.md
        for width, height in ((81, 60), (80, 61), (79, 61)):
            crop = np.ascontiguousarray(frame[:height, :width])
            ok, jpeg = cv2.imencode(".jpg", crop)
            path = tmp_path / f"a=b-{width}x{height}.jpg"  # an '=' in a path is data too
            cv2.imwrite(str(path), crop)
            gray = cv2.cvtColor(crop, cv2.COLOR_BGR2GRAY)
            # base64 pads with (3 - bytes % 3) % 3 '=': each width gives the buffers other paddings
            paddings |= {(3 - n % 3) % 3 for n in (len(jpeg), gray.size, crop.size)}
            images = (BufferImage.create(bytes(jpeg)), MemoryImage.create(gray),
                      MemoryImage.create(np.ascontiguousarray(crop[:, :, ::-1])), FileImage.create(str(path)))
            for image in images:
                objects, _ = client.initialize({"color": image}, [(Rectangle.create(10, 10, 20, 20), {})], {})
                assert objects[0][0].bounds() == pytest.approx((10, 10, 20, 20))
                objects, _ = client.frame({"color": image}, {}, [])  # as vot-toolkit's runtime updates
                assert len(objects) == 1
        assert paddings >= {0, 1, 2}  # every base64 padding was sent
        client.quit()
        assert p.wait(30) == 0
    finally:
        if p.poll() is None:
            p.kill()
        err.close()
    assert "client quit after 24 frames" in (tmp_path / "server.err").read_text()
