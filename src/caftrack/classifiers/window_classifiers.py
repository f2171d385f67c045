"""caf-plus's classifiers that look at a search window rather than at particle patches.

The correlation filter (:mod:`caftrack.correlation_filter`) and the colour model
(:mod:`caftrack.color_model`) each score every particle from one computation per frame over a
search window around the predicted target (:mod:`caftrack.search_window`), and the DSST scale
filter (:mod:`caftrack.scale_filter`) gives the estimate its scale. :class:`WindowClassifiers`
holds the three for one target:

* :meth:`~WindowClassifiers.detect`: cut the window, compute the filter's response and peak
  and the colour probability map (a :class:`Detection`);
* :meth:`~WindowClassifiers.confidences`: one confidence row per classifier for the particles;
* ``scale`` (a :class:`~caftrack.scale_filter.ScaleFilter` or ``None``): the scale change at the estimated centre;
* :meth:`~WindowClassifiers.learn`: blend the estimate's window into the three models.

The window is the target plus ``padding`` x its mean side each way, resampled to about
``template_area`` pixels (multiples of the fHOG cell) and scaled with the target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from ..foundation.boxes import Box
from ..tracking.config import CAFConfig
from ..tracking.warping import SCALE, state_to_box, states_to_boxes
from .color_model import ColorModel
from .correlation_filter import CorrelationFilter
from .scale_filter import ScaleFilter
from .search_window import SearchWindow, window_around


@dataclass
class Detection:
    """One frame's window and what the window classifiers computed on it."""

    window: SearchWindow
    response: np.ndarray | None = None  # the filter's response, zero displacement at the centre
    peak: np.ndarray | None = None  # image (x, y) of the response's maximum
    peak_value: float = 0.0
    probability: np.ndarray | None = None  # per-pixel target probability (colour model)


def is_gray(frame: np.ndarray) -> bool:
    """Whether a frame holds a gray image (2-D, or three equal channels as OTB's gray JPEGs read)."""
    if frame.ndim == 2:
        return True
    sample = frame[:: max(1, frame.shape[0] // 32), :: max(1, frame.shape[1] // 32)]
    return bool((sample[..., 0] == sample[..., 1]).all() and (sample[..., 1] == sample[..., 2]).all())


class WindowClassifiers:
    """The correlation filter, colour model and scale filter of one target (each optional)."""

    def __init__(self, cfg: CAFConfig, frame: np.ndarray, box: Box, state0: torch.Tensor):
        x, y, w, h = box
        avg = (w + h) / 2
        self.cfg = cfg
        self.state0 = state0
        self.window0 = (w + cfg.dcf_padding * avg, h + cfg.dcf_padding * avg)
        k = math.sqrt(cfg.dcf_template_area / (self.window0[0] * self.window0[1]))
        c = cfg.dcf_cell
        self.template = (max(4, int(round(self.window0[0] * k / c))) * c,
                         max(4, int(round(self.window0[1] * k / c))) * c)
        center = (float(state0[0]), float(state0[1]))  # the box centre (warping.box_to_state)
        window = self.window(center, 1.0)
        patch = window.cut(frame)
        self.dcf: CorrelationFilter | None = None
        self.color: ColorModel | None = None
        self.scale: ScaleFilter | None = None
        if "dcf" in cfg.classifiers:
            kx, ky = window.scale
            self.dcf = CorrelationFilter(self.template, (w * kx / c, h * ky / c), c, cfg.dcf_sigma_factor,
                                         cfg.dcf_lambda)
            self.dcf.learn(patch)
        if "color" in cfg.classifiers:
            self.color = ColorModel(color=not is_gray(frame), inner=cfg.color_inner)
            self.color.learn(patch, window, box)
        if cfg.scale_filter:
            self.scale = ScaleFilter((w, h), cfg.scale_count, cfg.scale_step)
            self.scale.learn(frame, center, (w, h))

    def window(self, center, scale: float) -> SearchWindow:
        """The search window around ``center`` for the target at ``scale`` x its first size."""
        return window_around(center, (self.window0[0] * scale, self.window0[1] * scale), self.template)

    def _scale_of(self, state: torch.Tensor) -> float:
        return float(state[SCALE]) / float(self.state0[SCALE])

    def detect(self, frame: np.ndarray, state: torch.Tensor, drift: torch.Tensor) -> Detection:
        """The window around ``state``'s centre + ``drift``; the filter's response and the colour map."""
        pred = (float(state[0] + drift[0]), float(state[1] + drift[1]))
        window = self.window(pred, self._scale_of(state))
        patch = window.cut(frame)
        det = Detection(window)
        if self.dcf is not None:
            det.response = self.dcf.response(patch)
            det.peak, det.peak_value = self.dcf.peak(det.response, window)
            self.dcf.first_peak(det.peak_value)
        if self.color is not None:
            det.probability = self.color.probability(patch)
        return det

    def confidences(self, det: Detection, states: torch.Tensor) -> dict[str, torch.Tensor]:
        """``{"dcf": (N,), "color": (N,)}`` float32 confidences in [0, 1] of the particles ``states``."""
        out: dict[str, torch.Tensor] = {}
        if self.dcf is not None and det.response is not None:
            c = self.dcf.read(det.response, det.window, states[:, :2].numpy())
            out["dcf"] = torch.from_numpy(c).float()
        if self.color is not None and det.probability is not None:
            boxes = states_to_boxes(states, self.cfg.patch_size).numpy()
            out["color"] = torch.from_numpy(self.color.read(det.probability, det.window, boxes)).float()
        return out

    def learn(self, frame: np.ndarray, state: torch.Tensor, det: Detection) -> None:
        """Blend the window of the estimate ``state`` into the filter, the histograms and the scale model."""
        cfg = self.cfg
        center = (float(state[0]), float(state[1]))
        window = self.window(center, self._scale_of(state))
        box = state_to_box(state, cfg.patch_size)
        patch = window.cut(frame)
        if self.dcf is not None:
            self.dcf.learn(patch, cfg.dcf_learning_rate)
            self.dcf.follow_peak(det.peak_value)
        if self.color is not None:
            self.color.learn(patch, window, box, cfg.color_learning_rate)
        if self.scale is not None:
            self.scale.learn(frame, center, box[2:], cfg.scale_learning_rate)
