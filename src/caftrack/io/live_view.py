"""The window of ``caftrack track --show`` and ``--select``, drawn with Tk (Python's ``tkinter``).

The OpenCV that caftrack installs, ``opencv-contrib-python-headless`` (contrib: CSRT and the other
trackers), is built without a GUI backend: ``cv2.imshow`` and ``cv2.selectROI`` raise "The function
is not implemented". Tk is part of Python (it needs the Tk library: Debian's ``python3-tk`` /
``libtk8.6``), so no other OpenCV build and no new package is needed (docs/live-tracking.md).

* :class:`TkWindow`: one window showing BGR images (:meth:`TkWindow.show`); ``q`` or ``Esc`` or
  closing it ends the run (:attr:`TkWindow.open` turns false);
* :meth:`TkWindow.select_box`: draw a box with the mouse on a frame (press, drag, release, as
  ``cv2.selectROI``), ``Enter`` or ``Space`` to accept it, ``c`` or ``Esc`` (or closing the window)
  to cancel; the box is 0-based ``(x, y, w, h)`` in the frame's pixels;
* :class:`TrackView`: the ``view`` of :func:`caftrack.io.run_loop.run_tracker`: each tracked frame
  drawn by :func:`caftrack.io.overlay.draw_track` (box, fusion weights, present flag, a live
  source's dropped frames) into the window.

:func:`open_window` raises :class:`~caftrack.foundation.errors.ConfigError` with one line when there
is no display or no Tk. A frame is shown at its own size (one image pixel = one screen pixel; the
selection's coordinates are the frame's).
"""

from __future__ import annotations

import os
import sys
from typing import Any

import numpy as np

from ..foundation.boxes import Box
from ..foundation.errors import ConfigError
from .overlay import as_bgr, draw_track, panel, text

#: the colour of the box being drawn (BGR; Tk's "#rrggbb" is made from it)
SELECT_COLOR = (0, 255, 255)  # yellow
#: the hint drawn on the frame while selecting
SELECT_HINT = "drag a box; Enter/Space: ok, c/Esc: cancel"


def _tk_colour(bgr: tuple[int, int, int]) -> str:
    b, g, r = bgr
    return f"#{r:02x}{g:02x}{b:02x}"


def ppm_bytes(image: np.ndarray) -> bytes:
    """A BGR (or gray) ``uint8`` image as binary PPM (P6), the format Tk's PhotoImage reads
    without any image library."""
    rgb = np.ascontiguousarray(as_bgr(image)[:, :, ::-1])
    h, w = rgb.shape[:2]
    return b"P6 %d %d 255\n" % (w, h) + rgb.tobytes()


def open_window(title: str, what: str = "--show") -> "TkWindow":
    """A :class:`TkWindow`, or a one-line :class:`ConfigError` saying why there is none (``what``
    names the option that asked for it)."""
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise ConfigError(f"{what} needs a display: DISPLAY is not set (run it on a desktop, or under xvfb-run)")
    try:
        import tkinter
    except ImportError as exc:
        raise ConfigError(f"{what} needs Python's tkinter, missing here ({exc}; Debian: apt-get install "
                          f"python3-tk)") from None
    try:
        return TkWindow(tkinter, title)
    except tkinter.TclError as exc:
        raise ConfigError(f"{what}: no window can be opened ({' '.join(str(exc).split())})") from None


class TkWindow:
    """One Tk window with a canvas the size of the last image shown (module docstring)."""

    def __init__(self, tk: Any, title: str) -> None:
        self._tk = tk
        self.root = tk.Tk()
        self.root.title(title)
        self.root.geometry("+0+0")
        self.root.resizable(False, False)
        self.canvas = tk.Canvas(self.root, highlightthickness=0, borderwidth=0, width=1, height=1)
        self.canvas.pack()
        self._photo: Any = None
        self._item: Any = None
        self._size: tuple[int, int] | None = None
        #: false once the window was closed, or ``q`` / ``Esc`` pressed
        self.open = True
        self.root.protocol("WM_DELETE_WINDOW", self._closed)
        self.root.bind("<KeyPress>", self._key)
        self._selecting = False
        self.root.update()
        self.root.focus_force()  # keys (q, Esc, Enter) reach the window

    # -- events -------------------------------------------------------------------------------------
    def _closed(self) -> None:
        self.open = False
        if self._selecting:
            self._answer.set("cancel")

    def _key(self, event) -> None:
        key = (event.keysym or "").lower()
        if self._selecting:
            if key in ("return", "kp_enter", "space"):
                self._answer.set("ok")
            elif key in ("c", "escape"):
                self._answer.set("cancel")
        elif key in ("q", "escape"):
            self.open = False

    # -- showing ------------------------------------------------------------------------------------
    def show(self, image: np.ndarray) -> bool:
        """Show ``image`` (BGR or gray ``uint8``), handle pending events; whether the window is still open."""
        if not self.open:
            return False
        h, w = image.shape[:2]
        photo = self._tk.PhotoImage(data=ppm_bytes(image), format="PPM")
        if self._size != (w, h):
            self.canvas.configure(width=w, height=h)
            self._size = (w, h)
        if self._item is None:
            self._item = self.canvas.create_image(0, 0, anchor="nw", image=photo)
        else:
            self.canvas.itemconfigure(self._item, image=photo)
        self._photo = photo  # Tk keeps no reference of its own
        return self.poll()

    def poll(self) -> bool:
        """Handle pending window events; whether the window is still open."""
        if self.open:
            try:
                self.root.update()
            except self._tk.TclError:  # destroyed under us
                self.open = False
        return self.open

    def position(self) -> tuple[int, int]:
        """The screen position of the image's top-left pixel (for a screenshot)."""
        self.root.update_idletasks()
        return self.canvas.winfo_rootx(), self.canvas.winfo_rooty()

    def sync(self) -> None:
        """Draw what is pending and wait until the display has it (a round trip to the X server):
        a screenshot taken next shows it."""
        self.root.update_idletasks()
        self.root.winfo_pointerxy()

    # -- selecting ----------------------------------------------------------------------------------
    def select_box(self, frame: np.ndarray) -> Box | None:
        """Let the user draw a box on ``frame``; the 0-based ``(x, y, w, h)``, or ``None`` if
        cancelled or accepted empty. Pressing again starts a new box.

        A window already closed (``q``/``Esc`` pressed, or closed, before the selection began)
        answers ``None`` at once: nothing could answer the wait for a box."""
        if not self.poll():
            return None
        h, w = frame.shape[:2]
        corners: dict[str, tuple[int, int]] = {}
        rect = self.canvas.create_rectangle(0, 0, 0, 0, outline=_tk_colour(SELECT_COLOR), width=2, state="hidden")

        def clamp(event) -> tuple[int, int]:
            return min(max(int(event.x), 0), w), min(max(int(event.y), 0), h)

        def press(event) -> None:
            corners["a"] = corners["b"] = clamp(event)
            self.canvas.itemconfigure(rect, state="normal")
            self.canvas.coords(rect, *corners["a"], *corners["b"])

        def drag(event) -> None:
            if "a" in corners:
                corners["b"] = clamp(event)
                self.canvas.coords(rect, *corners["a"], *corners["b"])

        self._answer = self._tk.StringVar(self.root, "")
        bindings = [("<ButtonPress-1>", press), ("<B1-Motion>", drag), ("<ButtonRelease-1>", drag)]
        for seq, fn in bindings:
            self.canvas.bind(seq, fn)
        self._selecting = True
        # the frame with the hint, shown once the bindings and the keyboard focus are in place:
        # what is seen can be used
        img = as_bgr(frame)
        panel(img, 0, h - 20, 8 + 7 * len(SELECT_HINT), h)
        text(img, SELECT_HINT, (4, h - 6), scale=0.4)
        try:
            self.root.focus_force()
            if self.show(img):
                self.canvas.tag_raise(rect)
                if not self._answer.get():  # not answered while the hint was being drawn
                    self.root.wait_variable(self._answer)
        finally:
            self._selecting = False
            if self.open:
                for seq, _ in bindings:
                    self.canvas.unbind(seq)
                self.canvas.delete(rect)
        if self._answer.get() != "ok" or "a" not in corners:
            return None
        (x0, y0), (x1, y1) = corners["a"], corners["b"]
        x, y, bw, bh = min(x0, x1), min(y0, y1), abs(x1 - x0), abs(y1 - y0)
        return (float(x), float(y), float(bw), float(bh)) if bw >= 1 and bh >= 1 else None

    def close(self) -> None:
        """Destroy the window (idempotent)."""
        self.open = False
        try:
            self.root.destroy()
        except self._tk.TclError:
            pass


class TrackView:
    """``run_tracker``'s ``view``: each tracked frame drawn into ``window``; false once it closed."""

    def __init__(self, window: TkWindow) -> None:
        self.window = window

    def __call__(self, shown) -> bool:
        row = shown.row
        img = draw_track(shown.frame, row.box, shown.gt_box, row.frame, row.weights,
                         present=shown.present, show_present=True, dropped=shown.dropped, where="the window")
        return self.window.show(img)
