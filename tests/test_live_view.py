"""The live window (issue 31 item 4) under a virtual display: ``track --show`` draws the box, the
fusion weights and the present flag where they belong (checked on screenshots), ``track --show
--select`` takes a box drawn with a synthetic mouse (xdotool), Esc cancels, q ends the run.

Needs Xvfb (Debian's ``xvfb``), xdotool for the mouse and keys (``xdotool``), Python's tkinter and
Pillow's X screenshot (``PIL.ImageGrab`` with XCB); ``.ci/run`` installs the Debian packages. Each is
skipped, saying which is missing, where one is absent. Screenshots are compared after a round trip
to the X server (:meth:`caftrack.io.live_view.TkWindow.sync`); where the test waits for something to
appear on screen it polls for it, and nothing is asserted about time.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from caftrack.cli import main
from caftrack.io import camera, live_view
from caftrack.io.results import read_boxes

from live_fakes import (
    BASE,
    SIZE,
    GatedCapture,
    PacedCapture,
    make_frame,
)

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"
H, W = SIZE
TITLE = "caftrack: camera0"
# each of these takes seconds; one waiting on a key that never came fails here, not at CI's limit
pytestmark = pytest.mark.timeout(120)


def _missing() -> str | None:
    if shutil.which("Xvfb") is None:
        return "Xvfb not installed (Debian: apt-get install xvfb; .ci/run installs it)"
    try:
        import tkinter  # noqa: F401
    except ImportError:
        return "Python's tkinter missing (Debian: apt-get install python3-tk)"
    try:
        from PIL import ImageGrab, features  # noqa: F401
    except ImportError:
        return "Pillow missing (it comes with matplotlib)"
    if not features.check("xcb"):
        return "this Pillow has no XCB support: no X screenshot"
    return None


@pytest.fixture(scope="module")
def xdisplay():
    """A virtual X display (Xvfb, 640x480, 24 bits) for this module; DISPLAY points at it."""
    why = _missing()
    if why:
        pytest.skip(why)
    r, w = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "640x480x24", "-nolisten", "tcp"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as fh:
        number = fh.readline().strip()
    if not number:
        proc.kill()
        pytest.skip("Xvfb did not start")
    saved = os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = f":{number}"
    yield f":{number}"
    if saved is None:
        os.environ.pop("DISPLAY", None)
    else:
        os.environ["DISPLAY"] = saved
    proc.terminate()
    proc.wait(10)


def screenshot(display: str) -> np.ndarray:
    """The whole virtual screen, RGB ``(H, W, 3)``."""
    from PIL import ImageGrab

    return np.asarray(ImageGrab.grab(xdisplay=display).convert("RGB"))


def need_xdotool() -> None:
    """Skip unless xdotool is installed. Called in the test's own thread before any user thread
    starts: a skip raised in a user thread would be caught there as that thread's failure."""
    if shutil.which("xdotool") is None:
        pytest.skip("xdotool not installed (Debian: apt-get install xdotool; .ci/run installs it)")


def xdotool(*args: str) -> str:
    need_xdotool()
    return subprocess.run(["xdotool", *args], check=True, capture_output=True, text=True, timeout=60).stdout


def run(args, capfd):
    code = main([str(a) for a in args])
    out, err = capfd.readouterr()
    return code, out, err


@pytest.fixture
def windows(monkeypatch):
    """The windows ``track`` opens (the real :class:`TkWindow`, recorded)."""
    made: list = []
    real = live_view.open_window

    def recording(*args, **kw):
        made.append(real(*args, **kw))
        return made[-1]
    monkeypatch.setattr(live_view, "open_window", recording)
    return made


def use_camera(monkeypatch, capture):
    monkeypatch.setattr(camera, "open_capture", lambda target: capture)


def is_red(px) -> bool:
    r, g, b = (int(v) for v in px)
    return r > 180 and g < 80 and b < 80


def test_window_shows_a_frame_pixel_for_pixel(xdisplay):
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (90, 130, 3), dtype=np.uint8)
    win = live_view.open_window("caftrack: test")
    try:
        assert win.show(img)
        win.sync()
        x, y = win.position()
        shot = screenshot(xdisplay)[y:y + 90, x:x + 130]
        np.testing.assert_array_equal(shot, img[:, :, ::-1])  # BGR frame, RGB screen
    finally:
        win.close()
    assert not win.open and not win.show(img)
    # nothing could answer a selection on a closed window: it is cancelled at once, not awaited
    assert win.select_box(img) is None


def test_q_pressed_before_the_selection_cancels_it(xdisplay):
    need_xdotool()
    win = live_view.open_window("caftrack: test")
    try:
        win.show(np.zeros((40, 60, 3), np.uint8))
        xdotool("mousemove", "--sync", "10", "10", "key", "q")
        for _ in range(500):  # the key reaches the window in one of these event rounds
            if not win.poll():
                break
            time.sleep(0.01)
        assert not win.open
        assert win.select_box(np.zeros((40, 60, 3), np.uint8)) is None
    finally:
        win.close()


def test_track_show_draws_box_weights_and_present_flag(xdisplay, monkeypatch, tmp_path, capfd, stub, windows):
    """While the tracker works on frame k the window shows frame k-1: its box (the stub's x is the
    frame number), its fusion-weight bars (gray 0.25, gradient 0.75) and its present flag (the
    stub: present on even frames)."""
    cap = GatedCapture(n=6)
    use_camera(monkeypatch, cap)
    shots: dict[int, np.ndarray] = {}

    def hook(k):
        if k in (4, 5):
            win = windows[0]
            win.sync()
            x, y = win.position()
            shots[k - 1] = screenshot(xdisplay)[y:y + H, x:x + W]
        cap.release_up_to(k + 1)

    stub.hook = hook
    out = tmp_path / "r.txt"
    code, stdout, err = run(["track", "0", "--box", "20,30,40,50", "--show", "--out", out], capfd)
    assert code == 0, err
    assert "camera0: 6 frames" in stdout and "0 camera frames dropped" in stdout
    assert sorted(shots) == [3, 4]
    gray = BASE
    for k, shot in shots.items():
        # the box: 2 px red lines around x = k .. k+39, y = 30 .. 79; inside, the frame as it was
        assert is_red(shot[30, k + 20]) and is_red(shot[79, k + 20])
        red_columns = [x for x in range(12) if is_red(shot[55, x])]
        assert red_columns and np.mean(red_columns) == k, (k, red_columns)  # the left edge, centred on x = k
        assert np.abs(shot[55, k + 20].astype(int) - (gray + k)).max() <= 1
        # the present flag, top right: red "absent" on frame 3, green "present" on frame 4
        flag = tuple(int(v) for v in shot[2, W - 3])
        assert flag == ((200, 0, 0) if k % 2 else (0, 160, 0)), (k, flag)
        # the weight bars, bottom left: gradient (RGB 0,80,255) filled to 45 of 60 px, gray to 15
        grad_row, gray_row = H - 12 + 4, H - 12 - 14 + 4
        assert tuple(shot[grad_row, 80 + 30]) == (0, 80, 255) and tuple(shot[grad_row, 80 + 50]) != (0, 80, 255)
        assert tuple(shot[gray_row, 80 + 8]) == (200, 200, 200) and tuple(shot[gray_row, 80 + 30]) != (200, 200, 200)
    assert len(read_boxes(out)) == 6
    assert not windows[0].open  # closed at the end


def _window_geometry() -> tuple[int, int]:
    wid = xdotool("search", "--sync", "--name", f"^{TITLE}$").split()[0]
    geo = dict(line.split("=") for line in xdotool("getwindowgeometry", "--shell", wid).split())
    return int(geo["X"]), int(geo["Y"])


def _wait_for(display: str, condition, what: str, tries: int = 500) -> np.ndarray:
    """Poll screenshots until ``condition(shot)``; fail naming ``what`` after ``tries``."""
    for _ in range(tries):
        shot = screenshot(display)
        if condition(shot):
            return shot
        time.sleep(0.02)
    raise AssertionError(f"never appeared on the screen: {what}")


def _hint_shown(x0: int, y0: int):
    """The selection frame (one uniform gray ``BASE + k``, k the camera frame it is) with the hint's
    dark strip along its bottom. Both are asked for: the bare screen (Xvfb's black-and-white root
    weave) or an empty canvas (Tk's gray 217) is never such a frame, and the hint is drawn only once
    the window is ready for the mouse and the keys (:meth:`TkWindow.select_box`)."""
    gray = [(5, 5), (H - 30, W - 5), (H // 2, W // 2)]
    strip = [(H - 2, 3), (H - 2, W - 4), (H - 19, W // 2)]

    def shown(shot: np.ndarray) -> bool:
        values = {tuple(int(v) for v in shot[y0 + y, x0 + x]) for y, x in gray}
        if len(values) != 1:
            return False
        (r, g, b), = values
        return (r == g == b and BASE < r <= BASE + 100
                and all(int(shot[y0 + y, x0 + x].max()) < 60 for y, x in strip))
    return shown


def _cancel() -> None:
    """The way out when a user thread failed: the pointer into the window and Esc (the keys go
    where the window took the focus); a failure here is left to the test's own assertion."""
    subprocess.run(["xdotool", "mousemove", "--sync", "30", "30", "key", "Escape"], capture_output=True, timeout=60)


def test_track_show_select_takes_the_box_drawn_with_the_mouse(xdisplay, monkeypatch, tmp_path, capfd, stub, windows):
    need_xdotool()
    cap = GatedCapture(n=7)
    use_camera(monkeypatch, cap)
    stub.hook = lambda k: cap.release_up_to(k + 3)
    seen_rectangle: list[np.ndarray] = []

    failed: list[BaseException] = []

    def user():
        try:
            x0, y0 = _window_geometry()
            _wait_for(xdisplay, _hint_shown(x0, y0), "the selection hint")
            xdotool("mousemove", "--sync", str(x0 + 40), str(y0 + 30), "mousedown", "1",
                    "mousemove", "--sync", str(x0 + 70), str(y0 + 60),
                    "mousemove", "--sync", str(x0 + 100), str(y0 + 80), "mouseup", "1")
            # the box being drawn, in yellow, on its top edge
            seen_rectangle.append(_wait_for(xdisplay, lambda s: tuple(s[y0 + 30, x0 + 70]) == (255, 255, 0),
                                            "the yellow selection box"))
            xdotool("key", "Return")
        except BaseException as exc:  # the run must end: cancel the selection, then fail with the reason
            failed.append(exc)
            _cancel()

    t = threading.Thread(target=user, daemon=True)
    t.start()
    out = tmp_path / "r.txt"
    code, stdout, err = run(["track", "0", "--select", "--show", "--out", out], capfd)
    t.join(60)
    assert not failed, failed
    assert code == 0, err
    assert seen_rectangle, "the user thread did not finish"
    assert "selected box (0-based): 40,30,60,50" in err
    assert stub.made[0].init_box == (40.0, 30.0, 60.0, 50.0)
    assert out.read_text().splitlines()[0] == "41,31,60,50"  # OTB, 1-based
    assert stub.made[0].seen == [1, 4, 7] and "4 camera frames dropped" in stdout
    assert len(windows) == 1  # the same window selects and shows


def test_select_cancelled_with_escape_writes_nothing(xdisplay, monkeypatch, tmp_path, capfd, stub):
    need_xdotool()
    use_camera(monkeypatch, PacedCapture(n=100))
    failed: list[BaseException] = []

    def user():
        try:
            x0, y0 = _window_geometry()
            _wait_for(xdisplay, _hint_shown(x0, y0), "the selection hint")
            xdotool("mousemove", "--sync", str(x0 + 20), str(y0 + 20), "key", "Escape")
        except BaseException as exc:  # the run must end: cancel, then fail with the reason
            failed.append(exc)
            _cancel()

    t = threading.Thread(target=user, daemon=True)
    t.start()
    out = tmp_path / "r.txt"
    code, _, err = run(["track", "0", "--select", "--out", out], capfd)
    t.join(60)
    assert not failed, failed
    lines = [ln for ln in err.splitlines() if ln.startswith("caftrack: error")]
    assert code == 2 and lines == ["caftrack: error: --select: no box drawn (cancelled, or the box was empty)"]
    assert not out.exists() and not stub.made[0].seen


def test_q_in_the_window_ends_the_run_and_keeps_what_was_tracked(xdisplay, monkeypatch, tmp_path, capfd, stub):
    need_xdotool()
    use_camera(monkeypatch, PacedCapture(n=3000))

    def hook(k):
        if len(stub.made[0].seen) == 3:
            xdotool("mousemove", "--sync", "30", "30", "key", "q")

    stub.hook = hook
    out = tmp_path / "r.txt"
    code, stdout, err = run(["track", "0", "--box", "20,30,40,50", "--show", "--out", out], capfd)
    assert code == 0, err
    assert "window closed" in stdout
    n = len(stub.made[0].seen)
    assert 3 <= n < 3000 and len(read_boxes(out)) == n


def test_show_on_a_file_is_not_live(xdisplay, monkeypatch, tmp_path, capfd, stub, windows):
    """An OTB folder with --show: every frame shown, the ground truth drawn (green), nothing dropped."""
    seq = tmp_path / "seq"
    (seq / "img").mkdir(parents=True)
    for i in range(1, 5):
        shutil.copy(CLIP / "img" / f"{i:04d}.jpg", seq / "img" / f"{i:04d}.jpg")
    gt = (CLIP / "groundtruth_rect.txt").read_text().splitlines()[:4]
    (seq / "groundtruth_rect.txt").write_text("\n".join(gt) + "\n")
    shots = []

    def hook(k):
        if len(stub.made[0].seen) == 3:  # the window shows frame 2
            windows[0].sync()
            x, y = windows[0].position()
            shots.append(screenshot(xdisplay)[y:, x:])

    stub.hook = hook
    shown = []
    real = live_view.TrackView.__call__
    monkeypatch.setattr(live_view.TrackView, "__call__", lambda self, s: shown.append(s.dropped) or real(self, s))
    code, stdout, err = run(["track", seq, "--show"], capfd)
    assert code == 0, err
    assert shown == [None] * 4 and "dropped" not in stdout
    gx, gy, gw, gh = (int(v) for v in gt[1].split(","))  # 1-based; frame 2's ground truth
    px = shots[0][gy - 1, gx - 1 + gw // 2]
    assert int(px[1]) > 150 and int(px[0]) < 80 and int(px[2]) < 80, px  # green top edge
    assert make_frame(1).shape[:2] == SIZE
