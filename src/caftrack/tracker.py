"""The CAF tracker (paper Algorithm 1): frames -> patches -> features -> classifiers -> fusion
-> particle weights -> box.

    >>> tracker = CAFTracker()                    # shipped weights, paper defaults: `caf`
    >>> tracker.init(frame0, (x, y, w, h))        # 0-based float box, uint8 gray or BGR frame
    >>> result = tracker.update(frame1)           # TrackResult
    >>> result.box, result.confidence, result.info["weight_gray"], result.info["updated"]
    >>> CAFTracker(CAFConfig.plus())              # `caf-plus` (docs/caf-plus.md)

One :class:`CAFTracker` can be re-initialised on any number of sequences; every ``init``
starts from the offline-trained encoders again. The same seed and input give the same boxes.

With ``CAFConfig()`` every caf-plus lever is off and :meth:`CAFTracker.update` is exactly the
paper's loop (and draws the same random numbers in the same order as before caf-plus existed:
its boxes on the bundled clip are a test fixture). ``CAFConfig.plus()`` adds classifiers to the
fusion (a correlation filter and a colour model, each with a confidence per particle), a
motion model relative to the target's size with velocity and seeding at the filter's peak,
the DSST scale filter, a fixed aspect, and gated updates with a long-term memory.
"""

from __future__ import annotations

import math
import time

import numpy as np
import torch

from .boxes import Box, validate_box
from .classifier import Classifier
from .color_model import ColorModel
from .config import CAFConfig
from .correlation_filter import CorrelationFilter
from .errors import CaftrackError, FrameError
from .features import channel_features, to_gray
from .fusion import adaptive_weights, fixed_weights, fuse
from .interface import Tracker, TrackResult, check_frame
from .motion import bound_aspect, seed_states, transition_std, velocity
from .particle_filter import ParticleFilter
from .samples import SamplePool, first_frame_positive_states, negative_patches
from .scale_filter import ScaleFilter
from .search_window import SearchWindow, window_around
from .warping import ASPECT, SCALE, box_to_state, state_to_box, states_to_boxes, warp_patches
from .weights import load_autoencoders

#: the auto-encoder classifiers (paper III.B), by name
AE_CHANNELS = ("gray", "gradient")
CHANNEL_INDEX = {"gray": 0, "gradient": 1}
#: rate of the running reference peak that maps the filter's response to [0, 1]
DCF_REFERENCE_RATE = 0.05


def tracker_name(cfg: CAFConfig) -> str:
    """``caf`` / ``caf-<fusion>`` for the paper's tracker and its ablations, ``caf-plus`` otherwise."""
    if cfg.replace(fusion="adaptive", seed=0, weights=None, threads=None, num_particles=1000) == CAFConfig():
        return "caf" if cfg.fusion == "adaptive" else f"caf-{cfg.fusion}"
    return "caf-plus"


class CAFTracker(Tracker):
    """Classifier Adaptive Fusion tracker. ``CAFTracker(config, **overrides)``; overrides are CAFConfig fields."""

    def __init__(self, config: CAFConfig | None = None, **overrides):
        cfg = config or CAFConfig()
        self.config = cfg.replace(**overrides) if overrides else cfg
        self.name = tracker_name(self.config)
        if self.config.threads:
            torch.set_num_threads(int(self.config.threads))
        self._autoencoders = load_autoencoders(self.config.weights)
        self._frame_shape: tuple[int, int] | None = None

    # -- helpers -------------------------------------------------------------------------
    def _check(self, frame: np.ndarray) -> None:
        check_frame(frame)
        shape = frame.shape[:2]
        if self._frame_shape is not None and shape != self._frame_shape:
            raise FrameError(f"frame size changed from {self._frame_shape[1]}x{self._frame_shape[0]} "
                             f"to {shape[1]}x{shape[0]}")

    def _gray(self, frame: np.ndarray) -> torch.Tensor:
        self._check(frame)
        return torch.from_numpy(np.ascontiguousarray(to_gray(frame)))

    def _active(self) -> list[str]:
        """The auto-encoder classifiers that run (one for fusion = gray / gradient)."""
        f = self.config.fusion
        if f in CHANNEL_INDEX:
            return [f]
        return [c for c in self.config.classifiers if c in CHANNEL_INDEX]

    def _rows(self) -> list[str]:
        """Names of the rows of the confidence matrix: the paper's two, then caf-plus's others."""
        if self.config.fusion in CHANNEL_INDEX:
            return list(AE_CHANNELS)
        return list(self.config.classifiers)

    def _ae_confidences(self, patches: torch.Tensor, conf: torch.Tensor, rows: list[str]) -> dict[str, float]:
        t_feat = t_fwd = 0.0
        for ch in self._active():
            t0 = time.perf_counter()
            feats = channel_features(patches, ch)
            t1 = time.perf_counter()
            conf[rows.index(ch)] = self._classifiers[ch].confidence(feats, self.config.precision)
            t_feat += t1 - t0
            t_fwd += time.perf_counter() - t1
        return {"features": t_feat, "forward": t_fwd}

    def _fine_tune(self, positives: torch.Tensor, negatives: torch.Tensor, iterations: int, lr: float) -> None:
        patches = torch.cat([positives, negatives])
        labels = torch.cat([torch.ones(len(positives)), torch.zeros(len(negatives))])
        for ch in self._active():
            self._classifiers[ch].fine_tune(channel_features(patches, ch), labels, iterations, lr,
                                            self.config.update_weight_decay)

    def _weights(self, states: torch.Tensor, conf: torch.Tensor) -> torch.Tensor:
        cfg = self.config
        if cfg.fusion == "adaptive":
            return adaptive_weights(states, conf, cfg.top_fraction, cfg.fusion_eps)  # Eq. (1)-(5)
        if cfg.fusion == "average" and conf.shape[0] != 2:
            return torch.full((conf.shape[0],), 1.0 / conf.shape[0], dtype=torch.float64)
        return fixed_weights(cfg.fusion)

    # -- caf-plus parts --------------------------------------------------------------------
    def _window(self, center, scale: float) -> SearchWindow:
        """The search window around ``center`` for the target at ``scale`` x its first size."""
        return window_around(center, (self._window0[0] * scale, self._window0[1] * scale), self._template)

    def _init_plus(self, frame: np.ndarray, box: Box) -> None:
        cfg = self.config
        x, y, w, h = box
        avg = (w + h) / 2
        self._window0 = (w + cfg.dcf_padding * avg, h + cfg.dcf_padding * avg)
        k = math.sqrt(cfg.dcf_template_area / (self._window0[0] * self._window0[1]))
        c = cfg.dcf_cell
        self._template = (max(4, int(round(self._window0[0] * k / c))) * c, max(4, int(round(self._window0[1] * k / c))) * c)
        self._size0 = (w, h)
        center = (x + (w - 1) / 2, y + (h - 1) / 2)
        window = self._window(center, 1.0)
        patch = window.cut(frame)
        if "dcf" in self.config.classifiers:
            kx, ky = window.scale
            self._dcf = CorrelationFilter(self._template, (w * kx / c, h * ky / c), c, cfg.dcf_sigma_factor, cfg.dcf_lambda)
            self._dcf.learn(patch)
            self._dcf_reference_set = False
        if "color" in self.config.classifiers:
            self._color = ColorModel(color=frame.ndim == 3 and frame.shape[2] == 3 and not _is_gray(frame),
                                     inner=cfg.color_inner)
            self._color.learn(patch, window, box)
        if cfg.scale_filter:
            self._scale = ScaleFilter((w, h), cfg.scale_count, cfg.scale_step)
            self._scale.learn(frame, center, (w, h))
        self._drift = torch.zeros(6, dtype=torch.float64)

    def _plus_detect(self, frame: np.ndarray, state: torch.Tensor) -> dict:
        """Search window around the predicted centre; the filter's response and the colour map."""
        scale = float(state[SCALE]) / float(self._state0[SCALE])
        pred = (float(state[0] + self._drift[0]), float(state[1] + self._drift[1]))
        window = self._window(pred, scale)
        patch = window.cut(frame)
        out: dict = {"window": window}
        if self._dcf is not None:
            out["response"] = self._dcf.response(patch)
            out["peak"], out["peak_value"] = self._dcf.peak(out["response"], window)
            if not self._dcf_reference_set:
                self._dcf.reference = max(out["peak_value"], 1e-3)
                self._dcf_reference_set = True
        if self._color is not None:
            out["probability"] = self._color.probability(patch)
        return out

    def _plus_learn(self, frame: np.ndarray, state: torch.Tensor, detection: dict) -> None:
        """Blend the estimate's window into the filter, the histograms and the scale model."""
        cfg = self.config
        scale = float(state[SCALE]) / float(self._state0[SCALE])
        center = (float(state[0]), float(state[1]))
        window = self._window(center, scale)
        box = state_to_box(state, cfg.patch_size)
        patch = window.cut(frame)
        if self._dcf is not None:
            self._dcf.learn(patch, cfg.dcf_learning_rate)
            self._dcf.reference += DCF_REFERENCE_RATE * (detection["peak_value"] - self._dcf.reference)
            self._dcf.reference = max(self._dcf.reference, 1e-3)
        if self._color is not None:
            self._color.learn(patch, window, box, cfg.color_learning_rate)
        if self._scale is not None:
            self._scale.learn(frame, center, box[2:], cfg.scale_learning_rate)

    # -- Tracker interface ----------------------------------------------------------------
    def init(self, frame: np.ndarray, box: Box) -> None:
        """Fine-tune both classifiers on the first frame's samples (III.B) and start the filter."""
        cfg = self.config
        self._frame_shape = None
        gray = self._gray(frame)
        self._frame_shape = tuple(frame.shape[:2])
        box = validate_box(box, frame.shape)
        self._gen = torch.Generator().manual_seed(int(cfg.seed))
        self._classifiers = {ch: Classifier(self._autoencoders[ch], self._gen) for ch in AE_CHANNELS}
        state = box_to_state(box, cfg.patch_size)
        pos = warp_patches(gray, first_frame_positive_states(state, cfg.init_positives), cfg.patch_size)
        neg = negative_patches(gray, state, cfg.init_negatives, self._gen, cfg.negative_spread,
                               cfg.negative_min_shift, cfg.patch_size, cfg.negative_scale_std)
        if self._active():
            self._fine_tune(pos, neg, cfg.init_iterations, cfg.init_learning_rate)
        self._pool = SamplePool(warp_patches(gray, state[None], cfg.patch_size)[0], cfg.num_positives,
                                long_term=pos if cfg.keep_first_positives else None)
        self._pf = ParticleFilter(state, cfg.num_particles, cfg.transition_std, self._gen, cfg.resample_every_frame)
        self._state0 = state.clone()
        self._estimate = state.clone()
        self._dcf = self._color = self._scale = None
        self._plus = any(c not in CHANNEL_INDEX for c in self._rows()) or cfg.scale_filter
        if self._plus:
            self._init_plus(_as_uint8(frame), box)

    def update(self, frame: np.ndarray) -> TrackResult:
        """One step of Algorithm 1; returns the box, max fused confidence, fusion weights, update flag."""
        cfg = self.config
        if not hasattr(self, "_pf"):
            raise CaftrackError("update() called before init(frame, box)")
        t0 = time.perf_counter()
        gray = self._gray(frame)
        frame = _as_uint8(frame)
        previous = self._estimate
        detection = self._plus_detect(frame, previous) if self._plus else {}
        t_detect = time.perf_counter()
        std = drift = None
        if cfg.relative_translation_std or cfg.relative_scale_std or cfg.relative_aspect_std:
            std = transition_std(previous, cfg.relative_translation_std, cfg.relative_scale_std,
                                 cfg.relative_aspect_std, cfg.patch_size) + torch.as_tensor(cfg.transition_std, dtype=torch.float64)
        if cfg.velocity:
            drift = self._drift
        states = self._pf.propagate(std, drift) if (std is not None or drift is not None) else self._pf.propagate()
        if cfg.seed_fraction and "peak" in detection:
            k = int(round(cfg.seed_fraction * cfg.num_particles))
            states[:k] = seed_states(previous, detection["peak"], k, cfg.seed_std, cfg.relative_scale_std, self._gen,
                                     cfg.patch_size)
        if cfg.aspect_bound:
            bound_aspect(states, float(self._state0[ASPECT]), cfg.aspect_bound)
        rows = self._rows()
        patches = warp_patches(gray, states, cfg.patch_size) if self._active() else None
        t1 = time.perf_counter()
        conf = torch.zeros((len(rows), states.shape[0]))
        times = self._ae_confidences(patches, conf, rows) if patches is not None else {"features": 0.0, "forward": 0.0}
        t_cues = time.perf_counter()
        if "dcf" in rows:
            conf[rows.index("dcf")] = torch.from_numpy(
                self._dcf.read(detection["response"], detection["window"], states[:, :2].numpy())).float()
        if "color" in rows:
            conf[rows.index("color")] = torch.from_numpy(
                self._color.read(detection["probability"], detection["window"], states_to_boxes(states, cfg.patch_size).numpy())).float()
        times["cues"] = time.perf_counter() - t_cues
        t2 = time.perf_counter()
        weights = self._weights(states, conf)
        fused = fuse(conf, weights)  # Eq. (8)
        best = self._pf.observe(fused, cfg.likelihood_sigma)  # Eq. (9), (11), max weight
        max_conf = float(fused.max())
        estimate = states[best].clone()
        t3 = time.perf_counter()
        if self._scale is not None:
            box_now = state_to_box(previous, cfg.patch_size)
            factor = self._scale.estimate(frame, (float(estimate[0]), float(estimate[1])), box_now[2:])
            estimate[SCALE] = _clamp_scale(float(previous[SCALE]) * factor, cfg.patch_size, self._frame_shape,
                                           float(estimate[ASPECT]))
            self._pf.states[:, SCALE] = estimate[SCALE]
        learn = max_conf >= cfg.update_gate
        if learn:
            patch = patches[best] if self._scale is None and patches is not None else \
                warp_patches(gray, estimate[None], cfg.patch_size)[0]
            self._pool.add(patch.clone())  # a copy: a view would keep all N patches alive
        updated = learn and max_conf < cfg.update_threshold and bool(self._active())
        if updated:  # III.C: fine-tune both classifiers with positives and negatives from previous frames
            neg = negative_patches(gray, estimate, cfg.num_negatives, self._gen, cfg.negative_spread,
                                   cfg.negative_min_shift, cfg.patch_size, cfg.negative_scale_std)
            self._fine_tune(self._pool.positives(), neg, cfg.update_iterations, cfg.update_learning_rate)
        if self._plus and learn:
            self._plus_learn(frame, estimate, detection)
        if cfg.velocity:
            self._drift = velocity(previous, estimate, cfg.velocity)

        self._estimate = estimate
        t4 = time.perf_counter()
        box = state_to_box(estimate, cfg.patch_size)
        timings = {"detect": t_detect - t0, "warp": t1 - t_detect, **times, "fusion": t3 - t2, "update": t4 - t3, "total": t4 - t0}
        info = {f"weight_{name}": float(weights[i]) for i, name in enumerate(rows)}
        info.update(updated=bool(updated), timings=timings)

        return TrackResult(box=box, confidence=max_conf, info=info)


def _as_uint8(frame: np.ndarray) -> np.ndarray:
    """``(H, W)`` or ``(H, W, 3)`` uint8 view of a checked frame (a 1-channel frame squeezed)."""
    return frame[..., 0] if frame.ndim == 3 and frame.shape[2] == 1 else frame


def _is_gray(frame: np.ndarray) -> bool:
    """Whether a 3-channel frame holds a gray image (all channels equal, as OTB's gray JPEGs read as BGR)."""
    sample = frame[:: max(1, frame.shape[0] // 32), :: max(1, frame.shape[1] // 32)]
    return bool((sample[..., 0] == sample[..., 1]).all() and (sample[..., 1] == sample[..., 2]).all())


def _clamp_scale(scale: float, patch: int, frame_shape, aspect: float) -> float:
    """Keep the box between 4 pixels and the frame's size on each side."""
    w_min = max(4.0, 4.0 / aspect)
    w_max = min(frame_shape[1], frame_shape[0] / aspect)
    return min(max(scale * patch, w_min), max(w_max, w_min)) / patch
