"""Offline training of the two deep auto-encoders (paper Section III.A and IV.A).

Paper defaults (IV.A): stochastic gradient descent, 20 epochs ("iteration times ... 20 in the
offline training"), mini-batch 100, learning rate 1, weight penalty 1e-4. The loss is the
DeepLearnToolbox one that DLT and CAF build on: ``0.5 * sum((x_hat - x)^2) / batch``, with
the L2 penalty added to the weight gradients only (not the biases). Gaps (docs/deviations.md):
momentum 0.5 (DeepLearnToolbox's default; the paper names none), and greedy layer-wise training
(1024-500-1024, then 500-100-500 on its codes, each for the paper's 20 epochs, then stacked), as
the stacked auto-encoders of DLT and the DeepLearnToolbox are trained; the paper does not say
how its deep auto-encoder was trained. ``schedule="end-to-end"`` trains the whole network at
once instead.

Reproducibility: every random choice (hold-out split, views, initial weights, batch order)
derives from ``seed``; each epoch's batch order is drawn from ``seed`` and the epoch number, so
resuming from a checkpoint gives the same weights as an uninterrupted run. Float sums depend on
the number of threads, so each channel trains with ``TrainConfig.threads`` (default 1) whatever
the process was set to; sequential and ``--parallel`` runs, and interrupted and uninterrupted
ones, give the same weights file byte for byte (:func:`caftrack.classifiers.autoencoder.weights.save_tensors`).
"""

from __future__ import annotations

import json
import math
import platform
import tempfile
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from safetensors.torch import load_file

from ..classifiers.autoencoder import features
from ..classifiers.autoencoder.channels import CHANNELS, Channel
from ..classifiers.autoencoder.network import LAYERS, DeepAutoEncoder
from ..classifiers.autoencoder.sgd import weight_decay_sgd
from ..classifiers.autoencoder.weights import save_autoencoders, save_tensors
from ..foundation.atomic import atomic_write_text
from ..foundation.cpu import PRECISIONS
from ..foundation.errors import CaftrackError, OutputError, TrainingError
from ..foundation.seeds import check_seed
from .data import array_digest, load_gray_images, sample_views, source_digest, split_holdout

#: TrainConfig field -> the ``caftrack train`` option that sets it (for messages)
OPTIONS = {"epochs": "--epochs", "batch_size": "--batch-size", "learning_rate": "--lr",
           "weight_penalty": "--weight-penalty", "momentum": "--momentum", "num_views": "--views",
           "crop_min": "crop_min", "holdout": "--holdout", "seed": "--seed", "channels": "--channels",
           "schedule": "--schedule", "threads": "--threads", "precision": "--precision"}


#: the most training views ``--views`` takes: 16 million 32 x 32 views are 16 GiB in memory (the
#: paper's recipe uses 0.3 million)
MAX_VIEWS = 16 * 2**20


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 20  # IV.A
    batch_size: int = 100  # IV.A
    learning_rate: float = 1.0  # IV.A
    weight_penalty: float = 1e-4  # IV.A
    momentum: float = 0.5  # gap: DeepLearnToolbox default
    num_views: int = 300_000  # III.A: 0.3 million training images
    crop_min: float = 0.75  # gap: augmentation crop side, fraction of 32 px
    holdout: int = 1000  # images set aside to measure reconstruction error
    seed: int = 0
    channels: tuple[Channel, ...] = CHANNELS
    schedule: str = "layerwise"  # gap: greedy layer-wise (DLT/DeepLearnToolbox SAE) or end-to-end
    #: torch threads per channel. Float sums depend on the thread count, and sigmoid training
    #: at learning rate 1 amplifies a last-bit difference into different weights, so the count
    #: is part of the result: training sets it (and restores the caller's afterwards) rather
    #: than inheriting whatever the process has (OMP_NUM_THREADS, the CPU affinity, another
    #: library's torch.set_num_threads).
    threads: int = 1
    #: precision of the matrix products in the forward and backward passes: "float32", or
    #: "bfloat16" (torch.autocast; AMX / AVX-512-BF16 on recent x86 CPUs; weights, gradients,
    #: momentum and the loss stay float32; and torch's fused SGD step). Same recipe either way
    #: (docs/deviations.md).
    precision: str = "float32"

    def __post_init__(self):
        object.__setattr__(self, "channels", tuple(self.channels))
        for name in ("epochs", "batch_size", "num_views", "threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise TrainingError(f"{OPTIONS[name]} must be a whole number >= 1, got {v!r}")
        if self.num_views > MAX_VIEWS:  # the views are held in memory, 1 KiB each (32 x 32 uint8)
            raise TrainingError(f"--views must be at most {MAX_VIEWS:,} (each view is held in memory, "
                                f"{MAX_VIEWS * 1024 // 2**30:,} GiB at the bound), got {self.num_views:,}")
        if isinstance(self.holdout, bool) or not isinstance(self.holdout, int) or self.holdout < 0:
            raise TrainingError(f"--holdout must be a whole number >= 0, got {self.holdout!r}")
        for name, lo, hi, lo_open, hi_open in (("learning_rate", 0.0, math.inf, True, True),
                                               ("weight_penalty", 0.0, math.inf, False, True),
                                               ("momentum", 0.0, 1.0, False, True),
                                               ("crop_min", 0.0, 1.0, True, False)):
            v = getattr(self, name)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            ok = ok and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
            if not ok:
                span = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
                raise TrainingError(f"{OPTIONS[name]} must be a finite number in {span}, got {v!r}")
        try:
            check_seed(self.seed, "--seed")
        except CaftrackError as exc:
            raise TrainingError(str(exc)) from None
        if not self.channels or len(set(self.channels)) != len(self.channels):
            raise TrainingError(f"--channels must name distinct channels from {', '.join(CHANNELS)}, "
                                f"got {','.join(self.channels) or '(none)'}")
        for c in self.channels:
            if c not in CHANNELS:
                raise TrainingError(f"unknown channel {c!r}; choose from {', '.join(CHANNELS)}")
        object.__setattr__(self, "channels", tuple(Channel(c) for c in self.channels))
        if self.precision not in PRECISIONS:
            raise TrainingError(f"--precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        if self.schedule not in SCHEDULES:
            raise TrainingError(f"unknown training schedule {self.schedule!r}; choose {' or '.join(SCHEDULES)}")


#: the training schedules :func:`stage_modules` knows
SCHEDULES = ("layerwise", "end-to-end")


@contextmanager
def torch_threads(n: int):
    """Run the block with ``n`` torch threads, then restore the caller's count."""
    saved = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(saved)


def dlt_loss(recon: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """DeepLearnToolbox's squared-error loss: ``0.5 * sum(e^2) / batch``."""
    return 0.5 * (recon - target).pow(2).sum() / target.shape[0]


def channel_features(gray: np.ndarray, channel: str) -> torch.Tensor:
    """The network input of ``channel`` for ``(N, 32, 32)`` uint8 gray images (same code as tracking)."""
    return torch.cat([features.channel_features(torch.from_numpy(gray[i:i + 20000]), channel)
                      for i in range(0, len(gray), 20000)])


def stage_modules(model: DeepAutoEncoder, schedule: str) -> list[tuple[list[torch.nn.Module], list[torch.nn.Module]]]:
    """The training stages: ``(frozen_prefix, trained_layers)`` per stage.

    ``layerwise`` (default): stage 1 trains 1024-500-1024 (encoder layer 1 + decoder layer 2)
    on the input; stage 2 trains 500-100-500 on stage 1's codes; the trained layers are then
    stacked into 1024-500-100-500-1024 - the greedy scheme of the stacked auto-encoders DLT
    and the DeepLearnToolbox use. ``end-to-end``: one stage, the whole network.
    """
    e, d = model.encoder, model.decoder
    if schedule == "end-to-end":
        return [([], [model])]
    if schedule == "layerwise":
        return [([], [e[0], e[1], d[2], d[3]]), ([e[0], e[1]], [e[2], e[3], d[0], d[1]])]
    raise TrainingError(f"unknown training schedule {schedule!r}; choose layerwise or end-to-end")


def make_optimizer(layers: list[torch.nn.Module], cfg: TrainConfig) -> torch.optim.SGD:
    return weight_decay_sgd([np_ for m in layers for np_ in m.named_parameters()], cfg.learning_rate,
                            cfg.weight_penalty, cfg.momentum, fused=cfg.precision == "bfloat16")


def _checkpoint_path(out_dir: Path, channel: str) -> Path:
    return out_dir / f"checkpoint-{channel}.safetensors"


def save_checkpoint(path: Path, model: DeepAutoEncoder, opt: torch.optim.SGD, stage: int, epoch: int,
                    losses: list[list[float]], data_digest: str) -> None:
    tensors = {f"model.{k}": v.contiguous() for k, v in model.state_dict().items()}
    for i, p in enumerate(model.parameters()):
        buf = opt.state.get(p, {}).get("momentum_buffer")
        if buf is not None:
            tensors[f"momentum.{i}"] = buf.contiguous()
    meta = {"stage": str(stage), "epoch": str(epoch), "losses": json.dumps(losses), "data_digest": data_digest}
    save_tensors(path, tensors, meta)


def load_checkpoint(path: Path, model: DeepAutoEncoder, data_digest: str) -> tuple[int, int, list[list[float]], dict]:
    """Restore ``model`` from ``path``; returns (stage, next epoch, loss curves, momentum buffers by index).

    A checkpoint of other data or settings, or one that cannot be read, raises
    :class:`TrainingError` naming it.
    """
    from safetensors import SafetensorError, safe_open

    try:
        with safe_open(str(path), "pt") as f:
            meta = f.metadata() or {}
        if meta.get("data_digest") != data_digest:
            raise CaftrackError(f"checkpoint {path} was made from other training data or settings; "
                                f"remove it or change --out")
        tensors = load_file(str(path))
        model.load_state_dict({k[len("model."):]: v for k, v in tensors.items() if k.startswith("model.")})
        momentum = {int(k.split(".")[1]): v for k, v in tensors.items() if k.startswith("momentum.")}
        return int(meta["stage"]), int(meta["epoch"]), json.loads(meta["losses"]), momentum
    except CaftrackError:
        raise
    except (SafetensorError, OSError, ValueError, KeyError, RuntimeError) as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise TrainingError(f"checkpoint {path} cannot be read ({first}); remove it to start over") from None


def reconstruction_error(model: DeepAutoEncoder, x: torch.Tensor) -> float:
    """Mean squared error per pixel of the reconstruction of ``x``."""
    with torch.no_grad():
        return float((model(x) - x).pow(2).mean())


def mean_image_error(train_x: torch.Tensor, x: torch.Tensor) -> float:
    """Error of the baseline that 'reconstructs' every input as the training mean image."""
    return float((x - train_x.mean(0, keepdim=True)).pow(2).mean())


def train_channel(x: torch.Tensor, cfg: TrainConfig, channel: str, out_dir: Path | None, digest: str,
                  progress: Callable | None = None, resume: bool = True) -> tuple[DeepAutoEncoder, list[list[float]]]:
    """Train one auto-encoder on the feature rows ``x`` (``(N, 1024)`` in [0, 1]).

    Returns the model and the per-epoch mean loss of each stage.
    """
    seed = cfg.seed * 7919 + CHANNELS.index(channel)
    model = DeepAutoEncoder(LAYERS, generator=torch.Generator().manual_seed(seed))
    stages = stage_modules(model, cfg.schedule)
    start_stage, start_epoch = 0, 0
    losses: list[list[float]] = [[] for _ in stages]
    momentum: dict[int, torch.Tensor] = {}
    ckpt = _checkpoint_path(out_dir, channel) if out_dir is not None else None
    if resume and ckpt is not None and ckpt.exists():
        start_stage, start_epoch, losses, momentum = load_checkpoint(ckpt, model, digest)
    params = list(model.parameters())
    n = x.shape[0]
    for si in range(start_stage, len(stages)):
        frozen, layers = stages[si]
        opt = make_optimizer(layers, cfg)
        if si == start_stage:
            for i, p in enumerate(params):
                if i in momentum:
                    opt.state[p]["momentum_buffer"] = momentum[i].clone()
        with torch.no_grad():  # inputs of this stage: the codes of the stages below
            inp = x
            for m in frozen:
                inp = torch.cat([m(inp[i:i + 50000]) for i in range(0, n, 50000)])
        net = torch.nn.Sequential(*layers)
        low = cfg.precision == "bfloat16"
        for epoch in range(start_epoch if si == start_stage else 0, cfg.epochs):
            order = torch.randperm(n, generator=torch.Generator().manual_seed(seed * 1000 + 100 * si + epoch))
            total, batches = 0.0, 0
            for b in range(0, n, cfg.batch_size):
                xb = inp[order[b:b + cfg.batch_size]]
                opt.zero_grad(set_to_none=True)
                with torch.autocast("cpu", dtype=torch.bfloat16, enabled=low):
                    recon = net(xb)
                loss = dlt_loss(recon.float(), xb)
                value = loss.detach().item()
                if not math.isfinite(value):  # stop now: the weights are lost from here on
                    raise TrainingError(
                        f"{channel} network, stage {si + 1}, epoch {epoch + 1}, batch {b // cfg.batch_size + 1}: "
                        f"the loss is {value}; lower the learning rate (--lr {cfg.learning_rate:g})")
                loss.backward()
                opt.step()
                total += value
                batches += 1
                if progress is not None:
                    progress(channel, si, epoch, value)
            losses[si].append(total / batches)
            if ckpt is not None:
                save_checkpoint(ckpt, model, opt, si, epoch + 1, losses, digest)
        if ckpt is not None and si + 1 < len(stages):
            save_checkpoint(ckpt, model, make_optimizer(stages[si + 1][1], cfg), si + 1, 0, losses, digest)
        del inp
    for name, p in model.named_parameters():
        if not torch.isfinite(p).all():
            raise TrainingError(f"{channel} network: parameter {name} is not finite after training; "
                                f"lower the learning rate (--lr {cfg.learning_rate:g})")
    model.eval()
    return model, losses


def prepare_views(images: str | Path, cfg: TrainConfig,
                  prefix: str | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(all images, held-out images, training views), all derived from ``cfg.seed``."""
    gray_all = load_gray_images(images, prefix)
    rng = np.random.default_rng(cfg.seed)
    train_imgs, held = split_holdout(gray_all, cfg.holdout, rng)
    views = sample_views(train_imgs, cfg.num_views, rng, cfg.crop_min)
    return gray_all, held, views


def _views_digest(views: np.ndarray, cfg: TrainConfig) -> str:
    settings = {k: v for k, v in asdict(cfg).items() if k != "channels"}
    return array_digest(views) + json.dumps(settings, sort_keys=True)


def _channel_job(images, prefix, cfg: TrainConfig, channel: str, out: Path, resume: bool,
                 position: int, progress_factory: Callable | None, views: np.ndarray | None = None,
                 held: np.ndarray | None = None) -> tuple[dict[str, torch.Tensor], list[list[float]], dict]:
    """Train one channel with ``cfg.threads`` torch threads; runs in-process or in a worker process
    (then it rebuilds the views from the seed)."""
    with torch_threads(cfg.threads):
        if views is None:
            _, held, views = prepare_views(images, cfg, prefix)
        x = channel_features(views, channel)
        progress = progress_factory(channel, cfg, x.shape[0], position) if progress_factory else None
        try:
            model, losses = train_channel(x, cfg, channel, out, _views_digest(views, cfg), progress, resume)
        finally:
            if progress is not None and hasattr(progress, "close"):
                progress.close()
        errors = {}
        if held is not None and len(held):
            hx = channel_features(held, channel)
            errors = {"holdout_mse": reconstruction_error(model, hx), "mean_image_mse": mean_image_error(x, hx)}
    return {k: v.detach().clone() for k, v in model.state_dict().items()}, losses, errors


def train_autoencoders(images: str | Path, out_dir: str | Path, cfg: TrainConfig = TrainConfig(),
                       prefix: str | None = None, dtype: torch.dtype = torch.float32, resume: bool = True,
                       progress_factory: Callable | None = None, command: str | None = None,
                       parallel: bool = False) -> Path:
    """Train both networks on ``images`` and write ``out_dir/caf-dae.safetensors`` + ``caf-dae.json``.

    ``parallel=True`` trains each channel in its own process; each channel uses
    ``cfg.threads`` torch threads either way, so the weights are the same, byte for byte. The
    JSON model card records the data source and its SHA-256, the hyper-parameters, the
    per-epoch loss curves and the final reconstruction error on held-out images. Bad input or
    hyper-parameters, and a loss that stops being finite, raise :class:`TrainingError` (the
    checkpoints of the epochs before stay in ``out_dir``).
    """
    t0 = time.time()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} is a file, not a folder")
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):  # the folder takes files: fail now, not after training
            pass
    except OSError as exc:
        raise OutputError(f"--out {out} cannot be written: {exc.strerror or exc}") from None
    try:
        gray_all, held, views = prepare_views(images, cfg, prefix)
    except BaseException:
        if created:  # bad input: leave no empty folder behind
            try:
                out.rmdir()
            except OSError:
                pass
        raise
    for leftover in list(out.glob(".checkpoint-*.tmp")) + list(out.glob(".caf-dae.*.tmp")):
        leftover.unlink(missing_ok=True)  # a killed run's half-written files
    results = {}
    if parallel and len(cfg.channels) > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(len(cfg.channels), mp_context=mp.get_context("spawn")) as pool:
            futs = {ch: pool.submit(_channel_job, images, prefix, cfg, ch, out, resume, i, progress_factory)
                    for i, ch in enumerate(cfg.channels)}
            results = {ch: f.result() for ch, f in futs.items()}
    else:
        for i, ch in enumerate(cfg.channels):
            results[ch] = _channel_job(images, prefix, cfg, ch, out, resume, i, progress_factory, views, held)
    threads = cfg.threads
    models, curves, errors = {}, {}, {}
    for ch, (state, losses, err) in results.items():
        model = DeepAutoEncoder(LAYERS)
        model.load_state_dict(state)
        models[ch], curves[ch], errors[ch] = model, losses, err
    weights_path = save_autoencoders(out / "caf-dae.safetensors", models, dtype=dtype,
                                     metadata={"format": "caftrack-dae-v1", "channels": ",".join(cfg.channels)})
    card = {
        "model": "CAF deep auto-encoders (Xin, Du, Shi, IEEE Access 2019, III.A)",
        "layers": list(LAYERS),
        "activation": "sigmoid",
        "channels": list(cfg.channels),
        "weights_file": weights_path.name,
        "weights_dtype": str(dtype).replace("torch.", ""),
        "data": {
            "source": Path(images).name,
            "sha256": source_digest(images),
            "prefix": prefix,
            "images": int(len(gray_all)),
            "holdout_images": int(len(held)),
            "training_images": int(len(gray_all) - len(held)),
            "views": int(cfg.num_views),
            "views_sha256": array_digest(views),
            "augmentation": f"first pass unchanged; then random horizontal flip + square crop of side "
                            f"U[{cfg.crop_min}, 1]*32 px resized to 32x32 (bilinear)",
        },
        "hyperparameters": asdict(cfg) | {"loss": "0.5*sum((x_hat-x)^2)/batch (DeepLearnToolbox)",
                                          "optimizer": "SGD with momentum, L2 on weights only"},
        "loss_curve": {ch: {f"stage{i + 1}": c for i, c in enumerate(curve)} for ch, curve in curves.items()},
        "reconstruction": errors,
        "environment": {"torch": torch.__version__, "numpy": np.__version__, "python": platform.python_version(),
                        "threads": threads, "parallel_channels": bool(parallel), "machine": platform.machine()},
        "wall_seconds": round(time.time() - t0, 1),
        "command": command,
    }
    atomic_write_text(out / "caf-dae.json", json.dumps(card, indent=2) + "\n")
    return weights_path
