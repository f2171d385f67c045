"""The search window: a fixed-size resampled view of the frame around the target.

The correlation filter and the colour model of ``caf-plus`` (docs/caf-plus.md) work on one
window per frame, ``template`` pixels wide and high, that shows ``size`` image pixels
around ``center``. :class:`SearchWindow` is the affine map between the two
(``u = k_x (x - c_x) + (T_w - 1) / 2``, likewise for ``y``) and cuts the window out of a frame
(``cv2.getRectSubPix``, which repeats the border outside the frame, then an area-averaging
``cv2.resize`` when it shrinks, so that large targets are not aliased).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..foundation.errors import ConfigError
from ..foundation.settings import Section, setting


@dataclass(frozen=True)
class WindowConfig(Section):
    """The search window of the correlation filter and the colour model (:mod:`caftrack.classifiers.search_window`)."""

    KEY = "window"
    padding: float = setting(1.5, 0.0, 10.0, lo_open=True)  # window = target + padding x mean side, each way (KCF)
    cell: int = setting(4, 1, 16)  # fHOG cell, pixels of the template
    #: template pixels (the window is resampled to this area); DSST / Staple's fixed area
    template_area: int = setting(96 * 96, 16, 512 * 512)
    #: caf-plus (on since 0.6, lever 11): the correlation filter and the colour model learn from the window they
    #: looked in (around the prediction) instead of cutting a second one around the estimate:
    #: the filter's training sample is the look's windowed feature spectrum shifted by the
    #: estimate's displacement (ECO's sample, Danelljan et al. CVPR 2017), the histograms take the
    #: estimate's box inside the look's window. Speed: one window cut and one fHOG + FFT less per frame.
    learn_from_look: bool = setting(False)

    def check(self) -> None:
        if self.template_area < 16 * self.cell**2:
            raise ConfigError(f"window.template_area must hold at least 4x4 cells of {self.cell} px "
                              f"({16 * self.cell ** 2}), got {self.template_area}")



def window_around(center, size, template) -> "SearchWindow":
    """A :class:`SearchWindow` whose image size is rounded to whole pixels (what is cut)."""
    w = max(2, int(round(size[0])))
    h = max(2, int(round(size[1])))
    return SearchWindow((float(center[0]), float(center[1])), (float(w), float(h)),
                        (int(template[0]), int(template[1])))


@dataclass(frozen=True)
class SearchWindow:
    """``size`` = (width, height) in image pixels around ``center`` = (x, y); ``template`` =
    (width, height) of the resampled window in pixels."""

    center: tuple[float, float]
    size: tuple[float, float]
    template: tuple[int, int]

    @property
    def scale(self) -> tuple[float, float]:
        """Template pixels per image pixel, (k_x, k_y)."""
        return self.template[0] / self.size[0], self.template[1] / self.size[1]

    def to_template(self, xy: np.ndarray) -> np.ndarray:
        """``(N, 2)`` image points -> template points."""
        kx, ky = self.scale
        out = np.empty_like(np.asarray(xy, dtype=np.float64))
        out[:, 0] = kx * (xy[:, 0] - self.center[0]) + (self.template[0] - 1) / 2
        out[:, 1] = ky * (xy[:, 1] - self.center[1]) + (self.template[1] - 1) / 2
        return out

    def to_image(self, uv: np.ndarray) -> np.ndarray:
        """``(N, 2)`` template points -> image points."""
        kx, ky = self.scale
        uv = np.asarray(uv, dtype=np.float64)
        out = np.empty_like(uv)
        out[:, 0] = (uv[:, 0] - (self.template[0] - 1) / 2) / kx + self.center[0]
        out[:, 1] = (uv[:, 1] - (self.template[1] - 1) / 2) / ky + self.center[1]
        return out

    def cut(self, frame: np.ndarray) -> np.ndarray:
        """The window's ``(T_h, T_w[, 3])`` pixels from ``frame`` (same dtype)."""
        return cut_patch(frame, self.center, self.size, self.template)


class TargetWindows:
    """The search windows of one target: the first box plus ``padding`` x its mean side each way,
    resampled to about ``template_area`` pixels (sides multiples of ``cell``, at least 4 cells),
    and scaled with the target. The correlation filter and the colour model build the same one
    from the same settings, so their windows are equal and cut once per frame
    (:meth:`caftrack.classifiers.base.FrameView.cut`)."""

    def __init__(self, box, padding: float, template_area: int, cell: int, state0):
        x, y, w, h = box
        avg = (w + h) / 2
        self.size0 = (w + padding * avg, h + padding * avg)
        k = math.sqrt(template_area / (self.size0[0] * self.size0[1]))
        self.template = (max(4, int(round(self.size0[0] * k / cell))) * cell,
                         max(4, int(round(self.size0[1] * k / cell))) * cell)
        self.scale0 = float(state0[2])  # the first state's scale (patches.warping.SCALE)

    def around(self, center, scale: float) -> "SearchWindow":
        """The window around ``center`` for the target at ``scale`` x its first size."""
        return window_around(center, (self.size0[0] * scale, self.size0[1] * scale), self.template)

    def at(self, state) -> "SearchWindow":
        """The window around a state's centre at the state's scale."""
        return self.around((float(state[0]), float(state[1])), float(state[2]) / self.scale0)


def cut_patch(frame: np.ndarray, center: tuple[float, float], size: tuple[float, float],
              out_size: tuple[int, int]) -> np.ndarray:
    """``size`` image pixels around ``center`` resampled to ``out_size`` = (w, h).

    Bilinear when the patch is enlarged, area averaging when it shrinks; pixels outside the
    frame repeat the border.
    """
    w = max(2, int(round(size[0])))
    h = max(2, int(round(size[1])))
    patch = cv2.getRectSubPix(frame, (w, h), (float(center[0]), float(center[1])))
    if (w, h) == tuple(out_size):
        return patch
    interp = cv2.INTER_AREA if w > out_size[0] and h > out_size[1] else cv2.INTER_LINEAR
    return cv2.resize(patch, tuple(int(v) for v in out_size), interpolation=interp)
