"""The CAF tracker (paper Algorithm 1): frames -> patches -> features -> classifiers -> fusion
-> particle weights -> box.

    >>> tracker = CAFTracker()                    # shipped weights, paper defaults: `caf`
    >>> tracker.init(frame0, (x, y, w, h))        # 0-based float box, uint8 gray or BGR frame
    >>> result = tracker.update(frame1)           # TrackResult
    >>> result.box, result.confidence, result.info["weight_gray"], result.info["updated"]
    >>> CAFTracker(CAFConfig.plus())              # `caf-plus` (docs/caf-plus.md)

The loop knows its parts only by their interfaces: a list of classifiers
(:class:`caftrack.classifiers.base.Classifier`, named by ``CAFConfig.classifiers``; M = their
number, each handed only its own settings), the motion model and particle filter, the fusion
rule, refiners of the estimate (those registered with
:func:`~caftrack.classifiers.base.register_refiner`: the DSST scale filter when ``scale.enabled``;
and a classifier's own, the Siamese one's box size) and the update policy (:meth:`_learn`). One
:class:`CAFTracker` can be re-initialised on any number of sequences; every ``init`` starts
from the offline-trained encoders again. The same seed and input give the same boxes.

With ``CAFConfig()`` this is exactly the paper's loop, drawing the same random numbers in the
same order as before caf-plus existed (its boxes on the bundled clip are a test fixture).
"""

from __future__ import annotations

import functools
import time

import numpy as np
import torch

from .. import presets
from ..classifiers.base import Classifier, FrameView, LearnStep, Refiner
from ..classifiers.catalog import CLASSIFIERS, REFINERS
from ..foundation.boxes import Box, validate_box
from ..foundation.errors import CaftrackError, FrameError
from ..foundation.interface import Tracker, TrackResult, check_frame
from ..patches.warping import box_to_state, state_to_box
from .config import CAFConfig, section_classes
from .fusion import fuse, fusion_weights, gated, top_count
from .malloc_tuning import keep_frame_buffers
from .motion import MotionModel
from .particle_filter import ParticleFilter
from .recovery import Recovery


def classifier_class(name: str) -> type[Classifier]:
    """The class registered for classifier ``name`` (:func:`~caftrack.classifiers.base.register_classifier`)."""
    return CLASSIFIERS[name]


def tracker_name(cfg: CAFConfig) -> str:
    """The name a config gives itself (:attr:`CAFTracker.name`): the preset it equals (``caf``,
    ``caf-plus``, ``caf-plus-0.8``, ...), else the preset it differs from in the fewest keys (the
    earlier listed on a tie) with those keys as overrides, ``caf-plus[particles.num_particles=400]``,
    written as the registry writes a variant. Seed, threads and the weights file are not part of a
    name. A variant typed against another preset that it also equals or is nearer to keeps its typed
    name in the registry (:func:`caftrack.registry.make_tracker`):
    ``caf-plus-0.9[recovery.absent_below=0.13]`` is named ``caf-plus`` here."""
    norm = cfg.replace(**{"seed": 0, "threads": None, "autoencoder.weights": None})
    best: tuple[int, str, list[str]] | None = None
    keys = _keys()
    sections = tuple(section_classes())
    for name in presets.presets():
        preset = _preset_config(name, sections)
        if norm == preset:
            return name
        diff = [key for key in keys if norm.value(key) != preset.value(key)]
        if best is None or len(diff) < best[0]:
            best = (len(diff), name, diff)
    assert best is not None
    _, name, diff = best
    return f"{name}[{','.join(f'{k}={presets.format_value(norm.value(k))}' for k in sorted(diff))}]"


@functools.lru_cache(maxsize=64)
def _preset_config(name: str, sections: tuple[str, ...]) -> CAFConfig:
    """``CAFConfig.preset(name)``, made once per set of registered ``sections`` (a classifier
    registered later adds its section to every config; configs are immutable)."""
    return CAFConfig.preset(name)


def _keys() -> tuple[str, ...]:
    from .config import field_names

    return tuple(k for k in field_names() if k not in ("seed", "threads"))


class _Stopwatch:
    """Seconds per stage of one frame (``info["timings"]``)."""

    def __init__(self) -> None:
        self.t0 = self.last = time.perf_counter()
        self.laps: dict[str, float] = {}

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.laps[stage] = self.laps.get(stage, 0.0) + now - self.last
        self.last = now

    def total(self) -> dict[str, float]:
        return {**self.laps, "total": self.last - self.t0}


class CAFTracker(Tracker):
    """Classifier Adaptive Fusion tracker. ``CAFTracker(config, **overrides)``; overrides are
    :meth:`CAFConfig.replace` keys (``seed=1``, ``**{"particles.num_particles": 600}``)."""

    def __init__(self, config: CAFConfig | None = None, **overrides):
        cfg = config or CAFConfig()
        self.config = cfg.replace(**overrides) if overrides else cfg
        self.name = tracker_name(self.config)
        self.classifier_names = self.config.classifiers
        self.reports_presence = self.config.recovery.absent_below is not None
        if self.config.threads:
            torch.set_num_threads(int(self.config.threads))
        keep_frame_buffers()  # per-frame arrays off mmap: speed only (malloc_tuning.py)
        fixed = self.config.fusion.weights if self.config.fusion.rule == "fixed" else ()
        # a classifier with a fixed weight of 0 is built (its random draws keep their place) but not run
        self._running = [i for i, _ in enumerate(self.classifier_names) if not fixed or fixed[i] > 0]
        self._classes = [classifier_class(n) for n in self.classifier_names]
        self._resources = {}  # loaded once per tracker (weights files): bad files fail here
        for cls in dict.fromkeys(self._classes):
            names = tuple(self.classifier_names[i] for i in self._running if self._classes[i] is cls)
            self._resources[cls] = cls.load(self.config.settings_for(cls), names)
        gate = self.config.fusion.gate
        signal = gate or self.config.fusion.signal  # with a gate, the gated confidence is the signal
        self._gate = self.classifier_names.index(gate) if gate else None
        # fusion.cascade: the running classifiers that rank the particles, and those that score only
        # the best-ranked ones (none: every classifier scores every particle)
        cascaded = set(self.config.fusion.cascade)
        self._cascaded = [i for i in self._running if self.classifier_names[i] in cascaded]
        self._ranking = [i for i in self._running if i not in self._cascaded]
        self._signal = self.classifier_names.index(signal) if signal else None
        # the running classifiers by class, in the order the classes first appear (learn_together)
        groups: dict[type[Classifier], list[int]] = {}
        for i in self._running:
            groups.setdefault(self._classes[i], []).append(i)
        self._groups = list(groups.items())
        self._frame_shape: tuple[int, int] | None = None

    def settings_in_force(self) -> dict[str, str]:
        """The settings this machine resolved, from each running classifier class
        (:meth:`Classifier.settings_in_force`: the auto-encoders' "auto" precisions, as
        ``"float32 (auto)"``); empty when nothing is resolved (shown in ``caftrack track``'s summary
        and in each benchmark job's record)."""
        out: dict[str, str] = {}
        for cls in dict.fromkeys(self._classes[i] for i in self._running):
            out.update(cls.settings_in_force(self.config.settings_for(cls)))
        return out

    def _view(self, frame: np.ndarray, number: int) -> FrameView:
        check_frame(frame)
        shape = (int(frame.shape[0]), int(frame.shape[1]))
        if self._frame_shape is not None and shape != self._frame_shape:
            raise FrameError(f"frame size changed from {self._frame_shape[1]}x{self._frame_shape[0]} "
                             f"to {shape[1]}x{shape[0]}")
        return FrameView(frame[..., 0] if frame.ndim == 3 and frame.shape[2] == 1 else frame, number)

    def init(self, frame: np.ndarray, box: Box) -> None:
        """Build the classifiers and learn the target (III.B), start the filter (III.C)."""
        cfg = self.config
        self._frame_shape = None
        view = self._view(frame, 1)
        self._frame_shape = view.shape
        box = validate_box(box, frame.shape)
        self._gen = torch.Generator().manual_seed(int(cfg.seed))
        self._classifiers = [cls(name, cfg.settings_for(cls), self._gen, self._resources[cls])
                             for name, cls in zip(self.classifier_names, self._classes)]
        for i in self._running:
            self._classifiers[i].start(view, box)
        self._learn_together()
        # refiners of the estimate: a classifier's own (the Siamese network's box size), then the
        # registered ones their settings turn on (the DSST scale filter)
        self._refiners: list[Refiner] = [c.refiner for c in self._classifiers if c.refiner is not None]
        for refiner_class in REFINERS.values():
            refiner = refiner_class.build(cfg.settings_for(refiner_class))
            if refiner is not None:
                refiner.start(view, box)
                self._refiners.append(refiner)
        state = box_to_state(box)
        self._pf = ParticleFilter(state, cfg.particles.num_particles, cfg.particles.transition_std, self._gen,
                                  cfg.particles.resample_every_frame)
        self._motion = MotionModel(cfg.motion, state, self._gen)
        self._recovery = Recovery(cfg.recovery, state)
        self._estimate = state.clone()
        self._frames = 1

    def update(self, frame: np.ndarray) -> TrackResult:
        """One step of Algorithm 1; returns the box, max fused confidence, fusion weights, update flag."""
        if not hasattr(self, "_pf"):
            raise CaftrackError("update() called before init(frame, box)")
        clock = _Stopwatch()
        self._frames += 1
        view = self._view(frame, self._frames)
        previous = self._estimate
        running = [self._classifiers[i] for i in self._running]
        proposals = self._look(view, previous, running, clock)
        states = self._motion.propagate(self._pf, previous, proposals)  # importance sampling (III.C)
        clock.lap("propagate")
        conf = self._score(view, states, clock)
        weights = fusion_weights(self.config.fusion, states, conf)  # Eq. (1)-(5)
        fused = fuse(conf, weights)  # Eq. (8); tau is on its max (III.C)
        final = gated(fused, conf, self._likelihood_gate())  # times the gate classifier's confidence
        best = self._pf.observe(final, self.config.particles.likelihood_sigma)  # Eq. (9), (11), max weight
        confidence = float(gated(fused, conf, self._signal).max())  # the signal of loss
        estimate = states[best].clone()
        for r in self._refiners:
            r.refine(view, previous, estimate, self._pf.states)
        clock.lap("fusion")
        step = LearnStep(float(fused.max()) < self.config.update.threshold, states,
                         None if self._refiners else best, confidence)
        updated = self._learn(view, estimate, step, running)
        self._recovery.observe(confidence, estimate)
        self._motion.observe(previous, estimate)
        self._estimate = estimate
        clock.lap("learn")
        info: dict[str, object] = {f"weight_{n}": float(w) for n, w in zip(self.classifier_names, weights)}
        info.update(updated=updated, lost=self._recovery.lost, timings=clock.total())
        box = state_to_box(estimate)
        for c in running:  # the reported box (siamese.report_calibration); the state keeps the estimate
            box = c.report(box)
        below = self.config.recovery.absent_below
        present = None if below is None else bool(confidence >= below)
        return TrackResult(box=box, confidence=confidence, info=info, present=present)

    def _score(self, view: FrameView, states: torch.Tensor, clock: _Stopwatch) -> torch.Tensor:
        """``(M, N)`` confidences: every running classifier on every particle (III.B), or with
        ``fusion.cascade`` the classifiers named there only on the ``cascade_keep`` particles that
        the others' fused confidence (Eq. 1-5, 8 over them alone) ranks best, 0 on the rest."""
        f = self.config.fusion
        conf = torch.zeros((len(self._classifiers), states.shape[0]))
        first, later = self._ranking, self._cascaded
        n = states.shape[0]
        keep_count = max(f.cascade_keep, top_count(n, f.top_fraction))  # Eq. (1)-(2) rank scored particles
        if not first or keep_count >= n:
            first, later = self._running, []
        for i in first:
            conf[i] = self._classifiers[i].score(view, states)
            clock.lap(f"score_{self.classifier_names[i]}")
        if later:
            ranked = fuse(conf[first], fusion_weights(f, states, conf[first]))
            keep = torch.topk(ranked, keep_count, sorted=False).indices.sort().values
            kept = states[keep]
            clock.lap("cascade")
            for i in later:
                conf[i, keep] = self._classifiers[i].score(view, kept)
                clock.lap(f"score_{self.classifier_names[i]}")
        return conf

    def _likelihood_gate(self) -> int | None:
        """The classifier whose confidence multiplies Eq. (8) in the likelihood: ``fusion.gate``
        always, the signal classifier while the target is lost with ``fusion.gate_while_lost``,
        else none."""
        if self._gate is not None:
            return self._gate
        return self._signal if self.config.fusion.gate_while_lost and self._recovery.lost else None

    def _look(self, view: FrameView, previous: torch.Tensor, running: list[Classifier],
              clock: _Stopwatch | None = None) -> list:
        """The prediction (moved to a whole-frame find while the target is lost), then every
        classifier's look around it: the proposals to seed particles at (``clock``: the stages
        ``recovery`` and ``look_<classifier>``)."""
        view.prediction = self._motion.predict(previous)
        find = self._recovery.search(view, running, previous)
        if find is not None:
            view.prediction = self._motion.relocate(view.prediction, find)
        if clock is not None:
            clock.lap("recovery")
        proposals = []
        for c in running:
            p = c.look(view)
            if p is not None:
                proposals.append(p)
            if clock is not None:
                clock.lap(f"look_{c.name}")
        return proposals + ([find] if find else [])

    def _learn(self, view: FrameView, estimate: torch.Tensor, step: LearnStep, running: list[Classifier]) -> bool:
        """The update policy (III.C): below caf-plus's gate, or while the target is lost with
        ``update.pause_when_lost``, nothing is learned; otherwise every classifier learns, then each
        class's classifiers together (:meth:`~caftrack.classifiers.base.Classifier.learn_together`),
        then every refiner, and below tau the sample-trained ones fine-tune."""
        u = self.config.update
        if step.confidence < u.gate or (u.pause_when_lost and self._recovery.lost):
            return False
        updated = False
        for c in running:
            updated = c.learn(view, estimate, step) or updated
        self._learn_together()
        for r in self._refiners:
            r.learn(view, estimate)
        return updated

    def _learn_together(self) -> None:
        """Each class's :meth:`~caftrack.classifiers.base.Classifier.learn_together` over its running
        classifiers, in the order the classes first appear."""
        for cls, members in self._groups:
            cls.learn_together([self._classifiers[i] for i in members])


__all__ = ["CAFTracker", "CAFConfig", "classifier_class", "tracker_name"]
