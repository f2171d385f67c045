"""The paper's classifiers (III.B): a trained encoder (1024-500-100) plus one sigmoid output unit.

There are two, one per channel of III.A: ``gray`` (the gray 32x32 patch) and ``gradient`` (its
gradient magnitude). Each one's output for a particle's patch is the confidence that the patch
is the target. It is fine-tuned on the first frame's positives and negatives and again online
when the fused confidence falls below tau (III.C), by full-batch gradient descent on the
DeepLearnToolbox squared-error loss that DLT uses, ``0.5 * sum((y_hat - y)^2) / m``, with an
L2 penalty on the weights.

:class:`EncoderClassifier` is the network; :class:`AutoencoderClassifier` is the
:class:`~caftrack.classifiers.base.Classifier` of the fusion around it. The two classifiers of a
tracker share, through the :class:`~caftrack.classifiers.base.FrameView`, the frame's gray image,
the particles' patches and each update's negative samples (drawn once, with the tracker's
generator), as the paper trains both on the same samples.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ...foundation.cpu import bfloat16_is_native, capped_below_bfloat16, resolve_precision, warn_once
from ...patches.warping import box_to_state, warp_patches
from ..base import Classifier, FrameView, LearnStep, Settings
from .channels import Channel
from .features import channel_features, to_gray
from .gram_descent import gram_descent
from .joint_descent import JointTuning, joint_descent
from .network import LAYERS, DeepAutoEncoder
from .samples import SamplePool, class_weights, first_frame_positive_states, negative_states
from .settings import TUNE_SOLVERS, AutoencoderConfig
from .sgd import weight_decay_sgd
from .weights import Autoencoders

#: width of the encoder's code, the sigmoid unit's input (Fig. 2)
CODE_WIDTH = LAYERS[len(LAYERS) // 2]


def head_init(generator: torch.Generator | None, width: int = CODE_WIDTH) -> torch.Tensor:
    """The sigmoid unit's initial ``(1, width)`` weights: DeepLearnToolbox's U(-r, r), r = 4 sqrt(6 / (width + 1))."""
    r = 4.0 * math.sqrt(6.0 / (width + 1))
    return (torch.rand((1, width), generator=generator) * 2 - 1) * r


class EncoderClassifier(nn.Module):
    """``autoencoder``'s encoder (a copy) + one sigmoid unit with initial weights ``head`` (bias 0)."""

    def __init__(self, autoencoder: DeepAutoEncoder, head: torch.Tensor | None = None,
                 generator: torch.Generator | None = None):
        super().__init__()
        self.encoder = copy.deepcopy(autoencoder.encoder)
        last = self.encoder[-2]
        assert isinstance(last, nn.Linear)
        self.head = nn.Linear(last.out_features, 1)
        with torch.no_grad():
            self.head.weight.copy_(head if head is not None else head_init(generator, last.out_features))
            self.head.bias.zero_()
        self._bfloat16: list[tuple[torch.Tensor, torch.Tensor]] | None = None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``(N, 1024)`` features -> ``(N,)`` confidences in (0, 1)."""
        return self.output(self.encoder(x))

    def output(self, code: torch.Tensor) -> torch.Tensor:
        """The sigmoid unit: ``(N, 100)`` codes -> ``(N,)`` confidences in (0, 1)."""
        return torch.sigmoid(self.head(code)).squeeze(-1)

    def confidence(self, x: torch.Tensor, precision: str = "float32") -> torch.Tensor:
        """Confidences without autograd; ``precision="bfloat16"`` runs the matrix products in
        bfloat16 (AMX / AVX-512-BF16 on recent x86 CPUs) and returns float32.

        bfloat16 is ``torch.autocast``'s arithmetic (input, weights and biases rounded to
        bfloat16, the products and sigmoids in bfloat16; the same numbers to the last bit, test)
        with the rounded weights kept between calls until :meth:`fine_tune` changes them: autocast
        rounds them again on every call (0.6 of 2.2 ms for 400 particles on the AMD EPYC VM).
        """
        with torch.inference_mode():
            if precision == "bfloat16":
                h = x.to(torch.bfloat16)
                for weight, bias in self.bfloat16_layers():
                    h = torch.sigmoid(F.linear(h, weight, bias))
                return h.squeeze(-1).float()
            return self.forward(x)

    def linears(self) -> list[nn.Linear]:
        """The encoder's linear layers, then the sigmoid unit's."""
        return [m for m in self.encoder if isinstance(m, nn.Linear)] + [self.head]

    def weights_changed(self) -> None:
        """Forget the bfloat16 copies of the weights (:meth:`confidence` rounds them again)."""
        self._bfloat16 = None

    def bfloat16_layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """The encoder's and the sigmoid unit's (weight, bias) in bfloat16, rounded once per set of weights."""
        if self._bfloat16 is None:
            self._bfloat16 = [(m.weight.detach().to(torch.bfloat16), m.bias.detach().to(torch.bfloat16))
                              for m in self.linears()]
        return self._bfloat16

    def fine_tune(self, x: torch.Tensor, y: torch.Tensor, iterations: int, learning_rate: float,
                  weight_decay: float, balanced: bool = True, precision: str = "float32",
                  frozen: int = 0, solver: str = "autograd") -> float:
        """Full-batch gradient descent for ``iterations`` steps; returns the final loss.

        ``balanced`` (gap, docs/deviations.md): each class gets half of the loss, so that 10
        positives are not outvoted by 100 negatives (otherwise the target's confidence stays far
        below tau = 0.8 and the classifiers are fine-tuned on every frame). ``precision=
        "bfloat16"`` runs the forward and backward matrix products under ``torch.autocast``
        (weights, gradients and the update stay float32; the joint solver rounds the products'
        operands instead, :mod:`~caftrack.classifiers.autoencoder.joint_descent`). ``frozen``: the encoder's first
        ``frozen`` layers keep their weights (no gradient, no weight decay); their output on ``x``
        is computed once instead of once per iteration (MDNet's fixed shared layers; no preset uses
        it: docs "what did not work"). ``solver="gram"``: the first trained layer steps
        through the samples' Gram matrix (:mod:`~caftrack.classifiers.autoencoder.gram_descent`:
        the same descent, fewer products; ``autoencoder.tune_solver``); ``solver="joint"``: the
        Gram step with the layers above backpropagated by hand
        (:mod:`~caftrack.classifiers.autoencoder.joint_descent`, which also batches several networks).
        """
        if solver not in TUNE_SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(TUNE_SOLVERS)}, got {solver!r}")
        most = len(self.linears()) - 2  # the code layer (and the sigmoid unit) always learn
        if not 0 <= frozen <= most:
            raise ValueError(f"frozen must be in [0, {most}] encoder layers, got {frozen}")
        self.weights_changed()
        low = precision == "bfloat16"
        if solver == "joint":
            return joint_descent([self], [x], [y], iterations, learning_rate, weight_decay, low, frozen, balanced)[0]
        split = 2 * frozen  # each encoder layer is a Linear and its Sigmoid
        fixed, trained = self.encoder[:split], self.encoder[split:]
        if frozen:
            with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=low):
                x = fixed(x)
        y = y.to(self.head.weight.dtype if solver == "gram" else x.dtype)
        w = class_weights(y, balanced)

        def loss_of(code: torch.Tensor) -> torch.Tensor:
            # the sigmoid unit and the loss in float32: bfloat16 rounds a confidence near 1 by 0.004
            return 0.5 * (w * (self.output(code.to(self.head.weight.dtype)) - y).pow(2)).sum() / x.shape[0]

        if solver == "gram":
            layers = list(trained.children())  # the first trained Linear, its Sigmoid, the layers above
            first = layers[0]
            assert isinstance(first, nn.Linear)
            loss = gram_descent(first, nn.Sequential(*layers[1:]), list(self.head.named_parameters()), x, loss_of,
                                iterations, learning_rate, weight_decay, low)
            return float(loss)
        # weight decay goes by the parameter's name ending (weight / bias), so local names do
        opt = weight_decay_sgd([*trained.named_parameters(), *self.head.named_parameters()],
                               learning_rate, weight_decay, fused=True)
        loss = torch.zeros(())
        with torch.enable_grad():
            for _ in range(iterations):
                opt.zero_grad(set_to_none=True)
                with torch.autocast("cpu", dtype=torch.bfloat16, enabled=low):
                    code = trained(x)
                loss = loss_of(code)
                loss.backward()
                opt.step()
        return float(loss.detach())


def _gray(view: FrameView) -> torch.Tensor:
    """The frame's float32 gray image as a tensor (computed once per frame)."""
    return view.memo("autoencoder.gray", lambda: torch.from_numpy(np.ascontiguousarray(to_gray(view.image))))


def _particle_patches(view: FrameView, states: torch.Tensor) -> torch.Tensor:
    """The 32x32 gray patches of the particles ``states`` (warped once per frame for both classifiers)."""
    cached = view.memo("autoencoder.patches", lambda: [None, None])
    if cached[0] is not states:
        cached[0], cached[1] = states, warp_patches(_gray(view), states)
    return cached[1]


def _best_patch(view: FrameView, states: torch.Tensor, best: int) -> torch.Tensor:
    """The patch of particle ``best`` of ``states``: from this frame's warp when it was of these
    states, else warped alone (a cascade scored a subset; the same numbers: the warp is per particle)."""
    cached = view.memo("autoencoder.patches", lambda: [None, None])
    if cached[0] is states:
        return cached[1][best]
    return view.memo(("autoencoder.best_patch", best), lambda: warp_patches(_gray(view), states[best:best + 1])[0])


def _negatives(view: FrameView, state: torch.Tensor, count: int, generator: torch.Generator, s) -> torch.Tensor:
    """``count`` negative patches around ``state`` (III.C), drawn once per frame for both classifiers."""
    key = ("autoencoder.negatives", tuple(state.tolist()), count)
    return view.memo(key, lambda: warp_patches(_gray(view), negative_states(
        state, count, generator, s.negative_spread, s.negative_min_shift, s.negative_scale_std)))


class AutoencoderResources:
    """What a tracker's auto-encoder classifiers share: the offline-trained ``networks`` and the
    queue that batches their fine-tunings (``tuning``; used with ``autoencoder.tune_solver = "joint"``)."""

    def __init__(self, networks: Autoencoders, tuning: JointTuning):
        self.networks = networks
        self.tuning = tuning


class AutoencoderClassifier(Classifier):
    """The ``gray`` or ``gradient`` classifier of the paper (module docstring)."""

    sections = (AutoencoderConfig,)

    def __init__(self, name: str, config: Settings, generator: torch.Generator,
                 resources: AutoencoderResources | None = None):
        super().__init__(name, config, generator, resources)
        self.channel = Channel(name)
        self.settings = config.autoencoder
        #: ``autoencoder.precision`` / ``tune_precision`` with "auto" resolved for this CPU
        self.precision = resolve_precision(self.settings.precision)
        self.tune_precision = resolve_precision(self.settings.tune_precision)
        # drawn now, in the order the classifiers are built, so that the generator's sequence
        # does not depend on which classifiers run (caf-gray builds both, runs one)
        self._head = head_init(generator)
        if resources is not None:  # built for a new target: what an interrupted frame queued is of old networks
            resources.tuning.clear()
        self.net: EncoderClassifier | None = None
        self.pool: SamplePool | None = None

    @classmethod
    def settings_in_force(cls, config):
        """``autoencoder.precision`` / ``tune_precision`` where the config says "auto": what they
        resolve to here, as ``"float32 (auto)"``."""
        a = config.autoencoder
        return {f"autoencoder.{key}": f"{resolve_precision(value)} (auto)"
                for key, value in (("precision", a.precision), ("tune_precision", a.tune_precision))
                if value == "auto"}

    @classmethod
    def load(cls, config, names):
        a = config.autoencoder
        if "bfloat16" in (a.precision, a.tune_precision) and not bfloat16_is_native():  # forced, not "auto"
            why = capped_below_bfloat16() or "this CPU has no bfloat16 units (AVX-512-BF16, AMX)"
            warn_once("bfloat16-emulated", f"bfloat16 is emulated here ({why}) and slower than float32: "
                      "autoencoder.precision=auto and tune_precision=auto choose float32")
        return AutoencoderResources(Autoencoders(a.weights, tuple(names)), JointTuning(tuple(names)))

    def _fine_tune(self, positives: torch.Tensor, negatives: torch.Tensor, iterations: int, lr: float) -> None:
        assert self.net is not None
        patches = torch.cat([positives, negatives])
        labels = torch.cat([torch.ones(len(positives)), torch.zeros(len(negatives))])
        s = self.settings
        x = channel_features(patches, self.channel)
        if s.tune_solver == "joint":  # with the other auto-encoder classifier's, once it has asked too
            self.resources.tuning.submit(self.channel, self.net, x, labels, iterations, lr, s.weight_decay,
                                         self.tune_precision == "bfloat16")
            return
        self.net.fine_tune(x, labels, iterations, lr, s.weight_decay, precision=self.tune_precision,
                           solver=s.tune_solver)

    def start(self, view, box):
        """III.B: the offline-trained encoder, fine-tuned on the first frame's samples."""
        s = self.settings
        state = box_to_state(box)
        self.net = EncoderClassifier(self.resources.networks.network(self.channel), self._head)
        positives = view.memo(("autoencoder.first_positives", s.init_positives), lambda: warp_patches(
            _gray(view), first_frame_positive_states(state, s.init_positives)))
        negatives = _negatives(view, state, s.init_negatives, self.generator, s)
        self._fine_tune(positives, negatives, s.init_iterations, s.init_learning_rate)
        first = view.memo("autoencoder.first_patch", lambda: warp_patches(_gray(view), state[None])[0])
        self.pool = SamplePool(first, s.num_positives, long_term=positives if s.keep_first_positives else None)
        self._last_tune = view.number  # the first frame's fine-tuning (autoencoder.tune_interval)

    def score(self, view, states):
        assert self.net is not None
        feats = channel_features(_particle_patches(view, states), self.channel)
        return self.net.confidence(feats, self.precision)

    def learn(self, view, estimate, step: LearnStep) -> bool:
        """III.C: the estimate's patch joins the positives; below tau, fine-tune on them and new
        negatives (at most once per ``autoencoder.tune_interval`` frames; 1 = every such frame)."""
        assert self.pool is not None
        s = self.settings
        if step.best is not None:
            patch = _best_patch(view, step.states, step.best)
        else:
            patch = view.memo("autoencoder.estimate_patch", lambda: warp_patches(_gray(view), estimate[None])[0])
        self.pool.add(patch.clone())  # a copy: a view would keep all N patches alive
        if not step.fine_tune or view.number - self._last_tune < s.tune_interval:
            return False
        self._last_tune = view.number
        negatives = _negatives(view, estimate, s.num_negatives, self.generator, s)
        self._fine_tune(self.pool.positives(), negatives, s.iterations, s.learning_rate)
        return True

    @classmethod
    def learn_together(cls, members):
        """``autoencoder.tune_solver = "joint"``: the fine-tunings the members queued on this frame
        (:meth:`start`, :meth:`learn`) and not yet run are run now, the gray and gradient networks' in
        one batched pass (:class:`~caftrack.classifiers.autoencoder.joint_descent.JointTuning`, which
        runs the batch by itself once every running channel has asked: this flushes a lone request);
        with the other solvers each fine-tuned on its own already. The members share one tracker's
        resources, so one queue."""
        if members and members[0].resources is not None:
            members[0].resources.tuning.flush()
