"""The settings of the paper's two auto-encoder classifiers (III.B, III.C, IV.A), ``autoencoder.*``:
weights, precision, the first frame's and the online fine-tuning's samples and schedule."""

from __future__ import annotations

from dataclasses import dataclass

from ...foundation.cpu import TRACK_PRECISIONS
from ...foundation.errors import ConfigError
from ...foundation.settings import Section, setting

#: how the auto-encoders' fine-tuning steps (``autoencoder.tune_solver``): every layer through
#: autograd, the first trained layer through the samples' Gram matrix, or that with the layers
#: above backpropagated by hand and both networks in one batch
TUNE_SOLVERS: tuple[str, ...] = ("autograd", "gram", "joint")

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
