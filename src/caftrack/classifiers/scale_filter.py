"""The DSST scale filter (Danelljan et al., BMVC 2014 / TPAMI 2017): ``caf-plus``'s scale estimate.

Around the target centre, ``n`` patches of the target size times ``step ** k``
(``k = -(n-1)/2 .. (n-1)/2``) are resampled to one small model size (at most ``max_area``
pixels), described by fHOG and stacked as the columns of a ``(D, n)`` matrix, weighted by a Hann
window over the scales. A one-dimensional correlation filter over the scale axis (the same
ridge regression as :mod:`caftrack.classifiers.correlation_filter`, per feature row) is trained with a
Gaussian of std ``sigma_factor * sqrt(n)`` over the scales as desired output; the scale whose
response is largest is the target's scale change since the last frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..foundation.errors import ConfigError
from ..foundation.settings import Section, setting
from ..networks.hog import fhog_batch
from ..patches.warping import ASPECT, PATCH_SIZE, SCALE, box_to_state, state_to_box
from .base import Refiner
from .running_average import blend
from .search_window import cut_patch

#: the largest scale factor the DSST scale filter may search (DSST's 33 scales of 1.02 reach 1.37x)
MAX_SCALE_REACH = 4.0


@dataclass(frozen=True)
class ScaleConfig(Section):
    """caf-plus's DSST scale filter (:mod:`caftrack.classifiers.scale_filter`)."""

    KEY = "scale"
    enabled: bool = setting(False)  # the box's scale from the scale filter at the estimated centre
    count: int = setting(17, 3, 101)  # scales searched (DSST: 33 of 1.02; 17 of 1.03 cover the same +-27%)
    step: float = setting(1.03, 1.0, 1.5, lo_open=True)
    learning_rate: float = setting(0.025, 0.0, 1.0)  # DSST

    def check(self) -> None:
        # the largest scale searched is step^((count - 1) / 2) times the target: each value may be
        # in range and the two together ask for patches thousands of times the frame (count 41 of
        # step 1.5: 1.5^20 = 3325, a 22 GB allocation)
        reach = self.step ** ((self.count - 1) / 2)
        if reach > MAX_SCALE_REACH:
            raise ConfigError(f"scale.count={self.count} of scale.step={self.step:g} searches up to {reach:.3g}x the "
                              f"target's size: at most {MAX_SCALE_REACH:g}x (fewer scales or a smaller step)")


class ScaleFilter:
    def __init__(self, target_size: tuple[float, float], num_scales: int = 17, step: float = 1.03,
                 sigma_factor: float = 0.25, lam: float = 1e-2, max_area: float = 512.0, cell: int = 4):
        self.n = int(num_scales)
        self.cell = cell
        self.lam = lam
        k = np.arange(self.n) - (self.n - 1) / 2
        self.factors = step ** (-k)  # largest first, as DSST (only the order of the columns)
        sigma = sigma_factor * np.sqrt(self.n)
        self.yf = np.fft.fft(np.exp(-0.5 * k**2 / sigma**2))
        self.hann = np.hanning(self.n + 2)[1:-1]
        w, h = float(target_size[0]), float(target_size[1])
        f = min(1.0, np.sqrt(max_area / (w * h)))
        self.model = (max(2 * cell, int(round(w * f / cell)) * cell), max(2 * cell, int(round(h * f / cell)) * cell))
        self.a: np.ndarray | None = None
        self.b: np.ndarray | None = None

    def _spectrum(self, frame: np.ndarray, center, size) -> np.ndarray:
        patches = np.stack([cut_patch(frame, center, (size[0] * s, size[1] * s), self.model) for s in self.factors])
        feats = fhog_batch(patches, self.cell).reshape(self.n, -1)  # (n, D)
        return np.fft.fft(feats * self.hann[:, None], axis=0)  # over scales

    def learn(self, frame: np.ndarray, center, size, rate: float = 1.0) -> None:
        xf = self._spectrum(frame, center, size)
        a = self.yf[:, None] * np.conj(xf)
        b = (xf * np.conj(xf)).real.sum(1)
        self.a = blend(self.a, a, rate)
        self.b = blend(self.b, b, rate)

    def estimate(self, frame: np.ndarray, center, size) -> float:
        """Scale factor (about 1) that best explains the target of ``size`` at ``center``."""
        if self.a is None or self.b is None:
            raise RuntimeError("learn() before estimate()")
        zf = self._spectrum(frame, center, size)
        r = np.fft.ifft((self.a * zf).sum(1) / (self.b + self.lam)).real
        return float(self.factors[int(np.argmax(r))])


class ScaleEstimator(Refiner):
    """caf-plus's scale (settings ``scale``): after the fusion, the DSST filter at the estimated
    centre gives the box its scale (relative to the last estimate's), and every particle takes it."""

    sections = (ScaleConfig,)

    def __init__(self, settings: ScaleConfig):
        self.settings = settings

    @classmethod
    def build(cls, settings) -> "ScaleEstimator | None":
        """The refiner for a target, or None with ``scale.enabled`` off."""
        return cls(settings.scale) if settings.scale.enabled else None

    def start(self, view, box):
        s = self.settings
        state = box_to_state(box)
        self.filter = ScaleFilter((box[2], box[3]), s.count, s.step)
        self.filter.learn(view.image, (float(state[0]), float(state[1])), (box[2], box[3]))

    def refine(self, view, previous, estimate, particles):
        size = state_to_box(previous)[2:]
        factor = self.filter.estimate(view.image, (float(estimate[0]), float(estimate[1])), size)
        estimate[SCALE] = clamp_scale(float(previous[SCALE]) * factor, view.shape, float(estimate[ASPECT]))
        particles[:, SCALE] = estimate[SCALE]

    def learn(self, view, estimate):
        box = state_to_box(estimate)
        self.filter.learn(view.image, (float(estimate[0]), float(estimate[1])), box[2:], self.settings.learning_rate)


def clamp_scale(scale: float, frame_shape: tuple[int, int], aspect: float, patch: int = PATCH_SIZE) -> float:
    """A state scale whose box is between 4 pixels and the frame's size on each side."""
    w_min = max(4.0, 4.0 / aspect)
    w_max = min(frame_shape[1], frame_shape[0] / aspect)
    return min(max(scale * patch, w_min), max(w_max, w_min)) / patch
