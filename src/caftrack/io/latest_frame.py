"""The dropping rule of a live source: a one-frame slot that keeps only the newest frame.

A grabber thread :meth:`LatestFrame.put` s every frame the camera delivers, at the camera's rate;
the tracking loop :meth:`LatestFrame.take` s the newest one whenever it is ready for the next
frame. A frame replaced before it was taken is *dropped* and counted: the loop never falls behind
the camera, it skips what it had no time for. :meth:`take` says how many frames were dropped
just before the one it returns, and :attr:`LatestFrame.dropped` is the total.

No clock is involved: what is dropped depends only on the order of ``put`` and ``take`` calls,
so the rule is tested by calling them in a chosen order (``tests/test_live_source.py``).
"""

from __future__ import annotations

import threading
from typing import Callable

import numpy as np


class LatestFrame:
    """Thread-safe holder of the newest frame and the count of frames dropped.

    * :meth:`put` (producer): store a frame, replacing an untaken one (which counts as dropped);
    * :meth:`take` (consumer): wait for a frame newer than the last taken and return it with the
      number dropped before it; ``None`` once the producer has :meth:`finish` ed and nothing new
      is left, or when ``stop()`` says so;
    * :meth:`discard`: forget the untaken frame without counting it (the frames that come while
      the first box is being drawn are not the tracker's to drop).
    """

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._frame: np.ndarray | None = None
        self._pending = 0  # frames put since the last take (or discard)
        self._finished = False
        #: frames put in all
        self.puts = 0
        #: frames replaced before they were taken, since the last :meth:`discard`
        self.dropped = 0

    def put(self, frame: np.ndarray) -> None:
        """Store ``frame`` as the newest; an untaken older frame is dropped."""
        with self._cond:
            self._frame = frame
            self._pending += 1
            self.puts += 1
            self._cond.notify_all()

    def finish(self) -> None:
        """The producer has no more frames: :meth:`take` returns the last one, then ``None``."""
        with self._cond:
            self._finished = True
            self._cond.notify_all()

    def latest(self) -> np.ndarray | None:
        """The newest frame put, taken or not (``None`` before the first), without taking it."""
        with self._cond:
            return self._frame

    def discard(self) -> None:
        """Mark the untaken frame as seen without counting it dropped, and reset :attr:`dropped`."""
        with self._cond:
            self._pending = 0
            self.dropped = 0

    def take(self, stop: Callable[[], bool] = lambda: False, poll_seconds: float = 0.1
             ) -> tuple[np.ndarray, int] | None:
        """The newest frame not yet taken and how many frames were dropped just before it.

        Waits for one; returns ``None`` when the producer finished with nothing new, or when
        ``stop()`` is true (checked every ``poll_seconds`` while waiting, so that a stalled camera
        does not hold the loop).
        """
        with self._cond:
            while self._pending == 0:
                if self._finished or stop():
                    return None
                self._cond.wait(poll_seconds)
            frame = self._frame
            gap = self._pending - 1
            self._pending = 0
            self.dropped += gap
            assert frame is not None
            return frame, gap
