"""The classifier interface: what every classifier in CAF's fusion implements (paper III.B, Algorithm 1).

CAF is M classifiers, each scoring every particle, fused by Eq. (1)-(5) and (8), each updated
online. :class:`caftrack.tracking.tracker.CAFTracker` runs a list of :class:`Classifier`
objects and knows nothing else about them. A classifier is built once per target, with the
tracker's :class:`~caftrack.tracking.config.CAFConfig`, its random generator (every random
choice draws from it, in the order the classifiers are listed) and what :meth:`Classifier.load`
loaded once per tracker (network weights). Then, on the first frame, :meth:`~Classifier.start`
learns the target; on every later frame:

1. :meth:`~Classifier.look` (optional) runs before the particles are drawn, around the motion
   model's prediction, and may return a :class:`Proposal`: where the target may be (the
   correlation filter's peak, a Siamese network's box). The motion model seeds particles there.
2. :meth:`~Classifier.score` gives every particle a confidence in [0, 1] (a row of Eq. (8)).
3. :meth:`~Classifier.learn` learns from the frame's estimate, when the update policy lets the
   frame be learned from (:class:`LearnStep`).

A :class:`FrameView` carries the frame to every call, and lets classifiers share what several
of them compute (one search window cut for the correlation filter and the colour model, one set
of particle patches for the two auto-encoder classifiers). A :class:`Refiner` changes the
estimate after the fusion (the DSST scale filter).

To add a classifier: one module with a :class:`Classifier` subclass, and one line
``register_classifier("name", "module:Class")`` (:mod:`caftrack.tracking.config`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from ..foundation.boxes import Box
from .search_window import SearchWindow

if TYPE_CHECKING:
    import torch

    from ..tracking.config import CAFConfig


@dataclass(frozen=True)
class Proposal:
    """Where a classifier thinks the target is: ``fraction`` of the particles are drawn around
    ``center`` (image x, y) with translation std ``std`` x sqrt(w h); with ``scale`` (a state
    scale, :mod:`caftrack.tracking.warping`) they take that scale instead of the last estimate's.
    ``score`` is the classifier's own confidence in it (recovery compares finds by it)."""

    center: tuple[float, float]
    fraction: float
    std: float
    scale: float | None = None
    score: float | None = None


class FrameView:
    """One frame as the classifiers see it.

    ``image`` is the ``uint8`` frame, gray ``(H, W)`` or BGR ``(H, W, 3)``; ``number`` its 1-based
    index in the run; ``prediction`` the motion model's predicted state (set before
    :meth:`Classifier.look`; ``None`` on the first frame). :meth:`memo` keeps what classifiers
    share for the lifetime of the frame.
    """

    def __init__(self, image: np.ndarray, number: int = 1):
        self.image = image
        self.number = number
        self.prediction: torch.Tensor | None = None
        self._memo: dict[Any, Any] = {}

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return (int(self.image.shape[0]), int(self.image.shape[1]))

    def has(self, key: Any) -> bool:
        """Whether :meth:`memo` already holds ``key`` in this frame."""
        return key in self._memo

    def memo(self, key: Any, compute: Callable[[], Any]) -> Any:
        """``compute()`` the first time ``key`` is asked for in this frame, the same object after."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    def cut(self, window: SearchWindow) -> np.ndarray:
        """The pixels of ``window`` (computed once per frame and window)."""
        return self.memo(("window", window), lambda: window.cut(self.image))


@dataclass
class LearnStep:
    """What the tracker tells its classifiers when a frame is learned from.

    ``fine_tune``: the max fused confidence of Eq. (8) is below tau (III.C): classifiers trained on
    samples (the auto-encoders) fine-tune now. ``states``: the frame's particles; ``best``: the
    index of the particle the estimate is, or ``None`` if a :class:`Refiner` changed it.
    ``confidence``: the tracker's confidence, the max fused confidence (times the
    ``fusion.gate`` or ``fusion.signal`` classifier's confidence when one is set).
    """

    fine_tune: bool
    states: torch.Tensor
    best: int | None
    confidence: float


class Refiner:
    """Changes the estimate after the fusion (the DSST scale filter; a classifier may bring one as
    its ``refiner``: the Siamese one's box size): built once per target, :meth:`start` on the
    first frame, :meth:`refine` then :meth:`learn` on every later one."""

    def start(self, view: FrameView, box: Box) -> None:
        raise NotImplementedError

    def refine(self, view: FrameView, previous: torch.Tensor, estimate: torch.Tensor,
               particles: torch.Tensor) -> None:
        """Change ``estimate`` (and the ``particles`` with it) in place."""
        raise NotImplementedError

    def learn(self, view: FrameView, estimate: torch.Tensor) -> None:
        raise NotImplementedError


class Classifier:
    """One classifier of the fusion (module docstring). Subclasses implement :meth:`start`,
    :meth:`score` and :meth:`learn`; :meth:`look` and :meth:`load` are optional."""

    #: a :class:`Refiner` of the estimate this classifier brings (started with the classifiers), or None
    refiner: Refiner | None = None
    #: the classifier's confidence that the target is near the prediction, from its last
    #: :meth:`look` (on the scale of its :meth:`redetect` scores; recovery compares the two)
    presence: float = 0.0

    def __init__(self, name: str, config: CAFConfig, generator: torch.Generator, resources: Any = None):
        self.name = name
        self.config = config
        self.generator = generator
        self.resources = resources

    @classmethod
    def settings_in_force(cls, config: CAFConfig) -> dict[str, str]:
        """Settings of ``config`` that this class resolves for the machine at hand (``{key: value}``,
        e.g. a precision "auto"), shown in ``caftrack track``'s summary and in benchmark job
        records; none by default."""
        return {}

    @classmethod
    def load(cls, config: CAFConfig, names: tuple[str, ...]) -> Any:
        """What the classifiers ``names`` of this class need that is loaded once per tracker
        (weights, networks); given to every instance as ``resources``. Bad files raise here."""
        return None

    def start(self, view: FrameView, box: Box) -> None:
        """Learn the target in the first frame: ``box`` is the 0-based ``(x, y, w, h)`` box
        (:func:`caftrack.tracking.warping.box_to_state` gives its affine state)."""
        raise NotImplementedError

    def look(self, view: FrameView) -> Proposal | None:
        """Before the particles are drawn: an optional :class:`Proposal` near ``view.prediction``."""
        return None

    def score(self, view: FrameView, states: torch.Tensor) -> torch.Tensor:
        """``(N,)`` float32 confidences in [0, 1] of the ``(N, 6)`` particle ``states``."""
        raise NotImplementedError

    def redetect(self, view: FrameView, size: tuple[float, float], max_crops: int) -> Proposal | None:
        """Optional: search the whole frame for the target of ``size`` (w, h) when the tracker has
        lost it (:mod:`caftrack.tracking.recovery`), in at most ``max_crops`` crops; the best find
        with its ``score`` (a confidence in [0, 1], on the scale of :attr:`presence`), or ``None``.
        Classifiers that only look near the prediction return None."""
        return None

    def track_find(self, view: FrameView) -> Proposal | None:
        """Optional (``recovery.local_first``): where the classifier's own track, kept apart from
        the fusion's estimate, has the target on this frame, with its ``score`` on the scale of
        :meth:`redetect`'s; recovery tries it before the whole-frame search. None by default."""
        return None

    def learn(self, view: FrameView, estimate: torch.Tensor, step: LearnStep) -> bool:
        """Learn from the estimate of this frame; return whether the model was fine-tuned."""
        raise NotImplementedError

    def report(self, box: Box) -> Box:
        """The box the tracker reports for this frame, given its estimate's ``box``: the same box,
        unless the classifier corrects a box convention of its own (the Siamese one with
        ``siamese.report_calibration``). Only the report: the tracking state keeps the estimate."""
        return box
