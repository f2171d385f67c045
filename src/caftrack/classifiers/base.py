"""The classifier interface: what every classifier in CAF's fusion implements (paper III.B, Algorithm 1).

CAF is M classifiers, each scoring every particle, fused by Eq. (1)-(5) and (8), each updated
online. :class:`caftrack.tracking.tracker.CAFTracker` runs a list of :class:`Classifier`
objects and knows nothing else about them. A classifier is built once per target, with its
:class:`Settings` (its own sections and the tracker's sections it names in :attr:`Classifier.shared`,
nothing else), the tracker's random generator (every random choice draws from it, in the order
the classifiers are listed) and what :meth:`Classifier.load` loaded once per tracker (network
weights). Then, on the first frame, :meth:`~Classifier.start` learns the target; on every later frame:

1. :meth:`~Classifier.look` (optional) runs before the particles are drawn, around the motion
   model's prediction, and may return a :class:`Proposal`: where the target may be (the
   correlation filter's peak, a Siamese network's box). The motion model seeds particles there.
2. :meth:`~Classifier.score` gives every particle a confidence in [0, 1] (a row of Eq. (8)).
3. :meth:`~Classifier.learn` learns from the frame's estimate, when the update policy lets the
   frame be learned from (:class:`LearnStep`);
4. :meth:`~Classifier.learn_together`, once per class after all of its classifiers have started
   or learned: what they learn as a group (the two auto-encoders' fine-tunings in one batch).

A :class:`FrameView` carries the frame to every call, and lets classifiers share what several
of them compute (one search window cut for the correlation filter and the colour model, one set
of particle patches for the two auto-encoder classifiers). A :class:`Refiner` changes the
estimate after the fusion (the DSST scale filter).

To add a classifier: one module with a :class:`Classifier` subclass whose settings section (a
:class:`~caftrack.foundation.settings.Section`) sits beside it in :attr:`Classifier.sections`, and
one call ``register_classifier("name", TheClass)``; ``CAFConfig`` then takes ``name`` in
``classifiers`` and the section's keys (``caf-plus[classifiers=(...,name),mysection.x=1]``).
:mod:`caftrack.classifiers.catalog` registers the built-in ones.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from ..foundation.boxes import Box
from ..foundation.errors import ConfigError
from ..foundation.settings import Section
from .search_window import SearchWindow

if TYPE_CHECKING:
    import torch


class Settings:
    """The settings sections a classifier or refiner is handed, by key (``settings.siamese``,
    ``settings.recovery``): its own :attr:`Classifier.sections` and the tracker's sections it names
    in :attr:`Classifier.shared`. Any other section raises :class:`AttributeError`."""

    def __init__(self, sections: Mapping[str, Section]):
        object.__setattr__(self, "_sections", dict(sections))
        self.__dict__.update(sections)  # plain attribute reads on the per-frame path

    def __getattr__(self, key: str) -> Any:
        sections = self.__dict__.get("_sections", {})
        if key.startswith("__") or key not in sections:  # dunders: copy and pickle find none here
            raise AttributeError(f"settings section {key!r} was not handed to this classifier (its sections: "
                                 f"{', '.join(sections)}; name it in `shared`)")
        return sections[key]

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError("a classifier's settings are read-only")

    def keys(self) -> tuple[str, ...]:
        return tuple(self.__dict__["_sections"])


@dataclass(frozen=True)
class Proposal:
    """Where a classifier thinks the target is: ``fraction`` of the particles are drawn around
    ``center`` (image x, y) with translation std ``std`` x sqrt(w h); with ``scale`` (a state
    scale, :mod:`caftrack.patches.warping`) they take that scale instead of the last estimate's.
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

    #: the settings sections this classifier declares (the first its own; two classifiers may
    #: share one, as the correlation filter and the colour model share ``window``)
    sections: tuple[type[Section], ...] = ()
    #: keys of the tracker loop's sections it reads too (``recovery``, ``motion``, ...)
    shared: tuple[str, ...] = ()

    #: a :class:`Refiner` of the estimate this classifier brings (started with the classifiers), or None
    refiner: Refiner | None = None
    #: the classifier's confidence that the target is near the prediction, from its last
    #: :meth:`look` (on the scale of its :meth:`redetect` scores; recovery compares the two)
    presence: float = 0.0

    def __init__(self, name: str, config: Settings, generator: torch.Generator, resources: Any = None):
        self.name = name
        #: the sections handed to it (:class:`Settings`), e.g. ``self.config.siamese.seed_std``
        self.config = config
        self.generator = generator
        self.resources = resources

    @classmethod
    def check_settings(cls, name: str, settings: Settings, classifiers: tuple[str, ...]) -> None:
        """Rules between this classifier's settings and the others' it reads (``name``: its
        registered name; ``classifiers``: the tracker's fused classifiers, which may not include it):
        raise :class:`~caftrack.foundation.errors.ConfigError` with one line. Called whenever a
        ``CAFConfig`` is made; none by default."""

    @classmethod
    def seed_fraction(cls, settings: Settings) -> float:
        """The share of the particles its :meth:`look` seeds (the tracker checks that the fused
        classifiers' shares add up to at most 1); 0 by default."""
        return 0.0

    @classmethod
    def learn_together(cls, members: list["Classifier"]) -> None:
        """After every classifier of this class has started (first frame) or learned (a frame
        learned from): what ``members`` (this class's running classifiers, in the tracker's order)
        learn as a group. The auto-encoders run their queued fine-tunings in one batched pass
        (``autoencoder.tune_solver = "joint"``); nothing by default."""

    @classmethod
    def settings_in_force(cls, config: Settings) -> dict[str, str]:
        """Settings of ``config`` that this class resolves for the machine at hand (``{key: value}``,
        e.g. a precision "auto"), shown in ``caftrack track``'s summary and in benchmark job
        records; none by default."""
        return {}

    @classmethod
    def load(cls, config: Settings, names: tuple[str, ...]) -> Any:
        """What the classifiers ``names`` of this class need that is loaded once per tracker
        (weights, networks); given to every instance as ``resources``. Bad files raise here."""
        return None

    def start(self, view: FrameView, box: Box) -> None:
        """Learn the target in the first frame: ``box`` is the 0-based ``(x, y, w, h)`` box
        (:func:`caftrack.patches.warping.box_to_state` gives its affine state)."""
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

    def search_at(self, view: FrameView, center: tuple[float, float], size: tuple[float, float]) -> Proposal | None:
        """Optional (``recovery.last_seen``): one search for the target of ``size`` (w, h) around
        ``center`` (0-based pixels), at that size; its best find with its ``score`` on the scale of
        :meth:`redetect`'s, or ``None``. None by default."""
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


#: the classifiers a tracker can fuse: name -> the :class:`Classifier` subclass
CLASSIFIERS: dict[str, type[Classifier]] = {}
#: the refiners of the estimate the tracker builds for every target (``build`` says whether):
#: name -> a class with ``sections`` and ``build(settings)``
REFINERS: dict[str, Any] = {}


def _resolve(target: Any, base: type | None, what: str) -> Any:
    if isinstance(target, str):
        module, _, attr = target.partition(":")
        try:
            target = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise ConfigError(f"{what} {target!r} cannot be imported: {exc}") from None
    if not isinstance(target, type) or (base is not None and not issubclass(target, base)):
        raise ConfigError(f"{what} {target!r} is not a {base.__name__ if base else 'class'} subclass")
    for section in getattr(target, "sections", ()):
        if not (isinstance(section, type) and issubclass(section, Section) and section.KEY):
            raise ConfigError(f"{what} {target.__name__}: its sections must be Section classes with a KEY")
    return target


#: the section keys of the tracking loop (``particles``, ``motion``, ``fusion``, ``update``,
#: ``recovery``), reserved by :mod:`caftrack.tracking.config` when it is imported: a classifier may
#: read them (``shared``) but not declare them
LOOP_KEYS: set[str] = set()


def reserve_loop_sections(keys) -> None:
    """Record the tracking loop's section keys (:data:`LOOP_KEYS`); called by the tracking config
    once it has imported the built-in classifiers, whose registrations are checked now against them
    (a registration made before this is checked here, one made after in :func:`_register`)."""
    LOOP_KEYS.update(keys)
    for name, owner in (*CLASSIFIERS.items(), *REFINERS.items()):
        _check_keys(name, owner)


def _check_keys(name: str, target: Any) -> None:
    """:class:`ConfigError` if ``target`` declares a loop section's key or names a ``shared`` key
    that is neither a loop section nor a registered one."""
    own = [s.KEY for s in getattr(target, "sections", ())]
    taken = [k for k in own if k in LOOP_KEYS]
    if taken:
        raise ConfigError(f"{name!r} declares settings section {taken[0]!r}, a section of the tracking loop")
    declared = {s.KEY for owner in (*CLASSIFIERS.values(), *REFINERS.values()) for s in owner.sections} | set(own)
    unknown = [k for k in getattr(target, "shared", ()) if k not in LOOP_KEYS | declared]
    if unknown:
        raise ConfigError(f"{name!r} names shared section {unknown[0]!r}; sections: "
                          f"{', '.join(sorted(LOOP_KEYS | declared))}")


def _register(table: dict[str, Any], name: str, target: Any) -> None:
    """Put ``target`` in ``table`` as ``name`` if its sections and ``shared`` keys fit with every
    other registered class's and the loop's; else :class:`ConfigError` and nothing registered."""
    if LOOP_KEYS:
        _check_keys(name, target)
    previous = table.get(name)
    table[name] = target
    try:
        section_classes()
    except ConfigError:
        if previous is None:
            del table[name]
        else:
            table[name] = previous
        raise


def register_classifier(name: str, target: type[Classifier] | str) -> None:
    """Make classifier ``name`` available to ``CAFConfig.classifiers``: ``target`` is the
    :class:`Classifier` subclass (or ``"module:Class"``); its :attr:`~Classifier.sections` become
    settings sections of every ``CAFConfig`` made from now on. A section key another class
    declares differently, a loop section's key, or a ``shared`` key that names no section raises
    :class:`ConfigError` and registers nothing."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ConfigError(f"a classifier name must be an identifier, got {name!r}")
    _register(CLASSIFIERS, name, _resolve(target, Classifier, f"classifier {name!r}"))


def register_refiner(name: str, target: Any) -> None:
    """Make refiner ``name`` part of every tracker: ``target`` has ``sections`` and a
    ``build(settings)`` classmethod returning a :class:`Refiner` or None (off); checked as
    :func:`register_classifier`'s."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ConfigError(f"a refiner name must be an identifier, got {name!r}")
    _register(REFINERS, name, _resolve(target, None, f"refiner {name!r}"))


def section_classes() -> dict[str, type[Section]]:
    """Every registered classifier's and refiner's sections, key -> class, in registration order
    (one class per key: two classes declaring one key must declare the same class)."""
    out: dict[str, type[Section]] = {}
    for owner in (*CLASSIFIERS.values(), *REFINERS.values()):
        for section in owner.sections:
            if out.setdefault(section.KEY, section) is not section:
                raise ConfigError(f"two classes declare settings section {section.KEY!r}: "
                                  f"{out[section.KEY].__name__} and {section.__name__}")
    return out

