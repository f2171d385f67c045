"""A discriminative correlation filter (DCF) on HOG + intensity: the third classifier of ``caf-plus``.

Two ways to learn it (``dcf.solver``): "dsst", below, and "csr", CSR-DCF's channel and spatial
reliability (:class:`ReliableCorrelationFilter`, :mod:`caftrack.classifiers.reliable_filter`).

The filter is the multi-channel linear ridge regression of MOSSE / DSST (Bolme et al. CVPR
2010; Danelljan et al. BMVC 2014), solved per frequency in the Fourier domain:

* features ``x_c`` (31 fHOG channels and the cell-mean intensity, :func:`window_features`) of
  the search window, multiplied by a Hann window;
* desired output ``y``: a Gaussian of std ``sigma_factor * sqrt(w h)`` (target size in cells),
  peaked at zero displacement;
* model ``A_c = Y conj(X_c)`` and ``B = sum_c X_c conj(X_c)``, learned on the first frame and
  then updated as running averages with rate ``eta`` (``A <- (1 - eta) A + eta A_new``);
* response to new features ``z``: ``r = real(IFFT(sum_c A_c Z_c / (B + lambda)))``, whose peak
  is the target's displacement (one value per cell).
* with ``window.learn_from_look`` (caf-plus 0.6) the frame's training sample is not cut again
  around the estimate: it is the response's own spectrum ``Z``, moved to the estimate by a phase
  ramp (:meth:`CorrelationFilter.learn_last_look`, ECO's sample).

:meth:`CorrelationFilter.read` turns the response into one confidence per particle: the
response, interpolated (bicubic) at the particle's centre and divided by a running reference
peak, clipped to [0, 1] (0 outside the window).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch

from ..foundation.errors import ConfigError
from ..foundation.settings import Section, setting
from ..networks.hog import fhog
from ..patches.warping import box_to_state, state_to_box
from .base import Classifier, Proposal
from .color_model import is_gray
from .reliable_filter import SpatialReliability, channel_reliability, csr_filter
from .running_average import ReferencePeak, blend
from .search_window import SearchWindow, TargetWindows, WindowConfig


@dataclass(frozen=True)
class CorrelationFilterConfig(Section):
    """caf-plus's correlation filter (:mod:`caftrack.classifiers.correlation_filter`; DSST / Staple values)."""

    KEY = "dcf"
    lam: float = setting(1e-3, 0.0, 1e3, lo_open=True)  # ridge regularisation lambda
    sigma_factor: float = setting(1.0 / 16, 0.0, 10.0, lo_open=True)  # label std / sqrt(target cells)
    learning_rate: float = setting(0.01, 0.0, 1.0)  # Staple learning_rate_cf
    #: fraction of the particles drawn around the filter's peak each frame, with translation std
    #: seed_std x sqrt(w h) (docs/caf-plus.md, lever 2)
    seed_fraction: float = setting(0.0, 0.0, 1.0)
    seed_std: float = setting(0.05, 0.0, 10.0)
    #: how the filter is learned: "dsst" (the closed form above, running averages of its numerator
    #: and denominator) or "csr" (CSR-DCF, channel and spatial reliability, OpenCV CSRT's method:
    #: :mod:`caftrack.classifiers.reliable_filter`; its lambda is the paper's, so ``lam`` stays unset)
    solver: str = setting("dsst", choices=("dsst", "csr"))
    #: "csr": the spatial reliability map, "segment" (the target's box, within it the cells its
    #: colour histograms call target), "box" (the box alone) or "all" (every cell: no constraint)
    csr_mask: str = setting("segment", choices=("segment", "box", "all"))
    csr_iterations: int = setting(4, 0, 100)  # "csr": ADMM iterations (the paper's and CSRT's 4)
    csr_channel_weights: bool = setting(True)  # "csr": channels weighted by their reliability
    #: "csr" with the "segment" mask: rate of the segmentation's histograms (CSRT's histogram_lr)
    csr_histogram_rate: float = setting(0.04, 0.0, 1.0)


def window_features(patch: np.ndarray, cell: int) -> np.ndarray:
    """``(H, W[, 3])`` uint8 patch -> ``(H/cell, W/cell, 32)``: fHOG + cell-mean intensity - 0.5."""
    gray = patch if patch.ndim == 2 else cv2.cvtColor(patch, cv2.COLOR_BGR2GRAY)
    h, w = gray.shape
    hog = fhog(patch, cell)
    inten = gray.astype(np.float32).reshape(h // cell, cell, w // cell, cell).mean(axis=(1, 3)) / 255.0 - 0.5
    return np.concatenate([hog, inten[..., None]], axis=2)


def gaussian_label(shape: tuple[int, int], sigma: float) -> np.ndarray:
    """``(H, W)`` Gaussian peaked at index (0, 0), wrapped around (zero displacement)."""
    h, w = shape
    dy = np.fft.fftfreq(h) * h
    dx = np.fft.fftfreq(w) * w
    return np.exp(-0.5 * (dy[:, None] ** 2 + dx[None, :] ** 2) / sigma**2)


class CorrelationFilter:
    """One target's filter; ``cell`` pixels per feature cell of the template."""

    def __init__(self, template: tuple[int, int], target_cells: tuple[float, float], cell: int = 4,
                 sigma_factor: float = 1.0 / 16, lam: float = 1e-3):
        tw, th = template
        if tw % cell or th % cell:
            raise ValueError("template sides must be multiples of the cell size")
        self.cell = cell
        self.shape = (th // cell, tw // cell)
        self.lam = lam
        sigma = sigma_factor * float(np.sqrt(target_cells[0] * target_cells[1]))
        self.yf = np.fft.rfft2(gaussian_label(self.shape, max(sigma, 0.25)))
        self.hann = np.outer(np.hanning(self.shape[0] + 2)[1:-1], np.hanning(self.shape[1] + 2)[1:-1])
        self.a: np.ndarray | None = None
        self.b: np.ndarray | None = None
        self._last_zf: np.ndarray | None = None  # the last response's spectrum (learn_last_look)
        # the rfft2 grid's frequencies (cycles per cell) down and across, for learn_last_look's ramp
        self._freq = (np.fft.fftfreq(self.shape[0])[:, None], np.fft.rfftfreq(self.shape[1])[None, :])
        #: what :meth:`read` divides the response by (the first detection's peak, then running)
        self.peak_reference = ReferencePeak()

    def _spectrum(self, patch: np.ndarray) -> np.ndarray:
        feats = window_features(patch, self.cell) * self.hann[..., None]
        return np.fft.rfft2(feats, axes=(0, 1))

    def learn(self, patch: np.ndarray, rate: float = 1.0) -> None:
        """Learn (``rate`` 1: from scratch) or blend in the window ``patch`` centred on the target."""
        self.learn_spectrum(self._spectrum(patch), rate)

    def learn_last_look(self, shift: tuple[float, float], rate: float) -> None:
        """Learn from the spectrum of the last :meth:`response`'s window, its content moved by
        ``-shift`` (template pixels, x and y: the target's offset from that window's centre) so
        that the target sits at zero displacement: ECO's training sample (Danelljan et al. CVPR
        2017), a phase ramp in the Fourier domain instead of a second window and fHOG."""
        if self._last_zf is None:
            raise RuntimeError("response() before learn_last_look()")
        fy, fx = self._freq
        dx, dy = shift[0] / self.cell, shift[1] / self.cell
        ramp = np.exp(2j * np.pi * (fy * dy + fx * dx))
        self.learn_spectrum(self._last_zf * ramp[..., None], rate)

    def learn_spectrum(self, xf: np.ndarray, rate: float) -> None:
        """Blend in (``rate`` 1: learn from scratch) the windowed feature spectrum ``xf``."""
        a = self.yf[..., None] * np.conj(xf)
        b = (xf * np.conj(xf)).real.sum(-1)
        self.a = blend(self.a, a, rate)
        self.b = blend(self.b, b, rate)

    def response(self, patch: np.ndarray) -> np.ndarray:
        """``(Hc, Wc)`` response to ``patch``, shifted so that zero displacement is at (Hc//2, Wc//2)."""
        zf = self._spectrum(patch)
        rf = self._combine(zf)
        self._last_zf = zf
        r = np.fft.irfft2(rf, s=self.shape)
        return np.fft.fftshift(r)

    def _combine(self, zf: np.ndarray) -> np.ndarray:
        """The response's spectrum for the features' spectra ``zf``: ``sum_c A_c Z_c / (B + lambda)``."""
        if self.a is None or self.b is None:
            raise RuntimeError("learn() before response()")
        return (self.a * zf).sum(-1) / (self.b + self.lam)

    def peak(self, response: np.ndarray, window: SearchWindow) -> tuple[np.ndarray, float]:
        """Image position ``(x, y)`` of the response's maximum (sub-cell by a parabola fit) and its value."""
        hc, wc = response.shape
        i, j = np.unravel_index(int(np.argmax(response)), response.shape)
        di = _parabola(response[(i - 1) % hc, j], response[i, j], response[(i + 1) % hc, j])
        dj = _parabola(response[i, (j - 1) % wc], response[i, j], response[i, (j + 1) % wc])
        uv = self.cells_to_template(np.array([[j + dj, i + di]], dtype=np.float64))
        return window.to_image(uv)[0], float(response[i, j])

    def cells_to_template(self, ji: np.ndarray) -> np.ndarray:
        """Response indices ``(col, row)`` -> template pixel coordinates."""
        hc, wc = self.shape
        tw, th = wc * self.cell, hc * self.cell
        out = np.empty_like(ji)
        out[:, 0] = (ji[:, 0] - wc // 2) * self.cell + (tw - 1) / 2
        out[:, 1] = (ji[:, 1] - hc // 2) * self.cell + (th - 1) / 2
        return out

    def read(self, response: np.ndarray, window: SearchWindow, centers: np.ndarray) -> np.ndarray:
        """Confidence per particle: response at each ``(N, 2)`` image centre / reference, in [0, 1]."""
        hc, wc = self.shape
        tw, th = wc * self.cell, hc * self.cell
        uv = window.to_template(centers)
        mx = ((uv[:, 0] - (tw - 1) / 2) / self.cell + wc // 2).astype(np.float32)
        my = ((uv[:, 1] - (th - 1) / 2) / self.cell + hc // 2).astype(np.float32)
        vals = cv2.remap(response.astype(np.float32), mx[None, :], my[None, :], cv2.INTER_CUBIC,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)[0]
        return np.clip(vals / self.peak_reference.value, 0.0, 1.0)


class ReliableCorrelationFilter(CorrelationFilter):
    """:class:`CorrelationFilter` learned by CSR-DCF (:mod:`caftrack.classifiers.reliable_filter`):
    the same features, window, label, peak and read-out; each channel's filter spatially
    constrained to ``mask`` (the sample's spatial reliability map, set before each learning),
    the channels' responses weighted by their reliability."""

    def __init__(self, *args, iterations: int = 4, channel_weights: bool = True, **kwargs):
        super().__init__(*args, **kwargs)
        self.iterations = iterations
        self.channel_weights = channel_weights
        self.h: np.ndarray | None = None  # (Hc, Wc//2+1, C) filter spectra
        self.w: np.ndarray | None = None  # (C,) channel weights
        #: the mask :meth:`learn_spectrum` uses (set by the classifier before each learning)
        self.mask: np.ndarray | None = None

    def learn_spectrum(self, xf: np.ndarray, rate: float) -> None:
        mask = self.mask if self.mask is not None else np.ones(self.shape)
        h = csr_filter(xf, self.yf, mask, self.iterations)
        c = xf.shape[-1]
        w = channel_reliability(xf, h, self.shape) if self.channel_weights else np.full(c, 1.0 / c)
        self.h = blend(self.h, h, rate)
        weights = blend(self.w, w, rate)
        self.w = weights / weights.sum()

    def _combine(self, zf: np.ndarray) -> np.ndarray:
        """``sum_c w_c Z_c conj(H_c)`` (the correlation convention of :mod:`.reliable_filter`)."""
        if self.h is None or self.w is None:
            raise RuntimeError("learn() before response()")
        return (zf * np.conj(self.h) * self.w).sum(-1)


def _parabola(left: float, mid: float, right: float) -> float:
    """Offset of the vertex of the parabola through three equally spaced samples, in [-0.5, 0.5]."""
    den = left - 2 * mid + right
    if den >= 0:
        return 0.0
    return float(np.clip(0.5 * (left - right) / den, -0.5, 0.5))


class CorrelationFilterClassifier(Classifier):
    """The ``dcf`` classifier of caf-plus: a :class:`CorrelationFilter` on the target's search
    window (:class:`~caftrack.classifiers.search_window.TargetWindows`, settings ``window``).

    :meth:`look` computes the response around the prediction and proposes its peak (a share
    ``dcf.seed_fraction`` of the particles is drawn there); :meth:`score` reads the response at
    every particle's centre; :meth:`learn` blends the estimate's window into the filter.
    """

    sections = (CorrelationFilterConfig, WindowConfig)

    @classmethod
    def check_settings(cls, name, settings, classifiers):
        if settings.dcf.seed_fraction > 0 and name not in classifiers:
            raise ConfigError("dcf.seed_fraction > 0 seeds particles at the correlation filter's peak: "
                              f"add {name!r} to classifiers")
        if settings.dcf.solver == "csr" and settings.dcf.lam != CorrelationFilterConfig().lam:
            raise ConfigError("dcf.lam is the DSST solver's regularisation; dcf.solver=csr uses the paper's "
                              "lambda = mu / 100 (caftrack.classifiers.reliable_filter)")

    @classmethod
    def seed_fraction(cls, settings):
        return settings.dcf.seed_fraction

    def start(self, view, box):
        s, win = self.config.dcf, self.config.window
        self.windows = TargetWindows(box, win.padding, win.template_area, win.cell, box_to_state(box))
        window = self.windows.around(_center(box), 1.0)
        kx, ky = window.scale
        c = win.cell
        cells = (box[2] * kx / c, box[3] * ky / c)
        patch = view.cut(window)
        #: dcf.solver = "csr": the spatial reliability of each training sample (None: "dsst")
        self.reliability: SpatialReliability | None = None
        if s.solver == "csr":
            self.filter = ReliableCorrelationFilter(self.windows.template, cells, c, s.sigma_factor, s.lam,
                                                    iterations=s.csr_iterations,
                                                    channel_weights=s.csr_channel_weights)
            self.reliability = SpatialReliability(s.csr_mask, not is_gray(view.image), s.csr_histogram_rate)
            self.reliability.start(patch, window, box)
            self._reliability_map(patch, window, box, (0.0, 0.0), learn=False)
        else:
            self.filter = CorrelationFilter(self.windows.template, cells, c, s.sigma_factor, s.lam)
        self.filter.learn(patch)

    def _reliability_map(self, patch: np.ndarray, window: SearchWindow, box, shift: tuple[float, float],
                         learn: bool = True) -> None:
        """``dcf.solver = "csr"``: the spatial reliability map of the sample about to be learned
        (:meth:`~caftrack.classifiers.reliable_filter.SpatialReliability.mask`, from the histograms
        before this frame's), then (``learn``) its histograms learn the sample."""
        assert self.reliability is not None and isinstance(self.filter, ReliableCorrelationFilter)
        self.filter.mask = self.reliability.mask(patch, window, box, shift, self.filter.shape, self.config.window.cell)
        if learn:
            self.reliability.learn(patch, window, box)

    def look(self, view):
        assert view.prediction is not None
        self.window = self.windows.at(view.prediction)
        self.response = self.filter.response(view.cut(self.window))
        peak, self.peak_value = self.filter.peak(self.response, self.window)
        self.filter.peak_reference.first(self.peak_value)
        s = self.config.dcf
        return Proposal((float(peak[0]), float(peak[1])), s.seed_fraction, s.seed_std) if s.seed_fraction else None

    def score(self, view, states):
        return torch.from_numpy(self.filter.read(self.response, self.window, states[:, :2].numpy())).float()

    def learn(self, view, estimate, step):
        rate = self.config.dcf.learning_rate
        if self.config.window.learn_from_look:  # the look's window, shifted to the estimate
            uv = self.window.to_template(estimate[None, :2].numpy().astype(np.float64))[0]
            tw, th = self.windows.template
            shift = (uv[0] - (tw - 1) / 2, uv[1] - (th - 1) / 2)
            if self.reliability is not None:
                self._reliability_map(view.cut(self.window), self.window, state_to_box(estimate), shift)
            self.filter.learn_last_look(shift, rate)
        else:
            window = self.windows.at(estimate)
            patch = view.cut(window)
            if self.reliability is not None:
                self._reliability_map(patch, window, state_to_box(estimate), (0.0, 0.0))
            self.filter.learn(patch, rate)
        self.filter.peak_reference.follow(self.peak_value)
        return False


def _center(box) -> tuple[float, float]:
    """The centre of a 0-based box as the state has it (:func:`caftrack.patches.warping.box_to_state`)."""
    state = box_to_state(box)
    return (float(state[0]), float(state[1]))
