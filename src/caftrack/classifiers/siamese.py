"""A learned Siamese classifier in CAF's fusion: NanoTrack v2's network (caf-plus, settings ``siamese``).

NanoTrack (:mod:`caftrack.networks.nanotrack`, the shipped ONNX files of ``cv2.TrackerNano``)
was trained on GOT-10k to tell one object from its surroundings; CAF's other classifiers learned
to reconstruct CIFAR patches (the auto-encoders) or are hand-made (filter, histograms). As a
classifier of the fusion (paper III.B, with M = 5 in caf-plus):

* :meth:`~SiameseClassifier.start`: the template features of the first frame's box. They are
  never replaced: the first frame's appearance is not forgotten, whatever the video does later.
* :meth:`~SiameseClassifier.look`: one search crop around the motion model's prediction (sized for
  the prediction's box, as NanoTrack sizes it for its own state), the backbone and head, and the
  decoding of ``cv2.TrackerNano``; NanoTrack's own box (its penalised, cosine-windowed best cell)
  is a :class:`~caftrack.classifiers.base.Proposal`: ``siamese.seed_fraction`` of the particles
  are drawn around it, at its scale.
* :meth:`~SiameseClassifier.score`: each particle's confidence is read at its centre, bilinear
  between the 16 x 16 cells, 0 outside the map: the foreground probability (softmax of the two
  classification logits), or (``readout = "margin"``) the logit margin over a reference peak,
  clipped to [0, 1], which does not saturate; optionally (``overlap``) times the IoU of the
  particle's box with the box the network regresses there.
* :meth:`~SiameseClassifier.redetect`: the whole frame, searched in crops at the target's scale,
  for the recovery policy (:mod:`caftrack.tracking.recovery`) when the target is lost.
* :meth:`~SiameseClassifier.track_find` (``recovery.local_first``): NanoTrack itself, run beside
  the fusion from the first frame (its own state, search, cosine window and size update, never set
  from the fusion's estimate); while the target is lost, recovery looks at its box first.
* :meth:`~SiameseClassifier.learn`: the network is not fine-tuned; the margin's reference peak
  follows the learned frames (as the correlation filter's does).

Centres: caftrack's state centre is ``x + (w - 1) / 2`` (OTB's rule), NanoTrack's ``x + w / 2``;
the read-out and the proposal convert between the two.
"""

from __future__ import annotations

import functools
import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import torch

from ..foundation.errors import ConfigError
from ..foundation.settings import Section, setting
from ..networks.nanotrack import (
    NanoTrackBox,
    NanoTrackNet,
    NanoTrackParams,
    NanoTrackState,
    SearchOutput,
    as_bgr,
    bilinear,
    search_scale,
)
from ..patches.warping import ASPECT, PATCH_SIZE, SCALE, box_to_state, state_to_box, states_to_boxes
from .base import Classifier, FrameView, Proposal, Refiner
from .running_average import ReferencePeak

#: NanoTrack's centre is half a pixel right of and below caftrack's (x + w/2 against x + (w-1)/2)
HALF = 0.5
#: ``siamese.report_calibration``: the first frame's bias is clipped to [1/BIAS_CLIP, BIAS_CLIP] per side
BIAS_CLIP = 1.5


def _sides_divided(boxes: np.ndarray, factors: tuple[float, float]) -> np.ndarray:
    """``(N, 4)`` boxes (x, y, w, h) with w and h divided by ``factors`` about the same centres
    (x moves by half the change of w, whichever centre convention, x + w/2 or x + (w-1)/2)."""
    out = boxes.copy()
    out[:, 2] = boxes[:, 2] / factors[0]
    out[:, 3] = boxes[:, 3] / factors[1]
    out[:, :2] = boxes[:, :2] + (boxes[:, 2:] - out[:, 2:]) / 2
    return out


def _overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of ``(N, 4)`` boxes ``a`` and ``b`` (x, y, w, h; continuous); 0 where ``b`` is NaN."""
    x1 = np.maximum(a[:, 0], b[:, 0])
    y1 = np.maximum(a[:, 1], b[:, 1])
    x2 = np.minimum(a[:, 0] + a[:, 2], b[:, 0] + b[:, 2])
    y2 = np.minimum(a[:, 1] + a[:, 3], b[:, 1] + b[:, 3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    union = a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - inter
    return np.nan_to_num(np.where(union > 0, inter / np.where(union > 0, union, 1), 0.0))


@functools.lru_cache(maxsize=1)
def _crop_pool(pid: int) -> ThreadPoolExecutor:
    """Two threads (of process ``pid``: a forked child makes its own) for the Siamese searches that
    are independent of each other: the whole-frame search's crops, and NanoTrack's own step beside
    the fusion's search. Each is one onnxruntime run, which releases the GIL, so two run at once on
    two cores (speed only: the same outputs; the crops are compared in their grid order, so the
    find is the same; Skiing's look stage, mean over its frames, 27.6 / 21.6 -> 20.5 / 18.6 ms in
    two alternating rounds)."""
    return ThreadPoolExecutor(max_workers=2, thread_name_prefix="caftrack-siamese")


def _bgr(view: FrameView) -> np.ndarray:
    return view.memo("siamese.bgr", lambda: as_bgr(view.image))


@dataclass(frozen=True)
class SiameseConfig(Section):
    """caf-plus's Siamese classifier: NanoTrack v2's learned network on a search crop around the
    prediction (:mod:`caftrack.classifiers.siamese`; crop and decoding of ``cv2.TrackerNano``)."""

    KEY = "siamese"
    #: the engine of the per-frame search: onnxruntime (the faster here) or cv2 (cv2.dnn, the
    #: numbers of cv2.TrackerNano to the last bit); networks/nanotrack.py has the timings
    runtime: str = setting("onnxruntime", choices=("onnxruntime", "cv2"))
    #: a particle's confidence, read at its centre: "prob" = the foreground probability (softmax,
    #: saturates near 1 over the whole target); "margin" = the logit margin (foreground minus
    #: background logit) over a reference peak, clipped to [0, 1] (the first search's peak, then
    #: running on learned frames, as the correlation filter's response)
    readout: str = setting("prob", choices=("prob", "margin"))
    #: times the IoU of the particle's box with the box the network regresses there
    overlap: bool = setting(False)
    #: fraction of the particles drawn around NanoTrack's own box each frame (its windowed,
    #: penalised best cell), translation std seed_std x sqrt(w h); 0 = no seeds
    seed_fraction: float = setting(0.0, 0.0, 1.0)
    seed_std: float = setting(0.05, 0.0, 10.0)
    #: seeds take the scale of NanoTrack's regressed box (else the last estimate's)
    seed_scale: bool = setting(True)
    #: after the fusion the estimate takes the size of the box the network regresses at its
    #: centre, blended with rate size_lr x probability (NanoTrack's own size update, at the
    #: estimate); its aspect then follows the network's (set motion.aspect_bound = 0)
    box_size: bool = setting(False)
    #: caf-plus (0.8, lever 14): the box the tracker *reports* has its width and height divided by
    #: the network's bias on this target, measured once on the first frame (the box it regresses at
    #: the given box's centre over the given box, per side, clipped to [1/1.5, 1.5]), about the
    #: same centre; the tracking state (and so every centre, the search, the particles, the
    #: seeds) is left as the network sees it
    report_calibration: bool = setting(False)
    # NanoTrack's post-processing that picks its box: cv2.TrackerNano's values
    window_influence: float = setting(0.455, 0.0, 1.0)
    penalty_k: float = setting(0.055, 0.0, 10.0)
    size_lr: float = setting(0.37, 0.0, 1.0)



class SiameseClassifier(Classifier):
    """NanoTrack v2 as a classifier of the fusion (module docstring)."""

    sections = (SiameseConfig,)
    #: recovery's share of the particles and ``local_first`` (its own track); the motion model's
    #: aspect bound (checked against ``box_size``)
    shared = ("recovery", "motion")

    @classmethod
    def check_settings(cls, name, settings, classifiers):
        if settings.siamese.box_size and name in classifiers and settings.motion.aspect_bound:
            raise ConfigError("siamese.box_size lets the network set the box's aspect: set motion.aspect_bound=0")

    @classmethod
    def seed_fraction(cls, settings):
        return settings.siamese.seed_fraction

    @classmethod
    def load(cls, config, names):
        s = config.siamese
        params = NanoTrackParams(window_influence=s.window_influence, penalty_k=s.penalty_k, size_lr=s.size_lr)
        return NanoTrackNet(params, runtime=s.runtime, threads=1)

    def start(self, view, box):
        self.net: NanoTrackNet = self.resources
        self.template = self.net.template(_bgr(view), box)
        self.aspect0 = float(box_to_state(box)[ASPECT])
        self.out: SearchOutput | None = None
        self.reference = ReferencePeak()  # of the logit margin (readout "margin")
        self.refiner = BoxSize(self) if self.config.siamese.box_size else None
        #: NanoTrack's own state, stepped on every frame with ``recovery.local_first`` and never
        #: set from the fusion's estimate (:meth:`track_find`)
        self.track = NanoTrackState.of_box(box)
        s = self.config.siamese
        #: ``siamese.report_calibration``: the network's box on the first frame over the given box,
        #: (w, h), by which the reported box's sides are divided (1, 1 without calibration)
        self.report_bias = self._first_frame_bias(view, box) if s.report_calibration else (1.0, 1.0)

    def _first_frame_bias(self, view: FrameView, box) -> tuple[float, float]:
        """The box the network regresses at the first box's centre, on the first frame searched
        around it, over the first box (the truth): its size bias for this target, clipped to
        [1/BIAS_CLIP, BIAS_CLIP] per side (a larger one is taken for a failed search, not a bias)."""
        x, y, w, h = (float(v) for v in box)
        center = (x + (w - 1) / 2, y + (h - 1) / 2)  # caftrack's convention (box_to_state)
        out = self._search(view, center, (w, h))
        found = out.boxes_at(np.array([[center[0] + HALF, center[1] + HALF]]))[0]
        if not np.isfinite(found).all():
            return (1.0, 1.0)
        bias = np.clip(found[2:] / np.array([w, h]), 1 / BIAS_CLIP, BIAS_CLIP)
        return (float(bias[0]), float(bias[1]))

    def report(self, box):
        """``siamese.report_calibration``: the box with its width and height divided by the first
        frame's bias about its centre, so every centre error (P@20) is the estimate's, to float rounding."""
        if self.report_bias == (1.0, 1.0):
            return box
        return tuple(float(v) for v in _sides_divided(np.array([box], dtype=np.float64), self.report_bias)[0])

    def _search(self, view: FrameView, center: tuple[float, float], size: tuple[float, float]) -> SearchOutput:
        return self.net.search(_bgr(view), (center[0] + HALF, center[1] + HALF), size, self.template)

    def _proposal(self, best: NanoTrackBox, fraction: float, std: float, score: float | None = None) -> Proposal:
        scale = None
        if self.config.siamese.seed_scale:  # the box's area at the tracker's fixed aspect
            scale = math.sqrt(best.size[0] * best.size[1] / self.aspect0) / PATCH_SIZE
        return Proposal((best.center[0] - HALF, best.center[1] - HALF), fraction, std, scale,
                        score=best.prob if score is None else score)

    def look(self, view):
        assert view.prediction is not None
        _, _, w, h = state_to_box(view.prediction)
        center = (float(view.prediction[0]), float(view.prediction[1]))
        pending = None
        if self.config.recovery.local_first and not view.has("siamese.track"):
            _bgr(view)  # computed here, not in two threads at once
            # NanoTrack's own step and the fusion's search are independent: with onnxruntime
            # (sessions release the GIL, thread-safe) they run on two threads at once
            pending = _crop_pool(os.getpid()).submit(self._step_track, view) if self.net.thread_safe else None
        self.out = self._search(view, center, (w, h))
        if pending is not None:
            pending.result()
        elif self.config.recovery.local_first:
            self._step_track(view)  # memoised: already stepped if recovery asked for its find
        self.peak = float(self.out.margin.max())
        self.reference.first(self.peak)
        self.presence = self._confidence(self.peak)
        s = self.config.siamese
        return self._proposal(self.out.best(), s.seed_fraction, s.seed_std) if s.seed_fraction else None

    def _step_track(self, view: FrameView) -> tuple[SearchOutput, NanoTrackBox]:
        """NanoTrack's own step on this frame, once per frame (:meth:`NanoTrackState.step`)."""
        return view.memo("siamese.track", lambda: self.track.step(self.net, _bgr(view), self.template))

    def track_find(self, view):
        """``recovery.local_first``: NanoTrack's own box on this frame (its track never follows
        the fusion, so it keeps the target where the fusion has lost it and NanoTrack has not),
        ``score`` its margin over the reference (the scale of :meth:`redetect`'s)."""
        out, best = self._step_track(view)
        margin = float(out.margin[best.index])
        s = self.config
        return self._proposal(best, s.recovery.fraction, s.siamese.seed_std, score=self._confidence(margin))

    def _over_reference(self, margin):
        """Margins (a number or an array) on the read-out's [0, 1] scale: over the reference peak, clipped."""
        return np.clip(margin / self.reference.value, 0.0, 1.0)

    def _confidence(self, margin: float) -> float:
        """The read-out's confidence for a peak: the margin over the reference, or the probability."""
        if self.config.siamese.readout == "margin":
            return float(self._over_reference(margin))
        return float(1.0 / (1.0 + np.exp(-margin)))

    def _readout(self, centers: np.ndarray) -> np.ndarray:
        """The read-out at NanoTrack-convention image points ``(N, 2)``, before the overlap factor:
        the margin over the reference (readout "margin") or the probability; 0 outside the map."""
        assert self.out is not None
        if self.config.siamese.readout == "margin":
            return self._over_reference(bilinear(self.out.margin, self.out.image_to_map(centers), 0.0))
        return self.out.prob_at(centers, outside=0.0)

    def score(self, view, states):
        assert self.out is not None
        s = self.config.siamese
        centers = states[:, :2].numpy() + HALF
        conf = self._readout(centers)
        if s.overlap:
            conf = conf * _overlap(states_to_boxes(states).numpy(), self.out.boxes_at(centers))
        return torch.from_numpy(conf.astype(np.float32))

    def redetect(self, view: FrameView, size: tuple[float, float], max_crops: int) -> Proposal | None:
        """The best cell over the whole frame, searched in a grid of crops at the target's ``size``
        (crops enlarged until at most ``max_crops`` cover the frame), by its logit margin (no window,
        no penalty): a proposal at its box, ``score`` its confidence on the read-out's scale."""
        H, W = view.shape
        _, scale_z, crop = search_scale(size[0], size[1])
        # the map's grid points cover the crop's central 16 cells x 16 px / scale_z image pixels
        cover = 15 * 16 / scale_z
        k = max(1.0, math.sqrt(math.ceil(W / cover) * math.ceil(H / cover) / max_crops))
        size = (size[0] * k, size[1] * k)
        cover *= k
        nx, ny = max(1, math.ceil(W / cover)), max(1, math.ceil(H / cover))
        centers = [((ix + 0.5) * W / nx, (iy + 0.5) * H / ny) for iy in range(ny) for ix in range(nx)]
        best: tuple[float, SearchOutput] | None = None
        # onnxruntime's sessions may run from two threads at once; cv2.dnn's nets may not
        run = _crop_pool(os.getpid()).map if self.net.thread_safe else map
        for out in run(lambda c: self._search(view, c, size), centers):  # in the grid's order
            peak = float(out.margin.max())
            if best is None or peak > best[0]:
                best = (peak, out)
        return None if best is None else self._find(best[1])

    def search_at(self, view, center, size):
        """One search crop around ``center`` at the target's ``size`` (``recovery.last_seen``): its
        best cell by the logit margin (no window, no penalty), as :meth:`redetect`'s."""
        return self._find(self._search(view, (float(center[0]), float(center[1])), (float(size[0]), float(size[1]))))

    def _find(self, out: SearchOutput) -> Proposal:
        """The proposal at the best cell of a search by its logit margin, ``score`` its confidence
        on the read-out's scale."""
        peak = self._confidence(float(out.margin.max()))
        i, j = np.unravel_index(int(np.argmax(out.margin)), out.margin.shape)
        x, y, bw, bh = (float(v) for v in out.boxes[i, j])
        center = (x + bw / 2 - HALF, y + bh / 2 - HALF)
        scale = math.sqrt(bw * bh / self.aspect0) / PATCH_SIZE if self.config.siamese.seed_scale else None
        return Proposal(center, self.config.recovery.fraction, self.config.siamese.seed_std, scale, score=peak)

    def learn(self, view, estimate, step):
        """The network is not fine-tuned; the margin's reference peak follows the learned frames."""
        self.reference.follow(self.peak)
        return False

    def box_at(self, estimate) -> tuple[np.ndarray, float] | None:
        """The box regressed at the estimate's centre and the confidence there (None outside the
        map): the foreground probability there (NanoTrack's own rule)."""
        assert self.out is not None
        center = estimate[:2].numpy()[None] + HALF
        box = self.out.boxes_at(center)[0]
        if not np.isfinite(box).all():
            return None
        return box, float(self.out.prob_at(center)[0])


class BoxSize(Refiner):
    """``siamese.box_size``: after the fusion the estimate (and every particle) takes the size of
    the box the network regresses at the estimate's centre, blended as NanoTrack blends its own
    size: at rate ``size_lr`` x the foreground probability there. Its aspect follows."""

    def __init__(self, siamese: SiameseClassifier):
        self.siamese = siamese

    def start(self, view, box):
        pass

    def learn(self, view, estimate):
        pass

    def refine(self, view, previous, estimate, particles):
        found = self.siamese.box_at(estimate)
        if found is None:
            return
        box, prob = found
        rate = self.siamese.config.siamese.size_lr * prob
        _, _, w, h = state_to_box(estimate)
        w = rate * float(box[2]) + (1 - rate) * w
        h = rate * float(box[3]) + (1 - rate) * h
        H, W = view.shape
        w, h = min(max(w, 4.0), float(W)), min(max(h, 4.0), float(H))
        estimate[SCALE] = w / PATCH_SIZE
        estimate[ASPECT] = h / w
        particles[:, SCALE] = estimate[SCALE]
        particles[:, ASPECT] = estimate[ASPECT]
