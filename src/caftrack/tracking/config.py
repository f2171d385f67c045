"""Every parameter of the CAF tracker: one frozen dataclass per component, the paper's value as default.

:class:`CAFConfig` holds the classifiers to fuse and one section per component, each a frozen
dataclass with its own settings:

==================  ===============================  ==================================================
section             class                            what it sets
==================  ===============================  ==================================================
``particles``       :class:`ParticleFilterConfig`    particle count, transition, likelihood (III.C)
``motion``          :class:`MotionConfig`            caf-plus's motion model (size-relative, velocity)
``fusion``          :class:`FusionConfig`            Eq. (1)-(5) or fixed weights (III.B)
``update``          :class:`UpdateConfig`            tau of the online update (IV.A), caf-plus's gate
``autoencoder``     :class:`AutoencoderConfig`       the paper's two classifiers: weights, samples, fine-tuning
``window``          :class:`WindowConfig`            the search window the filter and colour model share
``dcf``             :class:`CorrelationFilterConfig`  caf-plus's correlation filter and its seeds
``color``           :class:`ColorConfig`             caf-plus's colour histograms
``scale``           :class:`ScaleConfig`             caf-plus's DSST scale filter
==================  ===============================  ==================================================

Each field's comment names its source: a section or equation of Xin, Du, Shi, "Classifier
Adaptive Fusion: Deep Learning for Robust Outdoor Vehicle Visual Tracking", IEEE Access 2019
(``IV.A`` = Section IV.A "Parameter setting"), or, where the paper is silent, the reference
implementation it builds on (DLT: Wang & Yeung, NIPS 2013; IVT: Ross et al., IJCV 2008), the
literature a caf-plus part comes from, or our own choice, marked **gap** with the reason.
docs/deviations.md collects the gaps; docs/caf-plus.md the caf-plus levers.

**Validation happens here, in one place, before anything is allocated.** Every field declares
its type and range (:func:`setting`); creating or changing a section coerces and checks every
value and raises :class:`~caftrack.foundation.errors.ConfigError` with one line naming the
field, and :meth:`CAFConfig.check` adds the rules that span sections.

**Variants as data** change settings by dotted key: ``CAFConfig().replace(**{"particles.num_particles":
600})`` (or ``particles__num_particles=600``), ``caf-plus[motion.velocity=0.0]`` in the registry.
The keys of the flat config of caftrack 0.1 (``velocity``, ``dcf_padding``, ...) are refused
with the new key in the message (:data:`RENAMED`).

**Classifiers** are named in :data:`CLASSIFIERS` (name -> the class implementing
:class:`caftrack.classifiers.base.Classifier`, as ``"module:Class"``); :func:`register_classifier`
adds one.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import MISSING, Field, asdict, dataclass, field, fields, replace
from typing import Any, Literal, Mapping

from ..foundation.errors import ConfigError
from ..foundation.seeds import check_seed

Precision = Literal["float32", "bfloat16"]
#: the precisions of the classifiers' matrix products (and of training, ``TrainConfig.precision``)
PRECISIONS: tuple[str, ...] = ("float32", "bfloat16")
#: the tracker's precisions: those, or "auto" = bfloat16 where the CPU multiplies it in hardware
#: (AVX-512-BF16, AMX) and float32 elsewhere (:func:`caftrack.foundation.cpu.resolve_precision`)
TRACK_PRECISIONS: tuple[str, ...] = (*PRECISIONS, "auto")
#: how the auto-encoders' fine-tuning steps (``autoencoder.tune_solver``): every layer through
#: autograd, the first trained layer through the samples' Gram matrix, or that with the layers
#: above backpropagated by hand and both networks in one batch
TUNE_SOLVERS: tuple[str, ...] = ("autograd", "gram", "joint")
#: fusion rules: Eq. (1)-(5) (the paper), equal weights 1/M, or the weights given in ``fusion.weights``
FUSION_RULES: tuple[str, ...] = ("adaptive", "average", "fixed")

#: the classifiers a tracker can fuse, name -> ``"module:Class"`` implementing
#: :class:`caftrack.classifiers.base.Classifier` (imported when a tracker is built)
CLASSIFIERS: dict[str, str] = {
    # the paper's two auto-encoder classifiers (III.B)
    "gray": "caftrack.classifiers.autoencoder.classifier:AutoencoderClassifier",
    "gradient": "caftrack.classifiers.autoencoder.classifier:AutoencoderClassifier",
    # caf-plus's correlation filter and colour model (docs/caf-plus.md)
    "dcf": "caftrack.classifiers.correlation_filter:CorrelationFilterClassifier",
    "color": "caftrack.classifiers.color_model:ColorClassifier",
    # caf-plus's learned Siamese classifier (NanoTrack v2)
    "siamese": "caftrack.classifiers.siamese:SiameseClassifier",
}


def register_classifier(name: str, target: Any) -> None:
    """Make classifier ``name`` available to ``CAFConfig.classifiers``: ``target`` is the class (or
    ``"module:Class"``) implementing :class:`caftrack.classifiers.base.Classifier`."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ConfigError(f"a classifier name must be an identifier, got {name!r}")
    CLASSIFIERS[name] = target


def setting(default: Any, lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
            kind: type | None = None, choices: tuple[str, ...] | None = None, length: int | None = None,
            zero_or_at_least: float | None = None, items: type = float) -> Any:
    """A settings field: its default, its type (``kind``; default: the default's type) and its
    range: ``[lo, hi]`` (``lo_open``: ``(lo, hi]``), one of ``choices``, a tuple of ``length``
    values each in the range (numbers, or with ``items=str`` names), or ``zero_or_at_least``: 0 or
    at least that value."""
    meta = {"lo": lo, "hi": hi, "lo_open": lo_open, "kind": kind, "choices": choices, "length": length,
            "zero_or_at_least": zero_or_at_least, "items": items}
    return field(default=default, metadata=meta)


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


def _check_number(where: str, value: Any, kind: type, meta: Mapping[str, Any]) -> Any:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{where} takes {_article(kind.__name__)} {kind.__name__}, got {value!r}")
    if kind is int:
        if not isinstance(value, numbers.Integral):
            raise ConfigError(f"{where} takes an int, got {value!r}")
        value = int(value)
    else:
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{where} must be finite, got {value!r}")
    lo, hi, z = meta["lo"], meta["hi"], meta["zero_or_at_least"]
    if z is not None:
        if value != 0 and not z <= value <= (hi if hi is not None else math.inf):
            raise ConfigError(f"{where} must be 0 (off) or in [{z:g}, {hi:g}], got {value!r}")
        return value
    below = lo is not None and (value <= lo if meta["lo_open"] else value < lo)
    if below or (hi is not None and value > hi):
        left = "(" if meta["lo_open"] else "["
        raise ConfigError(f"{where} must be in {left}{lo:g}, {hi:g}], got {value!r}")
    return value


def _coerce(section: str, f: Field, value: Any) -> Any:
    """``value`` of field ``f`` of ``section``, coerced to its type and checked against its range."""
    meta = f.metadata
    where = f"{section}.{f.name}" if section else f.name
    default = f.default if f.default is not MISSING else None
    kind = meta.get("kind") or type(default)
    if value is None and default is None:
        return None
    if meta.get("choices") is not None:
        if value not in meta["choices"]:
            raise ConfigError(f"{where} must be one of {', '.join(meta['choices'])}; got {value!r}")
        return str(value)
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} takes true or false, got {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} takes a string, got {value!r}")
        return value
    if kind is tuple:
        if not isinstance(value, (tuple, list)):
            raise ConfigError(f"{where} takes a tuple, got {value!r}")
        if meta.get("length") is not None and len(value) != meta["length"]:
            raise ConfigError(f"{where} takes {meta['length']} values, got {len(value)}")
        if meta.get("items") is str:
            for i, v in enumerate(value):
                if not isinstance(v, str):
                    raise ConfigError(f"{where}[{i}] takes a name, got {v!r}")
            return tuple(value)
        return tuple(_check_number(f"{where}[{i}]", v, float, meta) for i, v in enumerate(value))
    return _check_number(where, value, kind, meta)


@dataclass(frozen=True)
class Section:
    """Base of every settings dataclass: every value is coerced and range-checked on creation."""

    #: the section's key in :class:`CAFConfig` (error messages, dotted keys)
    KEY = ""

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _coerce(self.KEY, f, getattr(self, f.name)))
        self.check()

    def check(self) -> None:
        """Rules between this section's fields (after each field's own range)."""

    def replace(self, **changes: Any):
        """A copy with ``changes`` applied (validated); an unknown name raises :class:`ConfigError`."""
        names = [f.name for f in fields(self)]
        unknown = sorted(set(changes) - set(names))
        if unknown:
            where = f"{self.KEY}." if self.KEY else ""
            raise ConfigError(f"unknown parameter {where}{unknown[0]}; valid: {', '.join(where + n for n in names)}")
        return replace(self, **changes)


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
    #: the gate's power is the gate classifier's ``presence`` in this frame (its confidence at
    #: its own best place, in [0, 1]) instead of 1: a network that sees the target clearly vetoes,
    #: one that does not (a dark frame, a target it no longer recognises) has no say
    gate_by_presence: bool = setting(False)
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
    #: ... except a frame whose estimate the referee (the ``fusion.signal`` classifier, gating the
    #: likelihood with ``fusion.gate_while_lost``) scores at least recovery.min_score: the network
    #: vouches for it, so it is learned from whatever the fused confidence, and the classifiers
    #: that learn online learn the target again (else they stay on the background and the loss
    #: never ends)
    learn_when_vouched: bool = setting(False)


#: the most sample-iterations one fine-tuning may ask for (iterations x samples): 10,000 x 10,100
#: used to spend minutes in ``init`` with nothing shown (issue 29 case 30). At the bound (9,090 x
#: 110) a first frame's init took 4.7-7.6 s with caf-plus's joint solver and 36-40 s with caf's
#: autograd, on the project's 2-core AMD EPYC with and without the AVX2 caps
MAX_TUNE_WORK = 1_000_000


@dataclass(frozen=True)
class AutoencoderConfig(Section):
    """The paper's two classifiers: offline-trained encoder + sigmoid unit, fine-tuned online
    (III.B, III.C; :mod:`caftrack.classifiers.autoencoder`)."""

    KEY = "autoencoder"
    weights: str | None = setting(None, kind=str)  # a weights .safetensors; None = the shipped weights
    #: precision of the forward passes over the particles: "float32" (exact) or "bfloat16"
    #: (torch.autocast; fine-tuning follows ``tune_precision``) or "auto" (bfloat16 where the CPU
    #: has bfloat16 units, float32 elsewhere: caf-plus 0.9). docs/caf-plus.md has its accuracy.
    precision: str = setting("float32", choices=TRACK_PRECISIONS)
    #: precision of the fine-tuning's matrix products (first frame and online): "float32" or
    #: "bfloat16" (torch.autocast; float32 weights, gradients and loss, as ``caftrack train
    #: --precision bfloat16``). docs/caf-plus.md "Speed" has its accuracy.
    tune_precision: str = setting("float32", choices=TRACK_PRECISIONS)
    #: how the fine-tuning's gradient descent is computed: "autograd" (every layer's step through
    #: autograd, the paper's loop as caftrack always ran it) or "gram" (the first layer that learns
    #: steps through the samples' Gram matrix: the same descent in exact arithmetic with two large
    #: products instead of two per iteration, :mod:`caftrack.classifiers.autoencoder.gram_descent`;
    #: caf-plus 0.7, a speed setting) or "joint" (the Gram step, the layers above backpropagated
    #: by hand, and the gray and gradient networks' fine-tunings of a frame in one batched pass,
    #: :mod:`caftrack.classifiers.autoencoder.joint_descent`; a speed setting)
    tune_solver: str = setting("autograd", choices=TUNE_SOLVERS)
    # --- online update (III.C, IV.A) ---
    num_positives: int = setting(10, 1, 1000)  # IV.A positive samples for fine-tuning
    num_negatives: int = setting(100, 1, 10_000)  # IV.A negative samples for fine-tuning
    iterations: int = setting(5, 0, 10_000)  # IV.A "iteration times ... 5 for the fine-tuning"
    #: Gap: the paper does not give the online learning rate (DLT's nntrain used 0.1 with
    #: momentum 0.5 in mini-batches of 10). With full-batch gradient descent (III.C) and only 5
    #: iterations, lr 1 (the paper's offline rate) adapts; 0.1 barely moves the classifier.
    learning_rate: float = setting(1.0, 0.0, 100.0)
    weight_decay: float = setting(2e-3, 0.0, 1.0)  # gap: DLT's online weightPenaltyL2
    #: caf-plus: the online fine-tuning keeps the encoder's first N layers as they were after the
    #: first frame and tunes the layers above them and the sigmoid unit (0 = the paper and DLT: all
    #: layers; 1 = the 1024-500 layer fixed, as MDNet (Nam & Han, CVPR 2016) keeps its shared
    #: layers fixed online and updates only its top layers). 0 or 1: the code layer and the unit
    #: always learn.
    online_frozen_layers: int = setting(0, 0, 1)
    #: caf-plus (2 since 0.6, lever 10): at most one online fine-tuning per ``tune_interval`` frames (the first
    #: frame's counts); a frame below tau within ``tune_interval - 1`` frames of the last
    #: fine-tuning adds its patch to the positives but does not fine-tune. 1 = the paper (every
    #: frame below tau). The positives change by one patch of 10 per frame, so a fine-tuning on
    #: the next frame trains on nine of the same ten; MDNet (Nam & Han, CVPR 2016) likewise
    #: spaces its updates out.
    tune_interval: int = setting(1, 1, 1000)
    #: Gap: negatives are shifted by N(0, (size/spread)^2) and rejected while inside
    #: ``min_shift`` of the box, as in DLT's sampleNeg (width 8, a quarter of the box).
    negative_spread: float = setting(8.0, 0.0, 1000.0, lo_open=True)
    negative_min_shift: float = setting(0.25, 0.0, 10.0)
    #: Gap: DLT's negatives differ from the target only in position, and the box then drifts to
    #: larger sizes (the classifiers accept a box holding the target plus background). A
    #: log-normal scale jitter of the negatives (std 0.3; 0 = DLT) teaches them to reject wrong
    #: sizes: tuning-set mean IoU over 300 frames 0.64 -> 0.68.
    negative_scale_std: float = setting(0.3, 0.0, 2.0)
    # --- first-frame fine-tuning (III.B) ---
    #: Gap: the paper fine-tunes "using the positive and negative samples in the first frame"
    #: without counts or schedule; DLT used its 3x3-shift positives and sampled negatives for 20
    #: epochs of mini-batch SGD. We run 50 full-batch iterations at lr 1 (tuning set above: mean
    #: IoU 0.39 with 20 iterations at lr 0.1, 0.58 with these).
    init_positives: int = setting(10, 1, 1000)
    init_negatives: int = setting(100, 1, 10_000)
    init_iterations: int = setting(50, 0, 10_000)
    init_learning_rate: float = setting(1.0, 0.0, 100.0)
    #: caf-plus: the fine-tuning positives keep the first frame's positives (long-term memory)
    #: besides the first patch and the recent tracked patches
    keep_first_positives: bool = setting(False)

    def check(self) -> None:
        for what, iterations, samples in (
                ("init", self.init_iterations, self.init_positives + self.init_negatives),
                ("online", self.iterations, self.num_positives + self.num_negatives
                 + (self.init_positives if self.keep_first_positives else 0))):
            if iterations * samples > MAX_TUNE_WORK:
                raise ConfigError(f"autoencoder: the {what} fine-tuning's iterations x samples is {iterations} x "
                                  f"{samples} = {iterations * samples:,}, at most {MAX_TUNE_WORK:,} (the default "
                                  f"first frame is 50 x 110)")
        # a negative is redrawn while both shifts are within min_shift x size, shifts ~ N(0, (size/spread)^2):
        # beyond 3 std the rejection sampling would run for ever (DLT's 0.25 x 8 = 2 std)
        if self.negative_min_shift * self.negative_spread > 3.0:
            raise ConfigError(f"autoencoder.negative_min_shift x negative_spread must be at most 3 (std of the "
                              f"shifts), got {self.negative_min_shift * self.negative_spread:g}")


@dataclass(frozen=True)
class WindowConfig(Section):
    """The search window of the correlation filter and the colour model (:mod:`caftrack.classifiers.search_window`)."""

    KEY = "window"
    padding: float = setting(1.5, 0.0, 10.0, lo_open=True)  # window = target + padding x mean side, each way (KCF)
    cell: int = setting(4, 1, 16)  # fHOG cell, pixels of the template
    #: template pixels (the window is resampled to this area); DSST / Staple's fixed area
    template_area: int = setting(96 * 96, 16, 512 * 512)
    #: caf-plus (on since 0.6, lever 11): the correlation filter and the colour model learn from the window they
    #: looked in (around the prediction) instead of cutting a second one around the estimate:
    #: the filter's training sample is the look's windowed feature spectrum shifted by the
    #: estimate's displacement (ECO's sample, Danelljan et al. CVPR 2017), the histograms take the
    #: estimate's box inside the look's window. Speed: one window cut and one fHOG + FFT less per frame.
    learn_from_look: bool = setting(False)

    def check(self) -> None:
        if self.template_area < 16 * self.cell**2:
            raise ConfigError(f"window.template_area must hold at least 4x4 cells of {self.cell} px "
                              f"({16 * self.cell ** 2}), got {self.template_area}")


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


@dataclass(frozen=True)
class ColorConfig(Section):
    """caf-plus's colour histograms (:mod:`caftrack.classifiers.color_model`; Staple's values)."""

    KEY = "color"
    learning_rate: float = setting(0.04, 0.0, 1.0)
    inner: float = setting(0.2, 0.0, 0.9)  # the box shrunk by inner x its mean side for the foreground


#: the largest scale factor the DSST scale filter may search (DSST's 33 scales of 1.02 reach 1.37x)
MAX_SCALE_REACH = 4.0


@dataclass(frozen=True)
class ScaleConfig(Section):
    """caf-plus's DSST scale filter (:mod:`caftrack.classifiers.scale_filter`)."""

    KEY = "scale"
    enabled: bool = setting(False)  # the box's scale from the scale filter at the estimated centre
    count: int = setting(17, 3, 101)  # scales searched (DSST: 33 of 1.02; 17 of 1.03 cover the same +-27%)
    step: float = setting(1.03, 1.0, 1.5, lo_open=True)
    learning_rate: float = setting(0.025, 0.0, 1.0)  # DSST

    def check(self) -> None:
        # the largest scale searched is step^((count - 1) / 2) times the target: each value may be
        # in range and the two together ask for patches thousands of times the frame (count 41 of
        # step 1.5: 1.5^20 = 3325, a 22 GB allocation)
        reach = self.step ** ((self.count - 1) / 2)
        if reach > MAX_SCALE_REACH:
            raise ConfigError(f"scale.count={self.count} of scale.step={self.step:g} searches up to {reach:.3g}x the "
                              f"target's size: at most {MAX_SCALE_REACH:g}x (fewer scales or a smaller step)")


@dataclass(frozen=True)
class SiameseConfig(Section):
    """caf-plus's Siamese classifier: NanoTrack v2's learned network on a search crop around the
    prediction (:mod:`caftrack.classifiers.siamese`; crop and decoding of ``cv2.TrackerNano``)."""

    KEY = "siamese"
    #: the engine of the per-frame search: onnxruntime (the faster here) or cv2 (cv2.dnn, the
    #: numbers of cv2.TrackerNano to the last bit); classifiers/nanotrack.py has the timings
    runtime: str = setting("onnxruntime", choices=("onnxruntime", "cv2"))
    #: a particle's confidence, read at its centre: "prob" = the foreground probability (softmax,
    #: saturates near 1 over the whole target); "margin" = the logit margin (foreground minus
    #: background logit) over a reference peak, clipped to [0, 1] (the first search's peak, then
    #: running on learned frames, as the correlation filter's response)
    readout: str = setting("prob", choices=("prob", "margin"))
    #: times the IoU of the particle's box with the box the network regresses there
    overlap: bool = setting(False)
    #: fraction of the particles drawn around NanoTrack's own box each frame (its windowed,
    #: penalised best cell), translation std seed_std x sqrt(w h); 0 = no seeds
    seed_fraction: float = setting(0.0, 0.0, 1.0)
    seed_std: float = setting(0.05, 0.0, 10.0)
    #: seeds take the scale of NanoTrack's regressed box (else the last estimate's)
    seed_scale: bool = setting(True)
    #: after the fusion the estimate takes the size of the box the network regresses at its
    #: centre, blended with rate size_lr x probability (NanoTrack's own size update, at the
    #: estimate); its aspect then follows the network's (set motion.aspect_bound = 0)
    box_size: bool = setting(False)
    #: the confidence in that blend's rate, size_lr x it: "prob" = the foreground probability there
    #: (NanoTrack's own rule), "readout" = the read-out's confidence there (with readout "margin"
    #: the margin over the reference peak, which falls when the target is lost, where the
    #: probability stays high: median 0.62 on lost frames). Tried, off: docs/caf-plus.md
    size_rate: str = setting("prob", choices=("prob", "readout"))
    #: the network's regressed sizes (box size, seeds' scale, the overlap read-out, finds) divided by
    #: its bias on this target, measured once on the first frame: the box it regresses at the given
    #: box's centre over the given box, per side, clipped to [1/1.5, 1.5]
    size_calibration: bool = setting(False)
    #: caf-plus (0.8, lever 14): the box the tracker *reports* has its width and height divided by
    #: that first-frame bias, about the same centre; the tracking state (and so every centre, the
    #: search, the particles, the seeds) is left as the network sees it
    report_calibration: bool = setting(False)
    # NanoTrack's post-processing that picks its box: cv2.TrackerNano's values
    window_influence: float = setting(0.455, 0.0, 1.0)
    penalty_k: float = setting(0.055, 0.0, 10.0)
    size_lr: float = setting(0.37, 0.0, 1.0)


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
    #: while the target is lost the estimate and the particles keep the prediction's size (the
    #: last size before the loss, or a find's) and no refiner changes it: a frame without the
    #: target says nothing of its size, and the network's box regressed on background is not it
    #: (Skiing, seed 0: the box grew from 41 x 57 to 203 x 186 over 40 lost frames)
    hold_size: bool = setting(False)
    #: the whole-frame search looks for a target of the size the estimate had on the last frame
    #: before the loss (else the last estimate's, which drifts while nothing is seen)
    search_last_size: bool = setting(False)
    #: local before global (DaSiamRPN's long-term order): while lost, a classifier's own track
    #: (:meth:`~caftrack.classifiers.base.Classifier.track_find`; the Siamese one's is NanoTrack
    #: itself, run beside the fusion from the first frame with its own cosine window) is asked
    #: first; once its find is taken, a whole-frame find must also score ``gain`` x the track's
    local_first: bool = setting(False)
    #: the own track's find is taken when its score is at least this (neither ``min_score`` nor the
    #: gain over the presence applies: the track is continuous from the first frame, not a far
    #: place); None: the whole-frame search's rules
    local_score: float | None = setting(None, 0.0, 1.0, kind=float)


#: CAFConfig's sections, key -> class
SECTIONS: dict[str, type[Section]] = {c.KEY: c for c in (
    ParticleFilterConfig, MotionConfig, FusionConfig, UpdateConfig, AutoencoderConfig, WindowConfig,
    CorrelationFilterConfig, ColorConfig, ScaleConfig, SiameseConfig, RecoveryConfig)}


@dataclass(frozen=True)
class CAFConfig(Section):
    """The CAF tracker's settings: the classifiers to fuse, one section per component, seed and threads.

    ``CAFConfig()`` is the paper's tracker (``caf``); :meth:`plus` the ``caf-plus`` preset.
    """

    #: classifiers fused by Eq. (1)-(5), (8) (M = len), names of :data:`CLASSIFIERS`. The paper:
    #: the two auto-encoder classifiers, gray and gradient.
    classifiers: tuple[str, ...] = field(default=("gray", "gradient"))
    particles: ParticleFilterConfig = field(default_factory=ParticleFilterConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)
    fusion: FusionConfig = field(default_factory=FusionConfig)
    update: UpdateConfig = field(default_factory=UpdateConfig)
    autoencoder: AutoencoderConfig = field(default_factory=AutoencoderConfig)
    window: WindowConfig = field(default_factory=WindowConfig)
    dcf: CorrelationFilterConfig = field(default_factory=CorrelationFilterConfig)
    color: ColorConfig = field(default_factory=ColorConfig)
    scale: ScaleConfig = field(default_factory=ScaleConfig)
    siamese: SiameseConfig = field(default_factory=SiameseConfig)
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    seed: int = field(default=0)  # every random choice (particles, negatives) draws from this seed
    threads: int | None = field(default=None)  # torch intra-op threads; None = leave torch's default

    def __post_init__(self) -> None:
        names = self.classifiers
        if not isinstance(names, (tuple, list)) or not names or not all(isinstance(n, str) for n in names):
            raise ConfigError(f"classifiers takes a tuple of classifier names, got {names!r}")
        unknown = [n for n in names if n not in CLASSIFIERS]
        if unknown or len(set(names)) != len(names):
            raise ConfigError(f"classifiers must be distinct names of {', '.join(CLASSIFIERS)}; got {tuple(names)!r}")
        object.__setattr__(self, "classifiers", tuple(names))
        for key, cls in SECTIONS.items():
            value = getattr(self, key)
            if isinstance(value, dict):
                value = cls(**value)
            if not isinstance(value, cls):
                raise ConfigError(f"{key} takes a {cls.__name__} (or dotted keys such as {key}."
                                  f"{fields(cls)[0].name}=...), got {value!r}")
            object.__setattr__(self, key, value)
        if isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral):
            raise ConfigError(f"seed takes an int, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        check_seed(self.seed)
        if self.threads is not None:
            if isinstance(self.threads, bool) or not isinstance(self.threads, numbers.Integral) \
                    or not 1 <= self.threads <= 1024:
                raise ConfigError(f"threads must be an int in [1, 1024] or None, got {self.threads!r}")
            object.__setattr__(self, "threads", int(self.threads))
        self.check()

    def check(self) -> None:
        m = len(self.classifiers)
        for key in ("gate", "signal"):
            name = getattr(self.fusion, key)
            if name and name not in self.classifiers:
                raise ConfigError(f"fusion.{key} {name!r} is not one of the classifiers {self.classifiers}")
        if self.fusion.rule == "fixed" and len(self.fusion.weights) != m:
            raise ConfigError(f"fusion.weights takes one weight per classifier ({m}), got {len(self.fusion.weights)}")
        n_top = self.fusion.top_fraction * self.particles.num_particles
        if round(n_top) < 2:
            raise ConfigError(f"fusion.top_fraction x particles.num_particles must be at least 2 particles "
                              f"(Eq. 2 divides by n - 1), got {n_top:g}")
        if self.fusion.cascade:
            for name in self.fusion.cascade:
                if name not in CLASSIFIERS:
                    raise ConfigError(f"fusion.cascade names {name!r}, not a classifier ({', '.join(CLASSIFIERS)})")
            if self.fusion.rule != "adaptive" and set(self.fusion.cascade) & set(self.classifiers):
                raise ConfigError("fusion.cascade ranks particles by Eq. (1)-(5): it needs fusion.rule=adaptive")
        if self.dcf.seed_fraction > 0 and "dcf" not in self.classifiers:
            raise ConfigError("dcf.seed_fraction > 0 seeds particles at the correlation filter's peak: "
                              "add 'dcf' to classifiers")
        if self.siamese.box_size and "siamese" in self.classifiers and self.motion.aspect_bound:
            raise ConfigError("siamese.box_size lets the network set the box's aspect: set motion.aspect_bound=0")
        seeded = self.dcf.seed_fraction * ("dcf" in self.classifiers) \
            + self.siamese.seed_fraction * ("siamese" in self.classifiers)
        if seeded > 1:
            raise ConfigError(f"dcf.seed_fraction + siamese.seed_fraction must be at most 1, got {seeded:g}")

    def replace(self, **changes: Any) -> "CAFConfig":
        """A copy with ``changes`` applied and validated. Keys are top-level fields (``seed``,
        ``classifiers``, a whole section) or ``section.field`` (``**{"motion.velocity": 0.0}``, or
        as a keyword ``motion__velocity=0.0``); an unknown key raises :class:`ConfigError`, a key
        of caftrack 0.1's flat config names its new key."""
        top: dict[str, Any] = {}
        nested: dict[str, dict[str, Any]] = {}
        for key, value in changes.items():
            section, dot, name = key.replace("__", ".", 1).partition(".")
            if dot:
                if section not in SECTIONS:
                    raise ConfigError(f"unknown parameter {key}: no section {section!r}; "
                                      f"sections: {', '.join(SECTIONS)}")
                nested.setdefault(section, {})[name] = value
            elif key in RENAMED:
                raise ConfigError(f"parameter {key} is now {RENAMED[key]} (caftrack 0.2 groups the settings by "
                                  f"component; docs/caf-plus.md 'Variant keys')")
            elif key in _TOP_LEVEL:
                top[key] = value
            else:
                raise ConfigError(f"unknown parameter {key}; top-level: {', '.join(_TOP_LEVEL)}; "
                                  f"sections: {', '.join(SECTIONS)} (keys such as motion.velocity)")
        for section, values in nested.items():
            base = top.get(section, getattr(self, section))
            if not isinstance(base, SECTIONS[section]):
                base = getattr(self, section)
            top[section] = base.replace(**values)
        return replace(self, **top)

    def value(self, key: str) -> Any:
        """The value of a top-level or dotted key (``"motion.velocity"``)."""
        section, dot, name = key.partition(".")
        return getattr(getattr(self, section), name) if dot else getattr(self, key)

    @classmethod
    def plus(cls, **changes: Any) -> "CAFConfig":
        """The ``caf-plus`` preset (docs/caf-plus.md), with ``changes`` applied."""
        return cls().replace(**{**PLUS, **changes})

    def to_dict(self) -> dict:
        return asdict(self)


_TOP_LEVEL: tuple[str, ...] = tuple(f.name for f in fields(CAFConfig))


def field_names() -> tuple[str, ...]:
    """Every settable key: ``classifiers``, ``seed``, ``threads`` and each ``section.field``."""
    keys = ["classifiers"]
    for key, cls in SECTIONS.items():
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

#: the paper's fusion and its ablations as settings: ``caf``, ``caf-average``, ``caf-gray``, ``caf-gradient``
FUSION_MODES: dict[str, dict[str, Any]] = {
    "adaptive": {},
    "average": {"fusion.rule": "average"},
    "gray": {"fusion.rule": "fixed", "fusion.weights": (1.0, 0.0)},
    "gradient": {"fusion.rule": "fixed", "fusion.weights": (0.0, 1.0)},
}

#: caftrack 0.2.0's caf-plus (registry name ``caf-plus-0.2``; its boxes are a test fixture). Each
#: value's reason, the tuning split it was chosen on (docs/splits.md) and its ablation are in
#: docs/caf-plus.md.
PLUS_02: dict[str, Any] = {
    # M = 5: the paper's two auto-encoder classifiers, the correlation filter, the colour model
    # and NanoTrack v2's Siamese network
    "classifiers": ("gray", "gradient", "dcf", "color", "siamese"),
    "particles.num_particles": 400,
    "particles.transition_std": (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    "motion.relative_translation_std": 0.1,
    "motion.relative_scale_std": 0.01,
    "motion.relative_aspect_std": 0.0,
    "motion.velocity": 0.0,  # 0.1's 0.5 followed the background on panning cameras (docs/caf-plus.md)
    "dcf.seed_fraction": 0.25,
    "window.padding": 2.0,
    "siamese.seed_fraction": 0.25,
    "siamese.readout": "margin",
    "siamese.overlap": True,
    "siamese.box_size": True,  # the network's regressed size replaces the DSST scale filter ...
    "scale.enabled": False,
    "motion.aspect_bound": 0.0,  # ... and sets the aspect
    # no fusion.gate: it won 0.044 AUC on the tuning split (MotorRolling, Skiing) and lost 0.027 on
    # the validation split, so it is not kept; its loss signal is (docs/caf-plus.md "The loss signal"):
    # without it the fused confidence never falls below recovery.threshold and recovery never runs
    "fusion.signal": "siamese",
    "update.gate": 0.3,
    "update.pause_when_lost": True,
    "autoencoder.keep_first_positives": True,
    "recovery.enabled": True,
    "recovery.threshold": 0.15,
    "recovery.gain": 2.0,
}

#: caftrack 0.3's caf-plus (registry name ``caf-plus-0.3``): 0.2's and round 5 of docs/caf-plus.md
PLUS_03: dict[str, Any] = {
    **PLUS_02,
    # while the target is lost the Siamese network, which never learns online, referees: its
    # confidence gates the likelihood (tuning split 0.630 -> 0.655 AUC, validation 0.637 -> 0.635)
    "fusion.gate_while_lost": True,
    # the auto-encoders' products in bfloat16 (AMX / AVX-512-BF16): a speed setting, accuracy
    # unchanged within the seeds' spread on both splits; float32 on CPUs without bfloat16 units
    "autoencoder.precision": "bfloat16",
    "autoencoder.tune_precision": "bfloat16",
}

#: caftrack 0.5's caf-plus (registry name ``caf-plus-0.5``): 0.3's and rounds 6 and 7 of
#: docs/caf-plus.md (chosen on the tuning split, both splits reported there)
PLUS_05: dict[str, Any] = {
    **PLUS_03,
    # while the target is lost the prediction moves to NanoTrack's own track (the Siamese network
    # run beside the fusion from the first frame), unless a whole-frame find scores twice its
    # score there (tuning split 0.647 -> 0.665 AUC, validation 0.634 -> 0.661, EPYC VM)
    "recovery.local_first": True,
    "recovery.local_score": 0.0,
    # 300 particles instead of 0.1's 400 (caftrack 0.5, a speed setting; 0.4's preset is
    # caf-plus[particles.num_particles=400]): since the network's box sets every particle's size
    # and aspect (siamese.box_size) they search two dimensions, not four, and half of them are
    # seeds. Tuning split 0.666 / 0.920 against 0.665 / 0.921, validation 0.662 / 0.931 against
    # 0.661 / 0.933; 200 tied on the tuning split and lost 0.009 AUC on the validation split
    "particles.num_particles": 300,
}

#: caftrack 0.6's caf-plus (registry name ``caf-plus-0.6``): 0.5's and round 8 of docs/caf-plus.md
#: (two speed settings, each tied with 0.5 on both splits, and together)
PLUS_06: dict[str, Any] = {
    **PLUS_05,
    # at most one fine-tuning of the auto-encoders every other frame: a frame below tau right
    # after a fine-tuning would train on nine of the same ten positives (seed 0 over the 23
    # sequences, with the next setting: 966 fine-tunings instead of 1,525; Soccer 26% of its frames, not 40%)
    "autoencoder.tune_interval": 2,
    # the correlation filter and the colour model learn from the window they looked in (ECO's
    # shifted sample): one window cut and one fHOG + FFT less per frame (the filter's learning
    # 2.6 -> 0.3 ms a frame on Car4's first 300 frames, seed 0)
    "window.learn_from_look": True,
}

#: caftrack 0.7's caf-plus (registry name ``caf-plus-0.7``): 0.6's and round 9 of docs/caf-plus.md
#: (a speed setting, tied with 0.6 on both splits)
PLUS_07: dict[str, Any] = {
    **PLUS_06,
    # the fine-tuning's first trained layer steps through the samples' Gram matrix: the same
    # gradient descent in exact arithmetic, two large products instead of two per iteration
    # (one network's fine-tuning 9.5 -> 7.3 ms, 2 threads: benchmarks/fine_tune_speed.py)
    "autoencoder.tune_solver": "gram",
}

#: caftrack 0.8's caf-plus (registry name ``caf-plus-0.8``): 0.7's and rounds 10 and 11 of
#: docs/caf-plus.md (a speed setting, tied with 0.7 on both splits, and the reported box's calibration)
PLUS_08: dict[str, Any] = {
    **PLUS_07,
    # the Gram step with the layers above backpropagated by hand, and the gray and gradient
    # networks' fine-tunings of a frame in one batched pass: the same descent in exact arithmetic
    # (both networks' fine-tuning 16.0 -> 10.3 ms, 2 threads: benchmarks/fine_tune_speed.py)
    "autoencoder.tune_solver": "joint",
    # the reported box's size over the network's first-frame bias on this target (the network's box
    # convention is not OTB's: its box at the given box's centre over the given box), the tracking
    # untouched: tuning split +0.012 AUC with every centre (so P@20) unchanged, validation +0.003
    "siamese.report_calibration": True,
}

#: caftrack 0.1's caf-plus (registry name ``caf-plus-0.1``): M = 4 without the Siamese classifier,
#: velocity 0.5, the DSST scale filter and a fixed aspect, no recovery; its boxes are 0.1's
PLUS_01: dict[str, Any] = {
    **{k: v for k, v in PLUS_02.items() if not k.startswith(("siamese.", "recovery.", "fusion."))},
    "classifiers": ("gray", "gradient", "dcf", "color"),
    "motion.velocity": 0.5,
    "scale.enabled": True,
    "motion.aspect_bound": 1.0,
    "update.pause_when_lost": False,
}

#: the caf-plus preset: CAFConfig.plus() = CAFConfig().replace(**PLUS): 0.8's and round 12 of
#: docs/caf-plus.md (speed settings for the CPUs people have)
PLUS: dict[str, Any] = {
    **PLUS_08,
    # bfloat16 only where the CPU multiplies it in hardware: emulated (2-core AMD EPYC under AVX2
    # caps), 0.8's bfloat16 was 2.4x slower than float32 (caftrack.foundation.cpu)
    "autoencoder.precision": "auto",
    "autoencoder.tune_precision": "auto",
    # the cascade (lever 16): the auto-encoders score only the 30 particles that the correlation
    # filter, the colour model and the Siamese network rank best (their forward pass over 300
    # particles was about 4.7 of 15.6 ms a frame in float32, 2-core AMD EPYC under AVX2 caps:
    # docs/profile.md)
    "fusion.cascade": ("gray", "gradient"),
    "fusion.cascade_keep": 30,
    # at most one fine-tuning every third frame (lever 17; 0.6's lever 10 was every other frame).
    # With the two above, 3 seeds, float32: tuning split 0.678 / 0.932 against 0.8's 0.676 / 0.921,
    # validation 0.663 / 0.931 against 0.664 / 0.937 (docs/caf-plus.md round 12)
    "autoencoder.tune_interval": 3,
}
