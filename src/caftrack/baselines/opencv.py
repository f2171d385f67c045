"""OpenCV trackers behind the caftrack :class:`~caftrack.foundation.interface.Tracker` interface.

These are the baselines for the comparison of the paper's Tables 1-2 / Figs. 4-5 that OpenCV
ships: TLD (Kalal et al.), MIL (Babenko et al.) and OAB (online AdaBoost, Grabner et al.;
OpenCV's ``TrackerBoosting``), and CSK (Henriques et al. 2012, see below). The paper's other
columns (DLT, Frag, IVT, L1APG, MTT) have no OpenCV implementation; their published OTB results
can be scored as extra columns by ``caftrack report --published``. KCF, MOSSE, MedianFlow and
CSRT are extra, widely used references.

**CSK** is not in OpenCV. KCF (Henriques et al., TPAMI 2015) is CSK with multi-channel features;
the KCF paper itself states that with raw gray pixels and a Gaussian kernel KCF reduces to CSK.
``kind="csk"`` is therefore OpenCV's KCF restricted to raw gray pixels with no PCA compression
(``TrackerKCF_Params``: ``desc_pca = TrackerKCF_GRAY``, ``compress_feature = False``, plus
``desc_npca = GRAY`` and ``compressed_size = 1`` because OpenCV 5.1's KCF crashes with a single
feature slot; see :func:`_csk`). It keeps OpenCV's KCF details (Hann window, sub-pixel peak,
``resize`` of large targets), so it is a close, not bit-exact, stand-in for the CSK code whose
published OTB results are in ``results/CSK``.

Boxes: caftrack boxes are 0-based float ``(x, y, w, h)``; OpenCV's new-style trackers take and
return integer ``cv::Rect`` (0-based too), legacy trackers ``cv::Rect2d``. We round to the nearest
integer rectangle on init and clip it to the frame (:func:`to_cv_rect`: OpenCV's CSRT and TLD
fail on a rectangle reaching past the frame), and report OpenCV's box as floats. When OpenCV's
``update`` returns ``ok=False`` (target lost) the previous box is kept and ``info["lost"] = True``;
the tracker keeps being updated on later frames (some, e.g. TLD, re-detect).

**The smallest box each family takes** (:data:`MIN_BOX`, checked on that clipped rectangle; a
smaller one is a one-line :class:`~caftrack.foundation.errors.BoxError`, never a hang or a ``cv2.error``).
Measured with OpenCV 5.1.0 on the bundled clip, in the middle of the frame and against its
borders (``tests/test_baselines.py`` runs every kind at its minimum and one pixel below):

* ``mil`` and ``boosting`` draw random Haar features inside the box until one fits (two, or
  four, equal rectangles of at least 9 px in all strictly inside it): on a box with 4 px or
  fewer on a side no feature fits for most shapes (1 x n, 4 x 4, 3 x 5, 2 x 10 ...) and ``init``
  loops for ever, so they take 5 x 5 and larger;
* ``csrt`` fails (``cv2.error``, an empty patch) on a box 1 px wide or high, and on one 2 px wide
  or high against the frame's right or bottom border: 3 x 3 and larger;
* ``mosse`` fails (``cv2.error``, a 1-px FFT window) on a box 1 px wide or high: 2 x 2 and larger;
* ``kcf``, ``csk``, ``medianflow`` and ``tld`` run on any box of at least 1 x 1; TLD slowly on
  tiny ones, since its detector then scans very many windows (measured on the 320 x 240 clip,
  seconds a frame: 1 x 1 2.2, 2 x 2 0.4, 5 x 5 0.05 in the middle; 3 x 3 0.9, 8 x 8 0.1 in a
  corner), but it does not hang.

Any ``cv2.error`` raised by OpenCV in ``init`` or ``update`` all the same comes out as a one-line
:class:`~caftrack.foundation.errors.CaftrackError` naming the tracker. A frame whose size differs from the
first one is refused with a :class:`~caftrack.foundation.errors.FrameError`, as CAF refuses it.

Frames may be gray ``(H, W)`` or BGR ``(H, W, 3)``; all OpenCV trackers here get a 3-channel BGR
frame (gray is replicated, which is lossless for those that convert back to gray internally).

**NanoTrack** (``kind="nano"``, ``opencv-nano``) is ``cv.TrackerNano`` with the two ONNX files shipped in
``caftrack/data/models/nanotrack-v2`` (checked by SHA-256 before use). Gray frames are replicated
to BGR here too: OpenCV 5.1 does not refuse a 1-channel frame, whose blob has one channel where the
network takes three, and gives other boxes (mean IoU fed gray / fed replicated: Car4 .820 / .807,
Dog1 .722 / .808, Suv .593 / .699). It never reports failure; its width and height never go
below 10 pixels (a 2x2 box becomes 10x10 on the first update) and its box may reach past the
frame's edges (only the centre is kept inside). Its confidence is ``getTrackingScore()``.
caftrack's own implementation of the same steps is :mod:`caftrack.baselines.nanotrack`.
"""

from __future__ import annotations

import os
import re
from typing import Any, Callable

import numpy as np

from ..foundation.boxes import Box, validate_box
from ..foundation.errors import BoxError, CaftrackError, FrameError
from ..foundation.interface import Tracker, TrackResult


def _cv2():
    import cv2  # imported lazily: cv2 is heavy and not needed by ``caftrack --help``

    return cv2


#: OpenCV's KCF stops updating and reports failure when the correlation peak is below
#: ``detect_thresh`` (0.5 by default); the KCF and CSK of the papers (and of the published OTB
#: results) never stop. With 0.5 OpenCV's KCF gave up on 92% of Crossing's frames (mean IoU
#: 0.08); with 0 it scores 0.62. Both kinds therefore run with ``detect_thresh = 0``.
DETECT_THRESH = 0.0


def _kcf(cv2):
    p = cv2.TrackerKCF_Params()
    p.detect_thresh = DETECT_THRESH
    return cv2.TrackerKCF_create(p)


def _csk(cv2):
    p = cv2.TrackerKCF_Params()
    # Raw gray pixels only (the default adds colour names), PCA compression off. OpenCV 5.1's
    # KCF cannot run with a single feature slot: GRAY only in desc_pca asserts
    # (compressed_sz <= channels) and GRAY only in desc_npca fails on an empty matrix; the
    # configuration OpenCV maintainers give for gray-only KCF (opencv_contrib issue #1472) is
    # GRAY in both slots with compressed_size 1, a 1x1 projection of the same gray channel.
    p.desc_pca = cv2.TrackerKCF_GRAY
    p.desc_npca = cv2.TrackerKCF_GRAY
    p.compress_feature = False
    p.compressed_size = 1
    p.detect_thresh = DETECT_THRESH
    return cv2.TrackerKCF_create(p)


def _nano(cv2):
    # the two ONNX files shipped in caftrack/data/models/nanotrack-v2, checked by SHA-256
    from ..networks.nanotrack import nanotrack_model_paths

    paths = nanotrack_model_paths()
    p = cv2.TrackerNano_Params()
    p.backbone = str(paths.backbone)
    p.neckhead = str(paths.head)
    # OpenCV 5.1 warns on stderr that its new DNN engine ignores the (default CPU) target: mute it
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
    try:
        return cv2.TrackerNano_create(p)
    finally:
        cv2.utils.logging.setLogLevel(level)


#: kind -> (factory taking the cv2 module, is_legacy, description)
KINDS: dict[str, tuple[Callable, bool, str]] = {
    "tld": (lambda cv2: cv2.legacy.TrackerTLD_create(), True, "TLD, Kalal et al. TPAMI 2012"),
    "mil": (lambda cv2: cv2.TrackerMIL_create(), False, "MIL, Babenko et al. CVPR 2009"),
    "boosting": (
        lambda cv2: cv2.legacy.TrackerBoosting_create(),
        True,
        "online AdaBoost (the paper's OAB), Grabner et al. BMVC 2006",
    ),
    "kcf": (_kcf, False, "KCF, Henriques et al. TPAMI 2015 (gray + colour names, PCA)"),
    "csk": (_csk, False, "CSK = KCF on raw gray pixels, no PCA (Henriques et al. ECCV 2012)"),
    "mosse": (lambda cv2: cv2.legacy.TrackerMOSSE_create(), True, "MOSSE, Bolme et al. CVPR 2010"),
    "medianflow": (
        lambda cv2: cv2.legacy.TrackerMedianFlow_create(),
        True,
        "Median Flow, Kalal et al. ICPR 2010",
    ),
    "csrt": (lambda cv2: cv2.TrackerCSRT_create(), False, "CSR-DCF, Lukezic et al. CVPR 2017"),
    "nano": (_nano, False, "NanoTrack v2, a learned Siamese tracker (H. Chu; OpenCV's cv.TrackerNano)"),
}

#: Kinds whose OpenCV ``init`` only stores the box: their first ``update`` learns the filter
#: at the *old* box on the new frame without detecting, so every later box lags one frame
#: (seen with OpenCV 5.1 KCF on a target moving 3 px/frame: IoU stuck at 0.72; MOSSE,
#: whose search window is the box itself, loses such a target on frame 2). We call
#: ``update`` once on the first frame right after ``init`` (a common OpenCV idiom), so the
#: filter is trained on frame 1 and detection starts on frame 2, as in the KCF/CSK papers.
PRIME_ON_FIRST_FRAME = frozenset({"kcf", "csk", "mosse"})

#: Kinds whose ``getTrackingScore()`` is the confidence (NanoTrack: the penalised, windowed
#: classification score of the best cell, in [0, 1]); the others report 1.0 / 0.0.
SCORED = frozenset({"nano"})

#: the smallest frame (width, height) a kind takes: OpenCV 5.1's TLD segfaults on a 1 x 5000 frame and
#: spins for ever on 8 x 8 (5 x 5 box), 16 x 16 (10 x 10), 24 x 24 and 32 x 32 (20 x 20) frames of a
#: flat background; at 48 x 48 boxes of 5 to 46 px tracked (measured, issue 29 case 7)
MIN_FRAME: dict[str, tuple[int, int]] = {"tld": (48, 48)}

#: kind -> the smallest box ``(w, h)`` in whole pixels, inside the frame, that OpenCV's tracker
#: takes (module docstring: measured; smaller boxes hang in ``init`` or raise ``cv2.error``)
MIN_BOX: dict[str, tuple[int, int]] = {
    "mil": (5, 5), "boosting": (5, 5),  # random Haar features: no feature fits a smaller box
    "csrt": (3, 3),  # a 1-px box, or a 2-px one at the right or bottom border: an empty patch
    "mosse": (2, 2),  # a 1-px wide or high box: a 1-px FFT window
    "kcf": (1, 1), "csk": (1, 1), "medianflow": (1, 1), "tld": (1, 1),  # tld: slowly on tiny boxes
    "nano": (1, 1),  # NanoTrack makes any box at least 10x10 on its first update
}


def _as_bgr(frame: np.ndarray) -> np.ndarray:
    frame = np.asarray(frame)
    if frame.dtype != np.uint8:
        raise FrameError(f"frames must be uint8, got {frame.dtype}")
    if frame.ndim == 2:
        return np.ascontiguousarray(np.repeat(frame[:, :, None], 3, axis=2))
    if frame.ndim == 3 and frame.shape[2] == 3:
        return np.ascontiguousarray(frame)
    if frame.ndim == 3 and frame.shape[2] == 1:
        return np.ascontiguousarray(np.repeat(frame, 3, axis=2))
    raise FrameError(f"frames must be (H, W) gray or (H, W, 3) BGR, got shape {frame.shape}")


def to_cv_rect(box: Box, frame_shape: tuple[int, ...] | None = None) -> tuple[int, int, int, int]:
    """0-based float box -> OpenCV integer rect: rounded (at least 1x1) and, given the frame's
    shape, clipped to the frame (its width or height is then 0 when nothing of it is inside)."""
    x, y, w, h = box
    rx, ry, rw, rh = int(round(x)), int(round(y)), max(1, int(round(w))), max(1, int(round(h)))
    if frame_shape is None:
        return rx, ry, rw, rh
    fh, fw = int(frame_shape[0]), int(frame_shape[1])
    x0, y0 = min(max(rx, 0), fw), min(max(ry, 0), fh)
    x1, y1 = max(min(rx + rw, fw), x0), max(min(ry + rh, fh), y0)
    return x0, y0, x1 - x0, y1 - y0


def _one_line(exc: Exception) -> str:
    """OpenCV's multi-line ``cv2.error`` text as one short line (its ``error: (...)`` part)."""
    text = " ".join(str(exc).split())
    m = re.search(r"error: (\(.*)$", text)
    return (m.group(1) if m else text)[:300]


#: OpenCV's environment variables that take a whole number; a bad value made OpenCV fail inside a
#: tracker's ``init`` with a message about the box (issue 29 case 28)
OPENCV_NUMBER_VARIABLES = ("OPENCV_FOR_THREADS_NUM",)


def check_opencv_environment() -> None:
    """A one-line :class:`CaftrackError` when one of :data:`OPENCV_NUMBER_VARIABLES` is set to
    something that is not a whole number >= 0."""
    for name in OPENCV_NUMBER_VARIABLES:
        value = os.environ.get(name)
        if value is not None and not value.strip().isdecimal():
            raise CaftrackError(f"environment variable {name}={value!r} is not a whole number >= 0 "
                                "(OpenCV reads it): unset it or give a number")


class OpenCVTracker(Tracker):
    """One OpenCV tracker (``kind`` in :data:`KINDS`) behind ``init`` / ``update``.

    ``TrackResult.info`` holds ``lost`` (OpenCV reported failure this frame; the box is the
    last good one) and ``kind``. ``seed`` seeds OpenCV's RNG at ``init`` (MIL, OAB, TLD sample
    randomly). OpenCV trackers give no confidence: ``confidence`` is 1.0 on
    success and 0.0 when lost, except NanoTrack (``kind="nano"``), whose confidence is its
    ``getTrackingScore()``.
    """

    def __init__(self, kind: str = "kcf", seed: int = 0) -> None:
        kind = kind.lower()
        if kind not in KINDS:
            raise CaftrackError(f"unknown OpenCV tracker kind {kind!r}; valid: {', '.join(KINDS)}")
        check_opencv_environment()
        self.kind = kind
        self.seed = int(seed)
        self.name = f"opencv-{kind}"
        self._impl: Any = None  # the cv2 tracker object, made by init
        self._legacy = KINDS[kind][1]
        self._box: Box | None = None
        self._frame_shape: tuple[int, ...] = ()

    def init(self, frame: np.ndarray, box: Box) -> None:
        img = _as_bgr(frame)
        b = validate_box(box, img.shape)
        fw, fh = MIN_FRAME.get(self.kind, (1, 1))
        if img.shape[1] < fw or img.shape[0] < fh:
            raise FrameError(f"{self.name} needs frames of at least {fw}x{fh} pixels, got "
                             f"{img.shape[1]}x{img.shape[0]} (OpenCV's {self.kind} crashes or hangs on smaller ones)")
        rect = to_cv_rect(b, img.shape)
        mw, mh = MIN_BOX[self.kind]
        if rect[2] < mw or rect[3] < mh:
            raise BoxError(f"{self.name} needs a box of at least {mw}x{mh} pixels inside the frame; box {b} "
                           f"covers {rect[2]}x{rect[3]} (OpenCV's {self.kind} cannot start on it)")
        cv2 = _cv2()
        # MIL, OAB and TLD draw samples from OpenCV's (per-thread) RNG: seed it so a run is
        # reproducible. Byte-identical results also need cv2.setNumThreads(1) (the runner does).
        cv2.setRNGSeed(self.seed)
        self._impl = None
        self._frame_shape = img.shape[:2]
        try:
            impl = KINDS[self.kind][0](cv2)
            if self._legacy:
                ok = impl.init(img, tuple(float(v) for v in rect))
                if ok is False:
                    raise CaftrackError(f"OpenCV {self.kind} could not initialise on box {b}")
            else:
                impl.init(img, rect)
            if self.kind in PRIME_ON_FIRST_FRAME:
                impl.update(img)
        except cv2.error as exc:
            raise CaftrackError(f"{self.name} cannot start on box {b} ({rect[2]}x{rect[3]} px at "
                                f"{rect[0]},{rect[1]}): OpenCV error {_one_line(exc)}") from None
        self._impl = impl
        self._box = b

    def update(self, frame: np.ndarray) -> TrackResult:
        if self._impl is None or self._box is None:
            raise CaftrackError("update() called before init()")
        img = _as_bgr(frame)
        shape = img.shape[:2]
        if shape != self._frame_shape:
            raise FrameError(f"frame size changed from {self._frame_shape[1]}x{self._frame_shape[0]} "
                             f"to {shape[1]}x{shape[0]}")
        cv2 = _cv2()
        try:
            ok, rect = self._impl.update(img)
        except cv2.error as exc:
            raise CaftrackError(f"{self.name} failed to update from box {self._box}: OpenCV error "
                                f"{_one_line(exc)}") from None
        out = tuple(float(v) for v in rect) if ok else ()
        if ok and len(out) == 4 and out[2] > 0 and out[3] > 0 and all(np.isfinite(out)):
            self._box = (out[0], out[1], out[2], out[3])
            score = float(self._impl.getTrackingScore()) if self.kind in SCORED else 1.0
            return TrackResult(box=self._box, confidence=score, info={"lost": False, "kind": self.kind})
        return TrackResult(box=self._box, confidence=0.0, info={"lost": True, "kind": self.kind})
