"""Every parameter of the CAF tracker, with the paper's value as default.

Each field's comment names its source: a section or equation of Xin, Du, Shi, "Classifier
Adaptive Fusion: Deep Learning for Robust Outdoor Vehicle Visual Tracking", IEEE Access 2019
(``IV.A`` = Section IV.A "Parameter setting"), or, where the paper is silent, the reference
implementation it builds on (DLT: Wang & Yeung, NIPS 2013; IVT: Ross et al., IJCV 2008) or our
own choice, marked **gap** with the reason. docs/deviations.md collects the gaps.
"""

from __future__ import annotations

import numbers
from dataclasses import asdict, dataclass, fields, replace
from typing import Literal

from ..foundation.errors import ConfigError
from ..foundation.seeds import check_seed

Fusion = Literal["adaptive", "average", "gray", "gradient"]
FUSIONS: tuple[str, ...] = ("adaptive", "average", "gray", "gradient")
#: the classifiers a tracker can fuse: the paper's two auto-encoder classifiers (III.B) and
#: caf-plus's correlation filter and colour model (docs/caf-plus.md)
CLASSIFIERS: tuple[str, ...] = ("gray", "gradient", "dcf", "color")
Precision = Literal["float32", "bfloat16"]
#: the precisions of the classifiers' matrix products (and of training, ``TrainConfig.precision``)
PRECISIONS: tuple[str, ...] = ("float32", "bfloat16")


@dataclass(frozen=True)
class CAFConfig:
    # --- particle filter (III.C, IV.A) -------------------------------------------------
    num_particles: int = 1000  # IV.A "sampling particle number was set to 1000"
    #: std of the zero-mean Gaussian transition (III.C) over the IVT affine parameters
    #: (x px, y px, scale, rotation rad, aspect, skew). Gap: the paper gives no values. DLT's
    #: per-sequence settings use 4 px translation (e.g. car4 [4, 4, .02, 0, .001, 0], car11
    #: [4, 4, .005, 0, .001, 0]); we start from [4, 4, .01, 0, .005, 0]. 8 px tracked fast targets better on
    #: our tuning set (Crossing, Couple, Girl, FaceOcc1, 150 frames each; mean IoU 0.58 -> 0.68),
    #: which holds none of the vehicle sequences we report on.
    transition_std: tuple[float, float, float, float, float, float] = (8.0, 8.0, 0.01, 0.0, 0.005, 0.0)
    likelihood_sigma: float = 0.001  # IV.A std of the observation likelihood, Eq. (9)
    #: Gap: Algorithm 1 says "importance sampling" without a resampling rule; like IVT/DLT we
    #: resample multinomially from the weights of Eq. (11) before propagating each frame.
    resample_every_frame: bool = True
    patch_size: int = 32  # III.A the networks take 32x32 patches (fixed: the encoders have 1024 inputs)

    # --- adaptive fusion (III.B, Eq. 1-5, 8) --------------------------------------------
    fusion: Fusion = "adaptive"  # III.B; "average" = fixed 0.5/0.5, "gray"/"gradient" = one network
    top_fraction: float = 0.10  # III.B "first 10% particles with maximum confidence"
    #: Gap: Eq. (4) divides by |u_j - u| * sigma_j^2, which is 0 for identical means or
    #: identical particles. Both factors are floored at this epsilon (see fusion.py).
    fusion_eps: float = 1e-6

    # --- online update (III.C, IV.A) ----------------------------------------------------
    update_threshold: float = 0.8  # IV.A "confidence threshold was set to 0.8" (tau)
    num_positives: int = 10  # IV.A positive samples for fine-tuning
    num_negatives: int = 100  # IV.A negative samples for fine-tuning
    update_iterations: int = 5  # IV.A "iteration times ... 5 for the fine-tuning"
    #: Gap: the paper does not give the online learning rate (DLT's nntrain used 0.1 with
    #: momentum 0.5 in mini-batches of 10). With full-batch gradient descent (III.C) and only 5
    #: iterations, lr 1 (the paper's offline rate) adapts; 0.1 barely moves the classifier.
    update_learning_rate: float = 1.0
    update_weight_decay: float = 2e-3  # gap: DLT's online weightPenaltyL2
    #: Gap: negatives are shifted by N(0, (size/neg_spread)^2) and rejected while inside a
    #: quarter of the box, as in DLT's sampleNeg (width 8).
    negative_spread: float = 8.0
    negative_min_shift: float = 0.25
    #: Gap: DLT's negatives differ from the target only in position, and the box then drifts to
    #: larger sizes (the classifiers accept a box holding the target plus background). A
    #: log-normal scale jitter of the negatives (std 0.3; 0 = DLT) teaches them to reject wrong
    #: sizes: tuning-set mean IoU over 300 frames 0.64 -> 0.68.
    negative_scale_std: float = 0.3

    # --- first-frame fine-tuning (III.B) ------------------------------------------------
    #: Gap: the paper fine-tunes "using the positive and negative samples in the first frame"
    #: without counts or schedule; DLT used its 3x3-shift positives and sampled negatives for 20
    #: epochs of mini-batch SGD. We run 50 full-batch iterations at lr 1 (tuning set above: mean
    #: IoU 0.39 with 20 iterations at lr 0.1, 0.58 with these).
    init_positives: int = 10
    init_negatives: int = 100
    init_iterations: int = 50
    init_learning_rate: float = 1.0

    # --- caf-plus levers (docs/caf-plus.md). The defaults are the paper's tracker: every lever
    # off, so CAFConfig() is `caf`; CAFConfig.plus() turns them on. ---------------------------
    #: classifiers fused by Eq. (1)-(5), (8) when fusion = "adaptive" (M = len). The paper: the
    #: two auto-encoder classifiers. "dcf" = correlation filter on HOG + intensity
    #: (correlation_filter.py), "color" = colour histograms (color_model.py).
    classifiers: tuple[str, ...] = ("gray", "gradient")
    #: translation std of the transition as a fraction of the target's size sqrt(w h); 0 = use
    #: transition_std's pixels (the paper's fixed random walk)
    relative_translation_std: float = 0.0
    #: scale and aspect std of the transition as fractions of the current scale / aspect;
    #: 0 = use transition_std's absolute values
    relative_scale_std: float = 0.0
    relative_aspect_std: float = 0.0
    #: fraction of the last frame's displacement added to every particle (constant velocity)
    velocity: float = 0.0
    #: fraction of the particles drawn around the correlation filter's peak (needs "dcf"), with
    #: translation std seed_std x sqrt(w h)
    seed_fraction: float = 0.0
    seed_std: float = 0.05
    #: aspect (h/w) kept within [a0 / bound, a0 * bound] of the first frame's a0; 0 = free
    aspect_bound: float = 0.0
    #: the box's scale from the DSST scale filter (scale_filter.py) at the estimated centre
    scale_filter: bool = False
    scale_count: int = 17
    scale_step: float = 1.03
    scale_learning_rate: float = 0.025
    #: update gate: below this max fused confidence the frame is not learned from (no new
    #: positive, no fine-tuning, no filter / histogram update), so an occluder is not learned
    update_gate: float = 0.0
    #: fine-tuning positives keep the first frame's 10 positives (long-term memory) besides
    #: the recent tracked patches
    keep_first_positives: bool = False
    # correlation filter (correlation_filter.py; values of DSST / Staple where they exist)
    dcf_padding: float = 1.5  # window = target + padding x mean side, each way
    dcf_cell: int = 4  # fHOG cell, pixels of the template
    dcf_template_area: int = 96 * 96  # template pixels (the window is resampled to this area)
    dcf_lambda: float = 1e-3
    dcf_sigma_factor: float = 1.0 / 16
    dcf_learning_rate: float = 0.01  # Staple learning_rate_cf
    # colour model (color_model.py; Staple's values)
    color_learning_rate: float = 0.04
    color_inner: float = 0.2

    # --- speed ----------------------------------------------------------------------------
    #: precision of the classifiers' forward passes over the particles: "float32" (exact) or
    #: "bfloat16" (torch.autocast; fine-tuning stays float32). docs/caf-plus.md has its accuracy.
    precision: Precision = "float32"

    # --- misc ---------------------------------------------------------------------------
    seed: int = 0  # every random choice (particles, negatives) draws from this seed
    weights: str | None = None  # path to a weights .safetensors; None = the shipped weights
    threads: int | None = None  # torch intra-op threads; None = leave torch's default

    def replace(self, **changes) -> "CAFConfig":
        """A copy with ``changes`` applied (validated); an unknown name raises :class:`ConfigError`."""
        unknown = sorted(set(changes) - set(field_names()))
        if unknown:
            raise ConfigError(f"unknown CAFConfig parameter {unknown[0]!r}; valid: {', '.join(field_names())}")
        return replace(self, **changes)  # __post_init__ coerces and checks every field

    @classmethod
    def plus(cls, **changes) -> "CAFConfig":
        """The ``caf-plus`` preset (docs/caf-plus.md), with ``changes`` applied."""
        return cls().replace(**{**PLUS, **changes})

    def to_dict(self) -> dict:
        return asdict(self)

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _coerce(f.name, getattr(self, f.name)))
        check_seed(self.seed)
        object.__setattr__(self, "transition_std", tuple(float(v) for v in self.transition_std))
        if self.fusion not in FUSIONS:
            raise ConfigError(f"fusion must be one of {FUSIONS}, got {self.fusion!r}")
        if self.num_particles < 2:
            raise ConfigError("num_particles must be at least 2")
        if not 0 < self.top_fraction <= 1:
            raise ConfigError("top_fraction must be in (0, 1]")
        if self.likelihood_sigma <= 0:
            raise ConfigError("likelihood_sigma must be > 0")
        if self.patch_size != 32:
            raise ConfigError("patch_size must be 32: the auto-encoders take 32x32 = 1024 inputs")
        if len(self.transition_std) != 6:
            raise ConfigError("transition_std needs 6 values")
        bad = [c for c in self.classifiers if c not in CLASSIFIERS]
        if bad or not self.classifiers or len(set(self.classifiers)) != len(self.classifiers):
            raise ConfigError(f"classifiers must be distinct names from {CLASSIFIERS}, got {self.classifiers!r}")
        if self.fusion in ("gray", "gradient") and self.classifiers != ("gray", "gradient"):
            raise ConfigError(f"fusion={self.fusion!r} runs one auto-encoder classifier; leave classifiers as is")
        if self.fusion == "average" and len(self.classifiers) < 2:
            raise ConfigError("fusion='average' needs at least two classifiers")
        if self.seed_fraction and "dcf" not in self.classifiers:
            raise ConfigError("seed_fraction > 0 seeds particles at the correlation filter's peak: "
                              "add 'dcf' to classifiers")
        for name in ("relative_translation_std", "relative_scale_std", "relative_aspect_std", "velocity",
                     "seed_std", "update_gate", "dcf_learning_rate", "color_learning_rate", "scale_learning_rate"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"{name} must be >= 0")
        if not 0 <= self.seed_fraction <= 1:
            raise ConfigError("seed_fraction must be in [0, 1]")
        if self.aspect_bound and self.aspect_bound < 1:
            raise ConfigError("aspect_bound must be 0 (free) or >= 1")
        if self.precision not in PRECISIONS:
            raise ConfigError(f"precision must be one of {PRECISIONS}, got {self.precision!r}")
        if self.dcf_cell < 1 or self.dcf_template_area < 16 * self.dcf_cell**2:
            raise ConfigError("dcf_template_area must hold at least 4x4 cells")
        if self.scale_count < 3 or self.scale_step <= 1:
            raise ConfigError("scale_count must be >= 3 and scale_step > 1")
        if self.dcf_padding <= 0 or self.dcf_lambda <= 0 or self.dcf_sigma_factor <= 0:
            raise ConfigError("dcf_padding, dcf_lambda and dcf_sigma_factor must be > 0")


#: fields whose default is None and what they take otherwise
_OPTIONAL = {"weights": str, "threads": int}


def _coerce(name: str, value):
    """``value`` as the type of field ``name``'s default (an int is accepted for a float), else
    :class:`ConfigError`."""
    default = getattr(CAFConfig, name, None)
    kind = _OPTIONAL.get(name, type(default))
    if value is None and name in _OPTIONAL:
        return None
    if isinstance(value, bool) and kind is not bool:
        raise ConfigError(f"CAFConfig.{name} takes a {kind.__name__}, got {value!r}")
    if kind is float and isinstance(value, numbers.Real):
        return float(value)
    if kind is int and isinstance(value, numbers.Integral):
        return int(value)
    if kind is tuple and isinstance(value, list):
        value = tuple(value)
    if kind is int and isinstance(value, bool) or not isinstance(value, kind):
        raise ConfigError(f"CAFConfig.{name} takes a {kind.__name__}, got {value!r}")
    return value


def field_names() -> tuple[str, ...]:
    """Every CAFConfig parameter name, in declaration order."""
    return tuple(f.name for f in fields(CAFConfig))


#: the caf-plus preset: CAFConfig.plus() = CAFConfig(**PLUS). Each value's reason and its
#: ablation are in docs/caf-plus.md.
PLUS: dict[str, object] = {
    "classifiers": ("gray", "gradient", "dcf", "color"),
    "num_particles": 400,
    "relative_translation_std": 0.1,
    "relative_scale_std": 0.01,
    "relative_aspect_std": 0.0,
    "transition_std": (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    "velocity": 0.5,
    "seed_fraction": 0.25,
    "dcf_padding": 2.0,
    "aspect_bound": 1.0,
    "scale_filter": True,
    "update_gate": 0.3,
    "keep_first_positives": True,
}
