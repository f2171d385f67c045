"""A colour-histogram classifier: the fourth classifier of ``caf-plus`` (Staple's per-pixel score).

Bertinetto et al., "Staple: Complementary Learners for Real-Time Tracking" (CVPR 2016), pair a
correlation filter, which is sensitive to deformation, with colour histograms, which ignore
the layout of the target. Here:

* a foreground histogram from the target box shrunk by ``inner`` x its mean side, and a
  background histogram from the search window outside the box; 32 bins per colour channel
  (joint 32^3 bins for BGR, 32 bins for gray images);
* per pixel, ``P(target | colour) = f / (f + b)`` with ``f`` and ``b`` the two normalised
  histograms' values (0 where both are 0);
* per particle, the mean of that probability over the particle's box shrunk the same way,
  from an integral image (one ``cv2.integral`` per frame, four lookups per particle);
* updated as running averages with rate ``eta`` (Staple: 0.04).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch

from ..foundation.settings import Section, setting
from ..patches.warping import box_to_state, state_to_box, states_to_boxes
from .base import Classifier
from .running_average import blend
from .search_window import SearchWindow, TargetWindows, WindowConfig


@dataclass(frozen=True)
class ColorConfig(Section):
    """caf-plus's colour histograms (:mod:`caftrack.classifiers.color_model`; Staple's values)."""

    KEY = "color"
    learning_rate: float = setting(0.04, 0.0, 1.0)
    inner: float = setting(0.2, 0.0, 0.9)  # the box shrunk by inner x its mean side for the foreground

BINS_PER_CHANNEL = 32


def bin_indices(patch: np.ndarray, color: bool = True) -> np.ndarray:
    """``(H, W[, 3])`` uint8 -> ``(H, W)`` histogram bin of every pixel (``color`` False: of the
    first channel only, for gray images stored as three equal channels)."""
    shift = 8 - int(np.log2(BINS_PER_CHANNEL))
    if patch.ndim == 3 and not color:
        patch = patch[..., 0]
    q = (patch >> shift).astype(np.int32)
    if q.ndim == 2:
        return q
    return (q[..., 0] * BINS_PER_CHANNEL + q[..., 1]) * BINS_PER_CHANNEL + q[..., 2]


def _inner_box(box_uv: np.ndarray, inner: float) -> np.ndarray:
    """``(N, 4)`` template boxes (x0, y0, x1, y1) shrunk by ``inner`` x their mean side on every side / 2."""
    w = box_uv[:, 2] - box_uv[:, 0]
    h = box_uv[:, 3] - box_uv[:, 1]
    d = inner * (w + h) / 4
    d = np.minimum(d, np.minimum(w, h) / 2 - 0.5).clip(min=0)
    return np.stack([box_uv[:, 0] + d, box_uv[:, 1] + d, box_uv[:, 2] - d, box_uv[:, 3] - d], 1)


def _span(first: float, last: float) -> slice:
    """Rows or columns ``first .. last`` (inclusive, clipped at 0) as a slice."""
    return slice(max(0, int(first)), max(0, int(last) + 1))


class ColorModel:
    def __init__(self, color: bool, inner: float = 0.2):
        self.color = color
        self.num_bins = BINS_PER_CHANNEL ** (3 if color else 1)
        self.inner = inner
        self.fg: np.ndarray | None = None
        self.bg: np.ndarray | None = None

    def _histograms(self, bins: np.ndarray, box_uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h, w = bins.shape
        x0, y0, x1, y1 = _inner_box(box_uv[None], self.inner)[0]
        inner = np.zeros((h, w), bool)
        inner[_span(np.ceil(y0), np.floor(y1)), _span(np.ceil(x0), np.floor(x1))] = True  # pixels inside
        bx0, by0, bx1, by1 = box_uv
        outer = np.ones((h, w), bool)
        outer[_span(np.floor(by0), np.ceil(by1)), _span(np.floor(bx0), np.ceil(bx1))] = False  # all it touches
        fg = np.bincount(bins[inner], minlength=self.num_bins).astype(np.float64)
        bg = np.bincount(bins[outer], minlength=self.num_bins).astype(np.float64)
        return fg / max(fg.sum(), 1.0), bg / max(bg.sum(), 1.0)

    def learn(self, patch: np.ndarray, window: SearchWindow, box: tuple[float, float, float, float],
              rate: float = 1.0) -> None:
        """Histograms from the window ``patch`` with the target at the 0-based image ``box``."""
        corners = self._box_to_template(window, np.asarray([box], float))[0]
        fg, bg = self._histograms(bin_indices(patch, self.color), corners)
        self.fg = blend(self.fg, fg, rate)
        self.bg = blend(self.bg, bg, rate)

    def probability(self, patch: np.ndarray) -> np.ndarray:
        """``(H, W)`` per-pixel probability of belonging to the target."""
        if self.fg is None or self.bg is None:
            raise RuntimeError("learn() before probability()")
        bins = bin_indices(patch, self.color)
        f = self.fg[bins]
        b = self.bg[bins]
        s = f + b
        return np.where(s > 0, f / np.where(s > 0, s, 1.0), 0.0)

    @staticmethod
    def _box_to_template(window: SearchWindow, boxes: np.ndarray) -> np.ndarray:
        """``(N, 4)`` 0-based image boxes (x, y, w, h) -> template corners (x0, y0, x1, y1)."""
        tl = window.to_template(boxes[:, :2])
        br = window.to_template(boxes[:, :2] + boxes[:, 2:] - 1)
        return np.concatenate([tl, br], 1)

    def read(self, prob: np.ndarray, window: SearchWindow, boxes: np.ndarray) -> np.ndarray:
        """Mean target probability inside each (shrunk) ``(N, 4)`` image box, in [0, 1]."""
        integral = cv2.integral(prob.astype(np.float64))  # (H+1, W+1)
        h, w = prob.shape
        corners = _inner_box(self._box_to_template(window, boxes), self.inner)
        x0 = np.clip(np.round(corners[:, 0]).astype(int), 0, w)
        y0 = np.clip(np.round(corners[:, 1]).astype(int), 0, h)
        x1 = np.clip(np.round(corners[:, 2]).astype(int) + 1, 0, w)
        y1 = np.clip(np.round(corners[:, 3]).astype(int) + 1, 0, h)
        area = (x1 - x0) * (y1 - y0)
        total = integral[y1, x1] - integral[y0, x1] - integral[y1, x0] + integral[y0, x0]
        return np.where(area > 0, total / np.maximum(area, 1), 0.0)


def is_gray(frame: np.ndarray) -> bool:
    """Whether a frame holds a gray image (2-D, or three equal channels as OTB's gray JPEGs read)."""
    if frame.ndim == 2:
        return True
    sample = frame[:: max(1, frame.shape[0] // 32), :: max(1, frame.shape[1] // 32)]
    return bool((sample[..., 0] == sample[..., 1]).all() and (sample[..., 1] == sample[..., 2]).all())


class ColorClassifier(Classifier):
    """The ``color`` classifier of caf-plus: a :class:`ColorModel` on the same search window as the
    correlation filter (settings ``window``; the window is cut once per frame for both)."""

    sections = (ColorConfig, WindowConfig)

    def start(self, view, box):
        win = self.config.window
        state = box_to_state(box)
        self.windows = TargetWindows(box, win.padding, win.template_area, win.cell, state)
        window = self.windows.around((float(state[0]), float(state[1])), 1.0)
        self.model = ColorModel(color=not is_gray(view.image), inner=self.config.color.inner)
        self.model.learn(view.cut(window), window, box)

    def score(self, view, states):
        assert view.prediction is not None
        window = self.windows.at(view.prediction)
        probability = self.model.probability(view.cut(window))
        return torch.from_numpy(self.model.read(probability, window, states_to_boxes(states).numpy())).float()

    def learn(self, view, estimate, step):
        # window.learn_from_look: the window scored in (around the prediction), the estimate's box in it
        window = self.windows.at(view.prediction if self.config.window.learn_from_look else estimate)
        self.model.learn(view.cut(window), window, state_to_box(estimate), self.config.color.learning_rate)
        return False
