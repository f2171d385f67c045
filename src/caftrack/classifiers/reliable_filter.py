"""The learning of CSR-DCF, channel and spatial reliability (``dcf.solver = "csr"``).

Lukezic, Vojir, Cehovin Zajc, Matas, Kristan, "Discriminative Correlation Filter with Channel and
Spatial Reliability" (CVPR 2017; IJCV 2018), the method of OpenCV's CSRT tracker, as a solver of
caf-plus's correlation filter (:class:`caftrack.classifiers.correlation_filter.ReliableCorrelationFilter`);
the features, the window and the read-out stay that module's.

* **Spatial reliability.** Each channel's filter ``h_c`` is the ridge regression of the label ``g``
  on the channel's windowed features ``f_c``, constrained to ``h_c = m * h_c`` for a binary mask ``m``
  over the feature cells (:func:`reliability_mask`): the target's box, or within it only the cells
  whose colours the target's histograms call target (the paper's segmentation, here a threshold at
  half the box's highest probability instead of its Markov random field). The constrained problem is
  solved by ADMM (the paper's Eq. 7-9): with ``S_fg = F conj(G)``, ``S_ff = F conj(F)``,

      H_c^(i+1) = (S_fg + mu H_m^(i) - L^(i)) / (S_ff + mu)
      h_m^(i+1) = m * IFFT(mu H_c^(i+1) + L^(i)) / (lambda + mu)
      L^(i+1)   = L^(i) + mu (H_c^(i+1) - H_m^(i+1)),   mu <- min(beta mu, mu_max)

  from ``H_m^(0)`` = the unconstrained solution masked, ``L^(0) = 0``; the filter is ``H_m``. The
  values are the paper's and CSRT's (4 iterations, mu 5, beta 3, mu_max 20, lambda = mu / 100).
* **Channel reliability.** The channels' responses are summed with weights ``w_c``, each channel's
  learning reliability (the maximum of its filter's response on its own training sample),
  normalised to sum 1, learned at the filter's rate. The paper also multiplies a detection
  reliability (one minus the ratio of the response's second to first peak); CSRT leaves it out,
  and so does this (docs/deviations.md).
* **The model** ``H_m`` and the weights are running averages (``rate``) of each frame's, as CSRT's.

Correlation convention: a response is ``IFFT(sum_c w_c Z_c conj(H_c))``, so that ``h_c`` is laid out
as the window (the target at its centre) and the mask applies to it directly.
"""

from __future__ import annotations

import cv2
import numpy as np

from .color_model import ColorModel
from .search_window import SearchWindow

#: the paper's and CSRT's ADMM values
ADMM_MU, ADMM_BETA, ADMM_MU_MAX = 5.0, 3.0, 20.0


def csr_filter(xf: np.ndarray, yf: np.ndarray, mask: np.ndarray, iterations: int = 4,
               mu: float = ADMM_MU, beta: float = ADMM_BETA, mu_max: float = ADMM_MU_MAX) -> np.ndarray:
    """Each channel's spatially constrained filter (module docstring): ``xf`` the ``(Hc, Wc//2+1, C)``
    real-FFT spectra of the windowed features, ``yf`` the label's ``(Hc, Wc//2+1)``, ``mask`` the
    ``(Hc, Wc)`` 0/1 mask; returns the ``(Hc, Wc//2+1, C)`` spectra ``H_m``."""
    shape = mask.shape
    lam = mu / 100.0
    m = mask[..., None]
    s_fg = xf * np.conj(yf)[..., None]
    s_ff = (xf * np.conj(xf)).real

    def masked(spectrum: np.ndarray, scale: float = 1.0) -> np.ndarray:
        return np.fft.rfft2(np.fft.irfft2(spectrum, s=shape, axes=(0, 1)) * (m * scale), axes=(0, 1))

    h_m = masked(s_fg / (s_ff + lam))
    lagrange = np.zeros_like(h_m)
    for _ in range(iterations):
        h_c = (s_fg + mu * h_m - lagrange) / (s_ff + mu)
        h_m = masked(mu * h_c + lagrange, 1.0 / (lam + mu))
        lagrange = lagrange + mu * (h_c - h_m)
        mu = min(mu_max, beta * mu)
    return h_m


def channel_reliability(xf: np.ndarray, hf: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Each channel's learning reliability: the maximum of its response to its own training sample,
    normalised to sum 1 over the channels (all equal when none is positive)."""
    responses = np.fft.irfft2(xf * np.conj(hf), s=shape, axes=(0, 1))
    peaks = responses.reshape(-1, responses.shape[-1]).max(0).clip(min=0.0)
    total = peaks.sum()
    return peaks / total if total > 0 else np.full(peaks.shape, 1.0 / peaks.size)


def box_mask(shape: tuple[int, int], cell: int, center: tuple[float, float],
             size: tuple[float, float]) -> np.ndarray:
    """``(Hc, Wc)`` 0/1: the cells whose centres lie in the box of ``size`` (w, h) template pixels
    about ``center`` (x, y) in template pixels."""
    hc, wc = shape
    cx = np.arange(wc) * cell + (cell - 1) / 2
    cy = np.arange(hc) * cell + (cell - 1) / 2
    inside_x = np.abs(cx - center[0]) <= max(size[0], cell) / 2
    inside_y = np.abs(cy - center[1]) <= max(size[1], cell) / 2
    return (inside_y[:, None] & inside_x[None, :]).astype(np.float64)


def reliability_mask(box: np.ndarray, probability: np.ndarray | None, cell: int,
                     min_share: float = 0.25) -> np.ndarray:
    """The spatial reliability map of a training sample: the target's ``box`` mask (:func:`box_mask`),
    and with a per-pixel target ``probability`` (``(T_h, T_w)``, the colour histograms') only the
    box's cells whose mean probability is at least half the box's highest; the box itself when that
    leaves fewer than ``min_share`` of its cells (CSRT falls back to its default mask below 5% of
    the target's area; a quarter here, docs/deviations.md)."""
    if probability is None:
        return box
    hc, wc = box.shape
    cells = probability[: hc * cell, : wc * cell].reshape(hc, cell, wc, cell).mean(axis=(1, 3))
    inside = cells[box > 0]
    if inside.size == 0 or inside.max() <= 0:
        return box
    reliable = box * (cells >= 0.5 * inside.max())
    return reliable if reliable.sum() >= min_share * box.sum() else box


class SpatialReliability:
    """The spatial reliability map of each training sample of one target (``dcf.csr_mask``):
    ``"segment"`` (:func:`reliability_mask` of the target's box and its own colour histograms, a
    :class:`~caftrack.classifiers.color_model.ColorModel` of the whole box learned at ``rate``),
    ``"box"`` (the box) or ``"all"`` (no constraint: :meth:`mask` gives None)."""

    def __init__(self, mode: str, color: bool, rate: float):
        self.mode = mode
        self.rate = rate
        self.colors = ColorModel(color=color, inner=0.0) if mode == "segment" else None

    def start(self, patch: np.ndarray, window: SearchWindow, box) -> None:
        """The first frame's histograms: the target's 0-based image ``box`` in ``window``'s ``patch``."""
        if self.colors is not None:
            self.colors.learn(patch, window, box)

    def learn(self, patch: np.ndarray, window: SearchWindow, box) -> None:
        """Blend in a frame's histograms at ``rate``."""
        if self.colors is not None:
            self.colors.learn(patch, window, box, self.rate)

    def mask(self, patch: np.ndarray, window: SearchWindow, box, shift: tuple[float, float],
             shape: tuple[int, int], cell: int) -> np.ndarray | None:
        """The ``shape`` (cells) map of the sample whose target, the image ``box`` in ``window``, sits
        ``shift`` template pixels off the centre of ``patch``: centred (the sample is learned with
        that shift undone), the box at its size in the window."""
        if self.mode == "all":
            return None
        th, tw = patch.shape[:2]
        kx, ky = window.scale
        cells = box_mask(shape, cell, ((tw - 1) / 2, (th - 1) / 2), (box[2] * kx, box[3] * ky))
        if self.colors is None:
            return cells
        back = np.array([[1, 0, -shift[0]], [0, 1, -shift[1]]], np.float32)  # the target to the centre
        probability = cv2.warpAffine(self.colors.probability(patch).astype(np.float32), back, (tw, th),
                                     flags=cv2.INTER_NEAREST, borderValue=0.0)
        return reliability_mask(cells, probability, cell)
