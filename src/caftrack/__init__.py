"""caftrack: the Classifier Adaptive Fusion tracker (Xin, Du, Shi, IEEE Access 2019).

Quick start::

    import cv2
    from caftrack import CAFTracker
    tracker = CAFTracker()                 # shipped weights, paper defaults
    tracker.init(first_frame, (x, y, w, h))  # 0-based float box
    result = tracker.update(next_frame)    # TrackResult(box, confidence, info)
"""

from .foundation.openmp_spin import shorten_openmp_spin

shorten_openmp_spin()  # before anything imports torch: speed only (foundation/openmp_spin.py)

from .foundation.boxes import Box  # noqa: E402
from .foundation.errors import CaftrackError  # noqa: E402
from .foundation.interface import Tracker, TrackResult  # noqa: E402
from .tracking.config import CAFConfig  # noqa: E402

__version__ = "0.11.0"

__all__ = ["Box", "CAFConfig", "CAFTracker", "CaftrackError", "Tracker", "TrackResult", "__version__"]


def __getattr__(name):  # lazy: importing caftrack does not import torch
    if name == "CAFTracker":
        from .tracking.tracker import CAFTracker

        return CAFTracker
    raise AttributeError(name)
