"""Felzenszwalb HOG ("fHOG", 31 channels per cell) for the correlation-filter classifier.

The HOG of Felzenszwalb et al. (PAMI 2010, Sec. 6), as used by the KCF, DSST and Staple
correlation-filter trackers (through Piotr Dollar's toolbox ``fhog``):

1. per pixel, the gradient ``[-1, 0, 1]`` of the colour channel with the largest magnitude;
2. its signed orientation, soft-assigned to the two nearest of 18 bins over 360 degrees;
3. magnitudes summed over ``cell x cell`` pixel cells;
4. each cell normalised by the energies of the four 2x2-cell blocks that contain it
   (unsigned 9-bin energies), each normalised value truncated at 0.2;
5. 31 features per cell: 18 contrast-sensitive bins and 9 contrast-insensitive bins (each summed
   over the four normalisations, times 0.5), and 4 texture features (the sum over the 18 bins
   under each normalisation, times 0.2357).

OpenCV's ``HOGDescriptor`` gives block descriptors of detection windows and scikit-image's
``hog`` per-block vectors; neither gives this dense per-cell map, so it is written here on
NumPy and OpenCV primitives (``cv2.Sobel``, ``cv2.cartToPolar``). Differences from ``fhog``
(hard spatial binning into cells instead of bilinear; border cells normalised with replicated
energies) are documented in docs/caf-plus-0.1.md.
"""

from __future__ import annotations

import cv2
import numpy as np

NUM_CHANNELS = 31
_BINS = 18
_TRUNC = 0.2


def _gradients(images: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude and signed angle (radians, [0, 2 pi)) of the strongest colour channel.

    ``images`` is ``(B, H, W)`` or ``(B, H, W, 3)``; the gradient is ``[-1, 0, 1]`` inside and
    the one-sided difference at the border (replicated border).
    """
    pad = [(0, 0), (1, 1), (1, 1)] + ([(0, 0)] if images.ndim == 4 else [])
    p = np.pad(images, pad, mode="edge")
    dx = p[:, 1:-1, 2:] - p[:, 1:-1, :-2]
    dy = p[:, 2:, 1:-1] - p[:, :-2, 1:-1]
    if images.ndim == 4:
        best = np.argmax(dx * dx + dy * dy, axis=3)[..., None]
        dx = np.take_along_axis(dx, best, 3)[..., 0]
        dy = np.take_along_axis(dy, best, 3)[..., 0]
    b, h, w = dx.shape
    mag, ang = cv2.cartToPolar(dx.reshape(b * h, w), dy.reshape(b * h, w))
    return mag.reshape(b, h, w), ang.reshape(b, h, w)


def fhog(image: np.ndarray, cell: int = 4) -> np.ndarray:
    """``(H, W)`` or ``(H, W, 3)`` image (any real dtype, H and W multiples of ``cell``) ->
    ``(H // cell, W // cell, 31)`` float32 fHOG features."""
    img = np.asarray(image)
    return fhog_batch(img[None], cell)[0]


def fhog_batch(images: np.ndarray, cell: int = 4) -> np.ndarray:
    """``(B, H, W)`` gray or ``(B, H, W, 3)`` colour images -> ``(B, H // cell, W // cell, 31)``."""
    img = np.ascontiguousarray(images, dtype=np.float32)
    if img.ndim not in (3, 4) or (img.ndim == 4 and img.shape[3] != 3):
        raise ValueError(f"fhog_batch needs (B, H, W) or (B, H, W, 3) images, got shape {img.shape}")
    bsz, h, w = img.shape[:3]
    if h % cell or w % cell or h < 2 * cell or w < 2 * cell:
        raise ValueError(f"fhog needs sides that are multiples of the cell ({cell}) and >= 2 cells, got {w}x{h}")
    mag, ang = _gradients(img)
    pos = ang * (_BINS / (2 * np.pi))
    b0 = np.floor(pos).astype(np.int64)
    w1 = pos - b0
    b0 %= _BINS
    b1 = (b0 + 1) % _BINS
    hc, wc = h // cell, w // cell
    # cell index of every pixel, then one weighted bincount over (cell, bin) pairs
    cy = np.arange(h) // cell
    cx = np.arange(w) // cell
    cell_id = (np.arange(bsz)[:, None, None] * hc + cy[None, :, None]) * wc + cx[None, None, :]
    base = (cell_id * _BINS).ravel()
    idx = np.concatenate([base + b0.ravel(), base + b1.ravel()])
    wts = np.concatenate([(mag * (1 - w1)).ravel(), (mag * w1).ravel()])
    counts = np.bincount(idx, weights=wts, minlength=bsz * hc * wc * _BINS)
    return _normalise(counts.astype(np.float32).reshape(bsz, hc, wc, _BINS))


def _normalise(hist: np.ndarray) -> np.ndarray:
    """Step 4-5 above on ``(B, hc, wc, 18)`` histograms: block normalisation, truncation,
    18 + 9 + 4 features."""
    unsigned = hist[..., :9] + hist[..., 9:]
    energy = (unsigned * unsigned).sum(-1)
    e = np.pad(energy, [(0, 0), (1, 1), (1, 1)], mode="edge")
    # energy of the 2x2-cell block whose top-left cell is (i, j) of the padded grid
    blocks = e[:, :-1, :-1] + e[:, 1:, :-1] + e[:, :-1, 1:] + e[:, 1:, 1:]  # (B, hc+1, wc+1)
    inv = 1.0 / np.sqrt(blocks + 1e-4)
    # the four blocks that contain each cell
    norms = (inv[:, :-1, :-1], inv[:, 1:, :-1], inv[:, :-1, 1:], inv[:, 1:, 1:])
    out = np.zeros(hist.shape[:3] + (NUM_CHANNELS,), np.float32)
    for k, n in enumerate(norms):
        hs = np.minimum(hist * n[..., None], _TRUNC)
        hu = np.minimum(unsigned * n[..., None], _TRUNC)
        out[..., :18] += 0.5 * hs
        out[..., 18:27] += 0.5 * hu
        out[..., 27 + k] = 0.2357 * hs.sum(-1)
    return out
