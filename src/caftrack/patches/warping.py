"""Affine states and batched patch warping (paper III.C; IVT/DLT parameterisation).

A particle's state is IVT's six "geometric" affine parameters
``(cx, cy, scale, rotation, aspect, skew)``: the target centre in pixels, the width over the
32-pixel patch width, the rotation angle (rad), the height/width ratio, and the skew angle (rad).
:func:`affine_matrices` is IVT's ``affparam2mat``; :func:`warp_patches` samples every particle's
32x32 patch in ONE ``grid_sample`` call (no Python loop over particles).

Patch pixel ``(j, i)`` (column, row) sits at ``u = j - 15.5``, ``v = i - 15.5`` in patch
coordinates (symmetric about the centre; IVT's ``[1:w] - w/2`` is off by half a pixel) and maps
to image pixel ``(cx + a u + b v, cy + c u + d v)``. Pixels outside the frame repeat the border
(gap: IVT's interp2 would give NaN there).
"""

from __future__ import annotations

import functools

import torch
import torch.nn.functional as F

from ..foundation.boxes import Box, center

#: column of each parameter in a state row
CX, CY, SCALE, ROTATION, ASPECT, SKEW = range(6)
#: side of the patches the auto-encoders take (III.A: 32x32 = 1024 inputs); a state's scale is
#: the box width over this
PATCH_SIZE = 32


def box_to_state(box: Box, patch: int = PATCH_SIZE) -> torch.Tensor:
    """0-based ``(x, y, w, h)`` box -> state ``(cx, cy, w/patch, 0, h/w, 0)`` (float64)."""
    _, _, w, h = (float(v) for v in box)
    cx, cy = center(box)  # OTB's centre rule, boxes.centers
    return torch.tensor([cx, cy, w / patch, 0.0, h / w, 0.0], dtype=torch.float64)


def state_to_box(state: torch.Tensor, patch: int = PATCH_SIZE) -> Box:
    """State -> axis-aligned 0-based box (rotation and skew dropped, as DLT reports boxes)."""
    cx, cy, s, _, r, _ = (float(v) for v in state)
    w = s * patch
    h = w * r
    return (cx - (w - 1) / 2, cy - (h - 1) / 2, w, h)


def states_to_boxes(states: torch.Tensor, patch: int = PATCH_SIZE) -> torch.Tensor:
    """``(N, 6)`` states -> ``(N, 4)`` axis-aligned 0-based boxes, as :func:`state_to_box` (float64)."""
    s = states.to(torch.float64)
    w = s[:, SCALE] * patch
    h = w * s[:, ASPECT]
    return torch.stack([s[:, CX] - (w - 1) / 2, s[:, CY] - (h - 1) / 2, w, h], 1)


def affine_matrices(states: torch.Tensor) -> torch.Tensor:
    """``(N, 6)`` geometric states -> ``(N, 2, 3)`` matrices ``[[a, b, cx], [c, d, cy]]`` (IVT affparam2mat)."""
    px, py, s, th, r, phi = states.unbind(-1)
    cth, sth, cph, sph = torch.cos(th), torch.sin(th), torch.cos(phi), torch.sin(phi)
    ccc, ccs, css = cth * cph * cph, cth * cph * sph, cth * sph * sph
    scc, scs, sss = sth * cph * cph, sth * cph * sph, sth * sph * sph
    a = s * (ccc + scs + r * (css - scs))
    b = s * (r * (ccs - scc) - ccs - sss)
    c = s * (scc - ccs + r * (ccs + sss))
    d = s * (r * (ccc + scs) - scs + css)
    return torch.stack([torch.stack([a, b, px], -1), torch.stack([c, d, py], -1)], -2)


@functools.lru_cache(maxsize=8)
def _patch_coords(patch: int) -> torch.Tensor:
    """The ``patch`` coordinates ``j - (patch - 1) / 2`` of a patch row (or column), float32, cached."""
    return (torch.arange(patch, dtype=torch.float64) - (patch - 1) / 2).to(torch.float32)


def _sampling_grid(mats: torch.Tensor, patch: int) -> torch.Tensor:
    """``(N, patch, patch, 2)`` image coordinates ``(a u + b v) + t`` of every patch pixel for
    ``(N, 2, 3)`` float32 matrices ``[[a, b, t], ...]``.

    Separable: ``a u`` is computed once per column and ``b v`` once per row, and one broadcast
    add forms the grid, with the same roundings as the product ``(u, v, 1) @ mats^T`` term by term
    (speed only: a batched matrix product of N (P*P x 3) @ (3 x 2) took 3.4 ms for 400 particles
    on the project's AMD EPYC VM, this 0.5 ms; docs/caf-plus.md "Speed").
    """
    c = _patch_coords(patch)
    planes = []
    for k in range(2):  # x, then y
        au = mats[:, k, 0, None, None] * c[None, None, :]  # (N, 1, P): varies along a row
        bv = mats[:, k, 1, None, None] * c[None, :, None]  # (N, P, 1): varies down a column
        planes.append((au + bv).add_(mats[:, k, 2, None, None]))
    return torch.stack(planes, -1)


def _axis_aligned_grid(states: torch.Tensor, nx: float, ny: float, patch: int) -> torch.Tensor:
    """:func:`_sampling_grid` of float64 ``states`` with no rotation and no skew (every caf-plus
    particle), already in ``grid_sample``'s [-1, 1] units (``nx``, ``ny``: 2 / (side - 1)).

    There :func:`affine_matrices` is ``a = s``, ``b = c = 0``, ``d = s r`` exactly (cos 0 = 1 and
    sin 0 = 0 leave every other term an exact 0), so a patch row's x and a patch column's y are
    one product and one sum each, written straight into the grid: the same numbers to the bit as
    the general path (test), without the trigonometry and the (N, P, P) planes of zeros (speed only).
    """
    c = _patch_coords(patch)
    x_scale = (states[:, SCALE] * nx).to(torch.float32)
    y_scale = ((states[:, SCALE] * states[:, ASPECT]) * ny).to(torch.float32)
    x_shift = (states[:, CX] * nx - 1.0).to(torch.float32)
    y_shift = (states[:, CY] * ny - 1.0).to(torch.float32)
    grid = torch.empty(states.shape[0], patch, patch, 2, dtype=torch.float32)
    grid[..., 0] = (x_scale[:, None] * c[None]).add_(x_shift[:, None])[:, None, :]  # varies along a row
    grid[..., 1] = (y_scale[:, None] * c[None]).add_(y_shift[:, None])[:, :, None]  # varies down a column
    return grid


def warp_patches(gray: torch.Tensor, states: torch.Tensor, patch: int = PATCH_SIZE) -> torch.Tensor:
    """Sample the ``(N, patch, patch)`` patches of ``states`` from a float ``(H, W)`` gray frame.

    Bilinear interpolation, all particles in one ``grid_sample`` call. The matrices are
    composed with the pixel -> [-1, 1] normalisation of ``grid_sample`` first, so the grid is
    one separable broadcast (:func:`_sampling_grid`; :func:`_axis_aligned_grid` when no particle
    is rotated or skewed).
    """
    h, w = gray.shape
    n = states.shape[0]
    s = states.to(torch.float64)
    nx, ny = 2.0 / max(w - 1, 1), 2.0 / max(h - 1, 1)
    if bool((s[:, ROTATION] == 0).all()) and bool((s[:, SKEW] == 0).all()):
        grid = _axis_aligned_grid(s, nx, ny, patch)
    else:
        mats = affine_matrices(s)  # (N, 2, 3) patch (u, v, 1) -> image (x, y)
        mats = mats * torch.tensor([[nx], [ny]], dtype=torch.float64)
        mats[:, :, 2] -= 1.0
        grid = _sampling_grid(mats.to(torch.float32), patch)  # (N, P, P, 2)
    frame = gray.to(torch.float32).reshape(1, 1, h, w).expand(n, 1, h, w)
    out = F.grid_sample(frame, grid, mode="bilinear", padding_mode="border",
                        align_corners=True)
    return out.reshape(n, patch, patch)
