"""Every parameter of the CAF tracker: one frozen section per component, the paper's value as default.

:class:`CAFConfig` holds the classifiers to fuse, seed, threads and one section per component.
The tracking loop's sections are declared here; each classifier's (and refiner's) beside its class
and registered with it (:mod:`caftrack.classifiers.catalog`), so this module holds no classifier's
settings:

==================  ======================================  ===========================================
section             class (module)                          what it sets
==================  ======================================  ===========================================
``particles``       :class:`ParticleFilterConfig`           particle count, transition, likelihood (III.C)
``motion``          :class:`MotionConfig`                   caf-plus's motion model (size-relative, velocity)
``fusion``          :class:`FusionConfig`                   Eq. (1)-(5) or fixed weights (III.B), the cascade
``update``          :class:`UpdateConfig`                   tau of the online update (IV.A), caf-plus's gate
``recovery``        :class:`RecoveryConfig`                 caf-plus's recovery after loss
``autoencoder``     ``classifiers/autoencoder/settings.py``  the paper's two classifiers: weights, samples, fine-tuning
``window``          ``classifiers/search_window.py``        the search window the filter and colour model share
``dcf``             ``classifiers/correlation_filter.py``   caf-plus's correlation filter and its seeds
``color``           ``classifiers/color_model.py``          caf-plus's colour histograms
``siamese``         ``classifiers/siamese.py``              caf-plus's Siamese network (NanoTrack v2)
``scale``           ``classifiers/scale_filter.py``         caf-plus's DSST scale filter (a refiner)
==================  ======================================  ===========================================

Each field's comment names its source: a section or equation of Xin, Du, Shi, "Classifier
Adaptive Fusion: Deep Learning for Robust Outdoor Vehicle Visual Tracking", IEEE Access 2019
(``IV.A`` = Section IV.A "Parameter setting"), or, where the paper is silent, the reference
implementation it builds on (DLT: Wang & Yeung, NIPS 2013; IVT: Ross et al., IJCV 2008), the
literature a caf-plus part comes from, or our own choice, marked **gap** with the reason.
docs/deviations.md collects the gaps; docs/caf-plus.md the caf-plus levers.

**Validation happens before anything is allocated.** Every field declares its type and range
(:mod:`caftrack.foundation.settings`); a wrong value raises
:class:`~caftrack.foundation.errors.ConfigError` with one line naming the field; the rules that
span sections are :meth:`CAFConfig.check` (the loop's) and each classifier's
:meth:`~caftrack.classifiers.base.Classifier.check_settings`.

**Variants as data** change settings by dotted key: ``CAFConfig().replace(**{"particles.num_particles":
600})`` (or ``particles__num_particles=600``), ``caf-plus[motion.velocity=0.0]`` in the registry;
the presets are data files (:mod:`caftrack.presets`). The keys of the flat config of caftrack 0.1
(``velocity``, ``dcf_padding``, ...) are refused with the new key in the message (:data:`RENAMED`).
"""

from __future__ import annotations

import numbers
from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping

from .. import presets
from ..classifiers import catalog
from ..classifiers.base import Settings
from ..foundation.errors import ConfigError
from ..foundation.seeds import check_seed
from ..foundation.settings import Section, setting

#: fusion rules: Eq. (1)-(5) (the paper), equal weights 1/M, or the weights given in ``fusion.weights``
FUSION_RULES: tuple[str, ...] = ("adaptive", "average", "fixed")


@dataclass(frozen=True)
class ParticleFilterConfig(Section):
    """The particle filter (III.C, IV.A; :mod:`caftrack.tracking.particle_filter`)."""

    KEY = "particles"
    #: IV.A "sampling particle number was set to 1000". At most 100,000: each particle is a
    #: 32x32 patch per auto-encoder classifier (100,000 particles: about 0.8 GB a frame).
    num_particles: int = setting(1000, 2, 100_000)
    #: std of the zero-mean Gaussian transition (III.C) over the IVT affine parameters
    #: (x px, y px, scale, rotation rad, aspect, skew). Gap: the paper gives no values. DLT's
    #: per-sequence settings use 4 px translation (e.g. car4 [4, 4, .02, 0, .001, 0], car11
    #: [4, 4, .005, 0, .001, 0]); we start from [4, 4, .01, 0, .005, 0]. 8 px tracked fast targets better on
    #: our tuning set (Crossing, Couple, Girl, FaceOcc1, 150 frames each; mean IoU 0.58 -> 0.68),
    #: which holds none of the vehicle sequences we report on. Each value in [0, 1000].
    transition_std: tuple[float, ...] = setting((8.0, 8.0, 0.01, 0.0, 0.005, 0.0), 0.0, 1000.0, kind=tuple,
                                                length=6)
    likelihood_sigma: float = setting(0.001, 0.0, 1000.0, lo_open=True)  # IV.A std of the likelihood, Eq. (9)
    #: Gap: Algorithm 1 says "importance sampling" without a resampling rule; like IVT/DLT we
    #: resample multinomially from the weights of Eq. (11) before propagating each frame.
    resample_every_frame: bool = setting(True)


@dataclass(frozen=True)
class MotionConfig(Section):
    """caf-plus's motion model (:mod:`caftrack.tracking.motion`); all 0 = the paper's random walk."""

    KEY = "motion"
    #: translation std of the transition as a fraction of the target's size sqrt(w h); 0 = use
    #: particles.transition_std's pixels (the paper's fixed random walk)
    relative_translation_std: float = setting(0.0, 0.0, 10.0)
    #: scale and aspect std of the transition as fractions of the current scale / aspect;
    #: 0 = use particles.transition_std's absolute values
    relative_scale_std: float = setting(0.0, 0.0, 1.0)
    relative_aspect_std: float = setting(0.0, 0.0, 1.0)
    #: fraction of the last frame's displacement added to every particle (constant velocity)
    velocity: float = setting(0.0, 0.0, 2.0)
    #: aspect (h/w) kept within [a0 / bound, a0 * bound] of the first frame's a0; 0 = free
    aspect_bound: float = setting(0.0, hi=100.0, zero_or_at_least=1.0)


@dataclass(frozen=True)
class FusionConfig(Section):
    """How the classifiers' confidences are combined (III.B; :mod:`caftrack.tracking.fusion`)."""

    KEY = "fusion"
    #: "adaptive" = Eq. (1)-(5) (III.B); "average" = 1/M each; "fixed" = ``weights`` (one per
    #: classifier; a classifier with weight 0 is not run: caf-gray, caf-gradient)
    rule: str = setting("adaptive", choices=FUSION_RULES)
    weights: tuple[float, ...] = setting((), 0.0, 1e6, kind=tuple)
    top_fraction: float = setting(0.10, 0.0, 1.0, lo_open=True)  # III.B "first 10% particles with maximum confidence"
    #: Gap: Eq. (4) divides by |u_j - u| * sigma_j^2, which is 0 for identical means or
    #: identical particles. Both factors are floored at this epsilon (see fusion.py); at most
    #: 0.01 (a larger floor overrides real spreads of a pixel).
    eps: float = setting(1e-6, 0.0, 1e-2, lo_open=True)
    #: a classifier whose confidence multiplies the fused confidence of Eq. (8) (a product with
    #: one expert: a particle it rejects cannot win whatever the others say); "" = none (the paper)
    gate: str = setting("", kind=str)
    #: a classifier whose confidence multiplies the fused confidence in the tracker's confidence
    #: only (the update gate's and recovery's signal of loss), not in the particles' likelihood:
    #: the gate's loss signal without its vote; "" = none (the paper). Ignored with ``gate`` set
    #: (the gated confidence is already that product)
    signal: str = setting("", kind=str)
    #: the ``signal`` classifier's confidence multiplies the likelihood (a gate) only while the
    #: target is lost (the signal below recovery.threshold for recovery.frames frames): when the
    #: fused estimate has disagreed with the network for that long, the classifiers that learn
    #: online have likely learned the background, and the one that never learns (the Siamese
    #: network, first-frame template) referees until the signal recovers
    gate_while_lost: bool = setting(False)
    #: caf-plus 0.9 (a speed setting, **gap**: the paper scores every particle with every
    #: classifier): a cascade. The classifiers named here (the auto-encoders, whose forward pass
    #: over 300 particles was a third of a frame in float32, 2-core AMD EPYC under AVX2 caps:
    #: docs/profile.md) score only the ``cascade_keep``
    #: particles that the other classifiers' fused confidence (Eq. 1-5 and 8 over them alone) ranks
    #: best; every other particle gets confidence 0 from them. () = every classifier scores every
    #: particle (the paper). At least Eq. (1)-(2)'s top_fraction x N particles are scored. Names
    #: that are not among ``classifiers`` are left aside (``caf-plus[classifiers=(gray,dcf,siamese)]``
    #: cascades the gray network only); when every running classifier is named, none ranks, and every
    #: particle is scored.
    cascade: tuple[str, ...] = setting((), kind=tuple, items=str)
    cascade_keep: int = setting(0, 0, 100_000)

    def check(self) -> None:
        if self.cascade and self.cascade_keep < 2:
            raise ConfigError("fusion.cascade needs fusion.cascade_keep >= 2 particles to score")
        if len(set(self.cascade)) != len(self.cascade):
            raise ConfigError(f"fusion.cascade names a classifier twice: {self.cascade}")
        if self.gate_while_lost and not self.signal:
            raise ConfigError("fusion.gate_while_lost needs fusion.signal (the classifier that gates)")
        if self.rule == "fixed" and not sum(self.weights) > 0:
            raise ConfigError("fusion.rule=fixed needs fusion.weights, one per classifier, not all 0")
        if self.rule != "fixed" and self.weights:
            raise ConfigError(f"fusion.weights are for fusion.rule=fixed, not {self.rule}")


@dataclass(frozen=True)
class UpdateConfig(Section):
    """When the classifiers learn (III.C, IV.A)."""

    KEY = "update"
    #: IV.A "confidence threshold was set to 0.8" (tau): below it the sample-trained classifiers
    #: (the auto-encoders) are fine-tuned
    threshold: float = setting(0.8, 0.0, 1.0)
    #: caf-plus's update gate: below this max fused confidence the frame is not learned from at
    #: all (no new positive, no fine-tuning, no filter / histogram / scale update), so an occluder
    #: is not learned as the target; 0 = learn from every frame (the paper)
    gate: float = setting(0.0, 0.0, 1.0)
    #: caf-plus: nothing is learned while the target is lost (the fused confidence below
    #: recovery.threshold for recovery.frames frames: occluded, out of view or off with a distractor)
    pause_when_lost: bool = setting(False)

@dataclass(frozen=True)
class RecoveryConfig(Section):
    """Recovery after loss (:mod:`caftrack.tracking.recovery`): when the tracker's confidence stays
    below ``threshold`` for ``frames`` frames, the classifiers that can search the whole frame
    (the Siamese one) do, and the prediction moves to the best find above ``min_score``."""

    KEY = "recovery"
    enabled: bool = setting(False)
    threshold: float = setting(0.3, 0.0, 1.0)
    frames: int = setting(5, 1, 10_000)
    #: a find is taken if its score (the finding classifier's confidence there) is at least this
    min_score: float = setting(0.5, 0.0, 1.0)
    #: ... and at least gain x that classifier's confidence at the current prediction (its
    #: ``presence``): a far place must look clearly more like the target than the near one
    gain: float = setting(1.0, 1.0, 100.0)
    #: share of the particles drawn around a find
    fraction: float = setting(0.5, 0.0, 1.0)
    #: most search crops per frame-wide search (larger crops when the frame needs more)
    max_crops: int = setting(16, 1, 256)
    #: the whole-frame search runs on every ``every``-th lost frame (the first lost frame, then
    #: every ``every`` frames): its cost divided by ``every``, a find at most ``every - 1`` frames late
    every: int = setting(1, 1, 1000)
    #: local before global (DaSiamRPN's long-term order): while lost, a classifier's own track
    #: (:meth:`~caftrack.classifiers.base.Classifier.track_find`; the Siamese one's is NanoTrack
    #: itself, run beside the fusion from the first frame with its own cosine window) is asked
    #: first; once its find is taken, a whole-frame find must also score ``gain`` x the track's
    local_first: bool = setting(False)
    #: the own track's find is taken when its score is at least this (neither ``min_score`` nor the
    #: gain over the presence applies: the track is continuous from the first frame, not a far
    #: place); None: the whole-frame search's rules
    local_score: float | None = setting(None, 0.0, 1.0, kind=float)
    #: while lost, the classifiers that can (:meth:`~caftrack.classifiers.base.Classifier.search_at`:
    #: the Siamese one) also search the place where the target was last seen (the last estimate
    #: whose confidence was at or above ``threshold``) at the size it had there, with no
    #: enlargement; its find is held to the whole-frame find's rules. An occluded target often
    #: comes back where it went behind the occluder, and the whole-frame search enlarges its crops
    #: to cover a large frame (a 20 x 23 px car in a 1024 x 540 frame is searched at 2.4 times its size)
    last_seen: bool = setting(False)
    #: caf-plus 0.10 (issue 31, "target absent" as an answer): the tracker answers
    #: ``TrackResult.present = False`` on a frame whose confidence (the loss signal: the max fused
    #: confidence, times the ``fusion.signal`` classifier's) is below this, True elsewhere; it
    #: still reports a box (its estimate) on every frame. None = no answer (``present`` is None:
    #: the box is the answer on every frame, the paper). Calibrated on sequences with the target
    #: cut out for a stretch (docs/absence.md)
    absent_below: float | None = setting(None, 0.0, 1.0, kind=float)


#: the tracking loop's sections (the classifiers' come from :mod:`caftrack.classifiers.catalog`)
LOOP_SECTIONS: tuple[type[Section], ...] = (ParticleFilterConfig, MotionConfig, FusionConfig, UpdateConfig,
                                            RecoveryConfig)


catalog.reserve_loop_sections(c.KEY for c in LOOP_SECTIONS)


def section_classes() -> dict[str, type[Section]]:
    """Every section a :class:`CAFConfig` holds now, key -> class: the loop's, then the registered
    classifiers' and refiners' (a classifier registered later adds its own)."""
    # no registered key is a loop key: reserve_loop_sections and register_classifier refuse it
    return {**{c.KEY: c for c in LOOP_SECTIONS}, **catalog.section_classes()}


#: the top-level keys besides the sections
_TOP_LEVEL: tuple[str, ...] = ("classifiers", "seed", "threads")


class CAFConfig:
    """The CAF tracker's settings: the classifiers to fuse, one section per component, seed and threads.

    ``CAFConfig()`` is the paper's tracker (``caf``); :meth:`plus` the ``caf-plus`` preset.
    ``CAFConfig(classifiers=..., seed=..., threads=..., <section>=<Section or dict>)``; a section
    is read as an attribute (``cfg.siamese.box_size``). Immutable and compared by value.
    """

    def __init__(self, classifiers: tuple[str, ...] | list[str] = ("gray", "gradient"), seed: int = 0,
                 threads: int | None = None, **sections: Any) -> None:
        known = section_classes()
        unknown = sorted(set(sections) - set(known))
        if unknown:
            raise ConfigError(f"unknown parameter {unknown[0]}; top-level: {', '.join(_TOP_LEVEL)}; "
                              f"sections: {', '.join(known)}")
        #: classifiers fused by Eq. (1)-(5), (8) (M = len), registered names. The paper: the two
        #: auto-encoder classifiers, gray and gradient.
        names = classifiers
        if not isinstance(names, (tuple, list)) or not names or not all(isinstance(n, str) for n in names):
            raise ConfigError(f"classifiers takes a tuple of classifier names, got {names!r}")
        registered = catalog.CLASSIFIERS
        if any(n not in registered for n in names) or len(set(names)) != len(names):
            raise ConfigError(f"classifiers must be distinct names of {', '.join(registered)}; got {tuple(names)!r}")
        values: dict[str, Section] = {}
        for key, cls in known.items():
            value = sections.get(key, None)
            if value is None:
                value = cls()
            elif isinstance(value, dict):
                value = cls().replace(**value)  # an unknown key: one line naming it
            if not isinstance(value, cls):
                raise ConfigError(f"{key} takes a {cls.__name__} (or dotted keys such as {key}."
                                  f"{fields(cls)[0].name}=...), got {value!r}")
            values[key] = value
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
            raise ConfigError(f"seed takes an int, got {seed!r}")
        check_seed(int(seed))
        if threads is not None:
            if isinstance(threads, bool) or not isinstance(threads, numbers.Integral) or not 1 <= threads <= 1024:
                raise ConfigError(f"threads must be an int in [1, 1024] or None, got {threads!r}")
            threads = int(threads)
        object.__setattr__(self, "classifiers", tuple(names))
        object.__setattr__(self, "seed", int(seed))  # every random choice (particles, negatives) draws from it
        object.__setattr__(self, "threads", threads)  # torch intra-op threads; None = leave torch's default
        object.__setattr__(self, "_sections", values)
        self.check()

    classifiers: tuple[str, ...]
    seed: int
    threads: int | None

    def __getattr__(self, key: str) -> Any:
        sections = self.__dict__.get("_sections", {})
        if key in sections:
            return sections[key]
        raise AttributeError(f"CAFConfig has no section {key!r} (sections: {', '.join(sections)})")

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"a CAFConfig is immutable: use .replace({key}=...)")

    def _key(self) -> tuple:
        return (self.classifiers, self.seed, self.threads, tuple(sorted(self._sections.items())))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, CAFConfig) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v!r}" for k, v in self._sections.items())
        return f"CAFConfig(classifiers={self.classifiers!r}, seed={self.seed}, threads={self.threads}, {inner})"

    @property
    def sections(self) -> Mapping[str, Section]:
        """Every section, key -> value."""
        return dict(self._sections)

    def check(self) -> None:
        """The rules that span sections: the loop's here, each registered classifier's in its
        :meth:`~caftrack.classifiers.base.Classifier.check_settings`."""
        m = len(self.classifiers)
        f = self.fusion
        for key in ("gate", "signal"):
            name = getattr(f, key)
            if name and name not in self.classifiers:
                raise ConfigError(f"fusion.{key} {name!r} is not one of the classifiers {self.classifiers}")
        if f.rule == "fixed" and len(f.weights) != m:
            raise ConfigError(f"fusion.weights takes one weight per classifier ({m}), got {len(f.weights)}")
        n_top = f.top_fraction * self.particles.num_particles
        if round(n_top) < 2:
            raise ConfigError(f"fusion.top_fraction x particles.num_particles must be at least 2 particles "
                              f"(Eq. 2 divides by n - 1), got {n_top:g}")
        if f.cascade:
            for name in f.cascade:
                if name not in catalog.CLASSIFIERS:
                    raise ConfigError(f"fusion.cascade names {name!r}, not a classifier "
                                      f"({', '.join(catalog.CLASSIFIERS)})")
            if f.rule != "adaptive" and set(f.cascade) & set(self.classifiers):
                raise ConfigError("fusion.cascade ranks particles by Eq. (1)-(5): it needs fusion.rule=adaptive")
        seeded = 0.0
        for name, cls in catalog.CLASSIFIERS.items():
            view = self.settings_for(cls)
            cls.check_settings(name, view, self.classifiers)
            if name in self.classifiers:
                seeded += cls.seed_fraction(view)
        if seeded > 1:
            raise ConfigError(f"the classifiers' seed fractions (dcf.seed_fraction, siamese.seed_fraction, ...) "
                              f"must add up to at most 1, got {seeded:g}")

    def settings_for(self, owner: Any) -> Settings:
        """What a classifier or refiner class ``owner`` is handed: its ``sections`` and the loop's
        sections it names in ``shared``, nothing else (:class:`~caftrack.classifiers.base.Settings`)."""
        keys = [s.KEY for s in owner.sections] + list(getattr(owner, "shared", ()))
        missing = [k for k in keys if k not in self._sections]
        if missing:
            raise ConfigError(f"{getattr(owner, '__name__', owner)} names settings section {missing[0]!r}, which no "
                              f"config has (sections: {', '.join(self._sections)})")
        return Settings({k: self._sections[k] for k in keys})

    def replace(self, **changes: Any) -> "CAFConfig":
        """A copy with ``changes`` applied and validated. Keys are top-level (``seed``,
        ``classifiers``, ``threads``, a whole section) or ``section.field`` (``**{"motion.velocity": 0.0}``,
        or as a keyword ``motion__velocity=0.0``); an unknown key raises :class:`ConfigError`, a key
        of caftrack 0.1's flat config names its new key."""
        known = section_classes()
        top: dict[str, Any] = {}
        nested: dict[str, dict[str, Any]] = {}
        for key, value in changes.items():
            section, dot, name = key.replace("__", ".", 1).partition(".")
            if dot:
                if section not in known:
                    raise ConfigError(f"unknown parameter {key}: no section {section!r}; "
                                      f"sections: {', '.join(known)}")
                nested.setdefault(section, {})[name] = value
            elif key in RENAMED:
                raise ConfigError(f"parameter {key} is now {RENAMED[key]} (caftrack 0.2 groups the settings by "
                                  f"component; docs/caf-plus.md 'Variant keys')")
            elif key in _TOP_LEVEL or key in known:
                top[key] = value
            else:
                raise ConfigError(f"unknown parameter {key}; top-level: {', '.join(_TOP_LEVEL)}; "
                                  f"sections: {', '.join(known)} (keys such as motion.velocity)")
        values: dict[str, Any] = {"classifiers": self.classifiers, "seed": self.seed, "threads": self.threads,
                                  **{k: v for k, v in self._sections.items() if k in known}}
        values.update(top)
        for section, items in nested.items():
            base = values.get(section)
            if isinstance(base, dict):  # a whole section as a dict, then dotted keys on top of it
                base = known[section]().replace(**base)
            elif not isinstance(base, known[section]):
                base = self._sections.get(section) or known[section]()
            values[section] = base.replace(**items)
        return CAFConfig(**values)

    def value(self, key: str) -> Any:
        """The value of a top-level or dotted key (``"motion.velocity"``)."""
        section, dot, name = key.partition(".")
        return getattr(getattr(self, section), name) if dot else getattr(self, key)

    @classmethod
    def plus(cls, **changes: Any) -> "CAFConfig":
        """The ``caf-plus`` preset (``presets/caf-plus.toml``), with ``changes`` applied."""
        return cls.preset("caf-plus", **changes)

    @classmethod
    def preset(cls, name: str, **changes: Any) -> "CAFConfig":
        """Preset ``name`` (a file of :mod:`caftrack.presets`), with ``changes`` applied."""
        return cls().replace(**{**presets.settings(name), **changes})

    def to_dict(self) -> dict:
        """Every setting as plain data: ``classifiers``, each section as a dict, ``seed``, ``threads``."""
        return {"classifiers": self.classifiers, **{k: asdict(v) for k, v in self._sections.items()},
                "seed": self.seed, "threads": self.threads}


def field_names() -> tuple[str, ...]:
    """Every settable key: ``classifiers``, each ``section.field``, ``seed`` and ``threads``."""
    keys = ["classifiers"]
    for key, cls in section_classes().items():
        keys += [f"{key}.{f.name}" for f in fields(cls)]
    return (*keys, "seed", "threads")


#: the flat keys of caftrack 0.1's CAFConfig and where they are now (old results folders named
#: ``caf-plus[velocity=0.0]`` correspond to ``caf-plus[motion.velocity=0.0]``)
RENAMED: dict[str, str] = {
    "num_particles": "particles.num_particles", "transition_std": "particles.transition_std",
    "likelihood_sigma": "particles.likelihood_sigma", "resample_every_frame": "particles.resample_every_frame",
    "fusion_eps": "fusion.eps", "top_fraction": "fusion.top_fraction",
    "update_threshold": "update.threshold", "update_gate": "update.gate",
    "num_positives": "autoencoder.num_positives", "num_negatives": "autoencoder.num_negatives",
    "update_iterations": "autoencoder.iterations", "update_learning_rate": "autoencoder.learning_rate",
    "update_weight_decay": "autoencoder.weight_decay", "negative_spread": "autoencoder.negative_spread",
    "negative_min_shift": "autoencoder.negative_min_shift", "negative_scale_std": "autoencoder.negative_scale_std",
    "init_positives": "autoencoder.init_positives", "init_negatives": "autoencoder.init_negatives",
    "init_iterations": "autoencoder.init_iterations", "init_learning_rate": "autoencoder.init_learning_rate",
    "keep_first_positives": "autoencoder.keep_first_positives", "precision": "autoencoder.precision",
    "weights": "autoencoder.weights", "patch_size": "(fixed at 32: the encoders take 1024 inputs)",
    "relative_translation_std": "motion.relative_translation_std",
    "relative_scale_std": "motion.relative_scale_std", "relative_aspect_std": "motion.relative_aspect_std",
    "velocity": "motion.velocity", "aspect_bound": "motion.aspect_bound",
    "seed_fraction": "dcf.seed_fraction", "seed_std": "dcf.seed_std",
    "scale_filter": "scale.enabled", "scale_count": "scale.count", "scale_step": "scale.step",
    "scale_learning_rate": "scale.learning_rate",
    "dcf_padding": "window.padding", "dcf_cell": "window.cell", "dcf_template_area": "window.template_area",
    "dcf_lambda": "dcf.lam", "dcf_sigma_factor": "dcf.sigma_factor", "dcf_learning_rate": "dcf.learning_rate",
    "color_learning_rate": "color.learning_rate", "color_inner": "color.inner",
}


__all__ = ["CAFConfig", "field_names", "section_classes", "RENAMED"]
