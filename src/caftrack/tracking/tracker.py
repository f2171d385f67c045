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

import time

import numpy as np
import torch

from ..classifiers.autoencoder.channels import CHANNELS
from ..classifiers.autoencoder.classifier import Classifier
from ..classifiers.autoencoder.features import channel_features, to_gray
from ..classifiers.autoencoder.samples import SamplePool, first_frame_positive_states, negative_patches
from ..classifiers.autoencoder.weights import load_autoencoders
from ..classifiers.window_classifiers import Detection, WindowClassifiers
from ..foundation.boxes import Box, validate_box
from ..foundation.errors import CaftrackError, FrameError
from ..foundation.interface import Tracker, TrackResult, check_frame
from .config import CAFConfig
from .fusion import adaptive_weights, fixed_weights, fuse
from .malloc_tuning import keep_frame_buffers
from .motion import bound_aspect, seed_states, transition_std, velocity
from .particle_filter import ParticleFilter
from .warping import ASPECT, SCALE, box_to_state, state_to_box, warp_patches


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
        keep_frame_buffers()  # per-frame arrays off mmap: speed only (malloc_tuning.py)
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
        if f in CHANNELS:
            return [f]
        return [c for c in self.config.classifiers if c in CHANNELS]

    def _rows(self) -> list[str]:
        """Names of the rows of the confidence matrix: the paper's two, then caf-plus's others."""
        if self.config.fusion in CHANNELS:
            return list(CHANNELS)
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

    # -- Tracker interface ----------------------------------------------------------------
    def init(self, frame: np.ndarray, box: Box) -> None:
        """Fine-tune both classifiers on the first frame's samples (III.B) and start the filter."""
        cfg = self.config
        self._frame_shape = None
        gray = self._gray(frame)
        self._frame_shape = tuple(frame.shape[:2])
        box = validate_box(box, frame.shape)
        self._gen = torch.Generator().manual_seed(int(cfg.seed))
        self._classifiers: dict[str, Classifier] = {
            ch: Classifier(self._autoencoders[ch], self._gen) for ch in CHANNELS}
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
        self._drift = torch.zeros(6, dtype=torch.float64)
        self._window: WindowClassifiers | None = None
        if any(c not in CHANNELS for c in self._rows()) or cfg.scale_filter:
            self._window = WindowClassifiers(cfg, _as_uint8(frame), box, state)

    def _propagate(self, previous: torch.Tensor, detection: Detection | None) -> torch.Tensor:
        """Importance sampling (III.C): resample, transition; caf-plus: size-relative noise,
        velocity, seeds at the filter's peak, bounded aspect."""
        cfg = self.config
        std = drift = None
        if cfg.relative_translation_std or cfg.relative_scale_std or cfg.relative_aspect_std:
            std = transition_std(previous, cfg.relative_translation_std, cfg.relative_scale_std,
                                 cfg.relative_aspect_std, cfg.patch_size)
            std = std + self._pf.std  # the configured absolute part (zeros in caf-plus)
        if cfg.velocity:
            drift = self._drift
        states = self._pf.propagate(std, drift)
        if cfg.seed_fraction and detection is not None and detection.peak is not None:
            k = int(round(cfg.seed_fraction * cfg.num_particles))
            states[:k] = seed_states(previous, tuple(detection.peak), k, cfg.seed_std, cfg.relative_scale_std,
                                     self._gen, cfg.patch_size)
        if cfg.aspect_bound:
            bound_aspect(states, float(self._state0[ASPECT]), cfg.aspect_bound)
        return states

    def update(self, frame: np.ndarray) -> TrackResult:
        """One step of Algorithm 1; returns the box, max fused confidence, fusion weights, update flag."""
        cfg = self.config
        if not hasattr(self, "_pf"):
            raise CaftrackError("update() called before init(frame, box)")
        t0 = time.perf_counter()
        gray = self._gray(frame)
        frame = _as_uint8(frame)
        previous = self._estimate
        window = self._window
        detection = window.detect(frame, previous, self._drift) if window is not None else None
        t_detect = time.perf_counter()
        states = self._propagate(previous, detection)
        rows = self._rows()
        patches = warp_patches(gray, states, cfg.patch_size) if self._active() else None
        t1 = time.perf_counter()
        conf = torch.zeros((len(rows), states.shape[0]))
        times = {"features": 0.0, "forward": 0.0}
        if patches is not None:
            times = self._ae_confidences(patches, conf, rows)
        t_cues = time.perf_counter()
        if window is not None and detection is not None:
            for name, row in window.confidences(detection, states).items():
                conf[rows.index(name)] = row
        times["cues"] = time.perf_counter() - t_cues
        t2 = time.perf_counter()
        weights = self._weights(states, conf)
        fused = fuse(conf, weights)  # Eq. (8)
        best = self._pf.observe(fused, cfg.likelihood_sigma)  # Eq. (9), (11), max weight
        max_conf = float(fused.max())
        estimate = states[best].clone()
        t3 = time.perf_counter()
        if window is not None and window.scale is not None:  # caf-plus: the DSST scale at the estimate
            size = state_to_box(previous, cfg.patch_size)[2:]
            factor = window.scale.estimate(frame, (float(estimate[0]), float(estimate[1])), size)
            estimate[SCALE] = _clamp_scale(float(previous[SCALE]) * factor, cfg.patch_size,
                                           self._frame_shape, float(estimate[ASPECT]))
            self._pf.states[:, SCALE] = estimate[SCALE]
        learn = max_conf >= cfg.update_gate  # caf-plus: no learning from a low-confidence frame
        if learn:
            if patches is not None and (window is None or window.scale is None):
                patch = patches[best]
            else:
                patch = warp_patches(gray, estimate[None], cfg.patch_size)[0]
            self._pool.add(patch.clone())  # a copy: a view would keep all N patches alive
        updated = learn and max_conf < cfg.update_threshold and bool(self._active())
        if updated:  # III.C: fine-tune both classifiers with positives and negatives from previous frames
            neg = negative_patches(gray, estimate, cfg.num_negatives, self._gen, cfg.negative_spread,
                                   cfg.negative_min_shift, cfg.patch_size, cfg.negative_scale_std)
            self._fine_tune(self._pool.positives(), neg, cfg.update_iterations, cfg.update_learning_rate)
        if window is not None and detection is not None and learn:
            window.learn(frame, estimate, detection)
        if cfg.velocity:
            self._drift = velocity(previous, estimate, cfg.velocity)
        self._estimate = estimate
        t4 = time.perf_counter()
        timings = {"detect": t_detect - t0, "warp": t1 - t_detect, **times, "fusion": t3 - t2,
                   "update": t4 - t3, "total": t4 - t0}
        info: dict[str, object] = {f"weight_{name}": float(weights[i]) for i, name in enumerate(rows)}
        info["updated"] = bool(updated)
        info["timings"] = timings
        return TrackResult(box=state_to_box(estimate, cfg.patch_size), confidence=max_conf, info=info)


def _as_uint8(frame: np.ndarray) -> np.ndarray:
    """``(H, W)`` or ``(H, W, 3)`` uint8 view of a checked frame (a 1-channel frame squeezed)."""
    return frame[..., 0] if frame.ndim == 3 and frame.shape[2] == 1 else frame


def _clamp_scale(scale: float, patch: int, frame_shape, aspect: float) -> float:
    """Keep the box between 4 pixels and the frame's size on each side."""
    w_min = max(4.0, 4.0 / aspect)
    w_max = min(frame_shape[1], frame_shape[0] / aspect)
    return min(max(scale * patch, w_min), max(w_max, w_min)) / patch
