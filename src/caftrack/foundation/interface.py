"""The tracker interface every tracker in caftrack implements.

Modelled on OpenCV's ``init(frame, box)`` / ``update(frame)`` and got10k's ``track``:

* frames are ``numpy`` arrays, ``uint8``, either gray ``(H, W)`` or colour ``(H, W, 3)`` in
  **BGR** order (what OpenCV reads; convert RGB with ``frame[..., ::-1]``);
* boxes are 0-based float ``(x, y, w, h)`` (see :mod:`caftrack.foundation.boxes`).

The benchmark toolkit only ever talks to trackers through this interface.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator

import numpy as np

from .boxes import Box, validate_box
from .errors import FrameError


@dataclass(frozen=True)
class TrackResult:
    """What a tracker reports for one frame.

    ``box`` is the estimate and ``confidence`` the tracker's score for it (for CAF: the max fused
    confidence of Eq. (8)); ``info`` carries tracker-specific diagnostics (for CAF:
    ``weight_<name>`` for each classifier = the fusion weights a_j of Eq. (5), ``updated`` =
    whether the classifiers were fine-tuned, ``timings`` = seconds per stage of the frame).
    ``present`` is the tracker's answer to "is the target in this frame?": ``True`` / ``False``,
    or ``None`` for a tracker that does not say (the box is then its answer on every frame).
    """

    box: Box
    confidence: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)
    present: bool | None = None


class Tracker:
    """Base class: subclasses implement :meth:`init` and :meth:`update`."""

    #: short name used in results folders and reports
    name: str = "tracker"
    #: the classifiers whose fusion weights :meth:`update` reports as ``info["weight_<name>"]``
    #: (CAF: ``CAFConfig.classifiers``); per-frame logs, TraX properties and fusion plots take
    #: their columns from it. Empty for trackers without a fusion.
    classifier_names: tuple[str, ...] = ()
    #: whether :meth:`update` answers ``TrackResult.present`` (True / False) rather than None;
    #: per-frame logs then carry a ``present`` column (caf-plus since 0.10)
    reports_presence: bool = False

    def init(self, frame: np.ndarray, box: Box) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def update(self, frame: np.ndarray) -> TrackResult:  # pragma: no cover - abstract
        raise NotImplementedError

    def track(self, frames: Iterable[np.ndarray], box: Box) -> Iterator[tuple[TrackResult, float]]:
        """Run over ``frames`` starting from ``box`` in the first one.

        Yields ``(result, seconds)`` per frame; the first frame's result is the given box.
        """
        it = iter(frames)
        try:
            first = next(it)
        except StopIteration:
            raise FrameError("track() got no frames: give at least the first frame") from None
        check_frame(first, 1)
        t0 = time.perf_counter()
        self.init(first, box)
        yield TrackResult(box=validate_box(box, first.shape)), time.perf_counter() - t0
        for i, frame in enumerate(it, start=2):
            check_frame(frame, i)
            t0 = time.perf_counter()
            res = self.update(frame)
            yield res, time.perf_counter() - t0


def check_frame(frame, number: int | None = None) -> np.ndarray:
    """``frame`` if it is a frame every tracker takes (module docstring), else :class:`FrameError`.

    A ``uint8`` numpy array, gray ``(H, W)`` or ``(H, W, 1)`` or BGR ``(H, W, 3)``, with
    ``H, W >= 1``. ``number`` (1-based) goes into the message.
    """
    where = f"frame {number}" if number is not None else "a frame"
    if not isinstance(frame, np.ndarray):
        raise FrameError(f"{where} is a {type(frame).__name__}, not a numpy array")
    if frame.dtype != np.uint8:
        raise FrameError(f"{where} has dtype {frame.dtype}; frames are uint8")
    if frame.ndim not in (2, 3) or (frame.ndim == 3 and frame.shape[2] not in (1, 3)):
        raise FrameError(f"{where} has shape {frame.shape}; frames are gray (H, W) or BGR (H, W, 3)")
    if frame.shape[0] < 1 or frame.shape[1] < 1:
        raise FrameError(f"{where} is empty ({frame.shape[1]}x{frame.shape[0]} pixels)")
    return frame
