"""caftrack's own NanoTrack: ``cv2.TrackerNano``'s tracking step rebuilt on
:mod:`caftrack.networks.nanotrack`, behind the :class:`~caftrack.foundation.interface.Tracker` interface.

It lives here, not beside :class:`~caftrack.networks.nanotrack.NanoTrackNet`, because a tracker
is a baseline (it imports :mod:`caftrack.foundation.interface`), while the networks and their decoding are a
classifier's foundation that imports nothing of caftrack's but its errors.

With the default :class:`~caftrack.networks.nanotrack.NanoTrackParams` it gives
``cv2.TrackerNano``'s boxes (``tests/test_nanotrack.py``). ``TrackResult.box`` is what OpenCV
reports, the integer ``cv::Rect`` ``int()`` of the float state, as floats; the float state itself is
``info["state"]`` (0-based x, y, w, h). The integer one is not worse: OpenCV cuts its crop with its
centre 0 to 1.5 pixels (0.75 on average) up and left of the target's centre, decodes as if it were
centred (:mod:`caftrack.networks.nanotrack`), so the float state sits that much down and right of
the target, and ``int()`` takes back about half a pixel (CarDark-100: mean IoU 0.831 for the rects,
0.820 for the float states). ``confidence`` is the
penalised, windowed score of the best cell (``getTrackingScore``); ``info`` also holds the best
cell's foreground probability ``prob``, its ``index`` (row, col) and the stage ``timings`` in
seconds. The init box is used as given (floats); ``opencv-nano`` rounds it to integers first, as
OpenCV takes a ``cv::Rect``: give integer boxes for the same boxes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..foundation.boxes import Box, validate_box
from ..foundation.errors import CaftrackError
from ..foundation.interface import Tracker, TrackResult
from ..networks.nanotrack import NanoTrackNet, NanoTrackParams, NanoTrackState, SearchOutput

_F32 = np.float32


class NanoTrackReplica(Tracker):
    """NanoTrack v2 run by caftrack (``nanotrack`` in the registry).

    ``net`` may be shared between trackers (the networks keep no state between calls);
    ``params``, ``models``, ``runtime`` and ``threads`` make one when it is not given
    (:class:`~caftrack.networks.nanotrack.NanoTrackNet`). ``runtime="cv2"`` gives
    ``cv2.TrackerNano``'s boxes on every frame; the default, onnxruntime, is about twice as fast;
    its network outputs differ from cv2.dnn's in the fifth decimal, which on long videos can turn
    a near-tie the other way (see :mod:`caftrack.networks.nanotrack`).
    """

    name = "nanotrack"

    def __init__(self, params: NanoTrackParams | None = None, models: str | Path | None = None,
                 net: NanoTrackNet | None = None, runtime: str = "onnxruntime", threads: int = 1) -> None:
        self.net = net or NanoTrackNet(params, models, runtime=runtime, threads=threads)
        self.template: np.ndarray | None = None
        self.state = NanoTrackState((0.0, 0.0), (0.0, 0.0))
        self.last: SearchOutput | None = None

    def init(self, frame: np.ndarray, box: Box) -> None:
        b = validate_box(box, np.asarray(frame).shape)
        self.template = self.net.template(frame, b)
        self.state = NanoTrackState.of_box(b)
        self.last = None

    def update(self, frame: np.ndarray) -> TrackResult:
        if self.template is None:
            raise CaftrackError("update() called before init()")
        out, best = self.state.step(self.net, frame, self.template)
        self.last = out
        info = {"state": best.box, "prob": best.prob, "index": best.index, "timings": dict(out.seconds)}
        box = (float(best.rect[0]), float(best.rect[1]), float(best.rect[2]), float(best.rect[3]))
        return TrackResult(box=box, confidence=best.score, info=info)
