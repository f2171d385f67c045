"""Gray and gradient-magnitude features of 32x32 patches (paper Section III.A).

The paper pre-processes every training image in two ways: (1) gray-scale, vectorised and
normalised; (2) the gradient magnitude of the gray image, vectorised and normalised. The same
function, :func:`patch_features`, serves offline training (:mod:`caftrack.training`) and online
tracking (:mod:`caftrack.tracking.tracker`), so a patch is pre-processed identically in both.

Gaps the paper leaves, filled here (docs/deviations.md):

* gray conversion uses ITU-R BT.601 weights (OpenCV's ``COLOR_BGR2GRAY``), like MATLAB's
  ``rgb2gray``;
* the gradient is MATLAB's ``gradient``: central differences inside, one-sided differences at
  the border, computed on the 32x32 gray patch;
* "normalising" is a per-vector min-max rescale to [0, 1] (the range of the auto-encoders'
  sigmoid outputs); a constant vector maps to all zeros.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch

from .channels import Channel


def to_gray(frame: np.ndarray) -> np.ndarray:
    """uint8 gray ``(H, W)`` or BGR ``(H, W, 3)`` frame -> float32 gray ``(H, W)`` in [0, 255]."""
    if frame.ndim == 2:
        return frame.astype(np.float32, copy=False)
    if frame.ndim == 3 and frame.shape[2] == 3:
        return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY).astype(np.float32)
    if frame.ndim == 3 and frame.shape[2] == 1:
        return frame[..., 0].astype(np.float32)
    raise ValueError(f"expected a gray (H,W) or BGR (H,W,3) frame, got shape {frame.shape}")


def gradient_magnitude(gray: torch.Tensor) -> torch.Tensor:
    """Gradient magnitude ``sqrt(gx^2 + gy^2)`` of ``(..., H, W)`` images (MATLAB ``gradient``).

    Central differences ``(f[i+1] - f[i-1]) / 2`` inside, ``f[1] - f[0]`` and
    ``f[-1] - f[-2]`` at the borders.
    """
    gx = torch.empty_like(gray)
    gy = torch.empty_like(gray)
    torch.sub(gray[..., :, 2:], gray[..., :, :-2], out=gx[..., :, 1:-1]).mul_(0.5)
    torch.sub(gray[..., :, 1], gray[..., :, 0], out=gx[..., :, 0])
    torch.sub(gray[..., :, -1], gray[..., :, -2], out=gx[..., :, -1])
    torch.sub(gray[..., 2:, :], gray[..., :-2, :], out=gy[..., 1:-1, :]).mul_(0.5)
    torch.sub(gray[..., 1, :], gray[..., 0, :], out=gy[..., 0, :])
    torch.sub(gray[..., -1, :], gray[..., -2, :], out=gy[..., -1, :])
    return gx.mul_(gx).addcmul_(gy, gy).sqrt_()


def normalize(vectors: torch.Tensor) -> torch.Tensor:
    """Min-max rescale each row of ``(N, D)`` to [0, 1]; constant rows become 0."""
    # amin and amax separately: the same values as torch.aminmax, which is several times slower
    # on CPU for rows of this size (benchmarks/speed.py)
    lo = vectors.amin(dim=1, keepdim=True)
    hi = vectors.amax(dim=1, keepdim=True)
    span = hi - lo
    scale = torch.where(span > 0, 1.0 / span.clamp_min(1e-12), torch.zeros_like(span))
    return (vectors - lo).mul_(scale)


def channel_features(gray_patches: torch.Tensor, channel: str) -> torch.Tensor:
    """``(N, 32, 32)`` gray patches -> ``(N, 1024)`` rows of one channel.

    ``gray`` is III.A pre-processing (1), ``gradient`` is (2).
    """
    if gray_patches.dim() != 3:
        raise ValueError(f"expected (N, H, W) patches, got shape {tuple(gray_patches.shape)}")
    g = gray_patches.to(torch.float32)
    if channel == Channel.GRAY:
        return normalize(g.reshape(g.shape[0], -1))
    if channel == Channel.GRADIENT:
        return normalize(gradient_magnitude(g).reshape(g.shape[0], -1))
    raise ValueError(f"unknown channel {channel!r}")


def patch_features(gray_patches: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(N, 32, 32)`` gray patches (any scale) -> ``(gray, gradient)`` feature rows, each ``(N, 1024)``.

    Paper III.A pre-processing (1) and (2); rows are in row-major pixel order.
    """
    return channel_features(gray_patches, Channel.GRAY), channel_features(gray_patches, Channel.GRADIENT)
