"""``caftrack train``: offline training of the two auto-encoders (paper III.A, IV.A)."""

from __future__ import annotations

import shlex
import sys

import click


class TqdmProgress:
    """A progress bar per channel showing stage, epoch and the current batch loss (picklable for workers)."""

    def __init__(self, channel, cfg, n, position=0):
        from tqdm import tqdm

        stages = 2 if cfg.schedule == "layerwise" else 1
        self.bar = tqdm(total=cfg.epochs * -(-n // cfg.batch_size) * stages, desc=f"train {channel}", unit="batch",
                        dynamic_ncols=True, position=position, mininterval=2.0, disable=None)

    def __call__(self, channel, stage, epoch, loss):
        self.bar.update(1)
        if self.bar.n % 100 == 0:
            self.bar.set_postfix(stage=stage + 1, epoch=epoch + 1, loss=f"{loss:.3f}", refresh=False)

    def close(self):
        self.bar.close()


@click.command()
@click.option("--images", required=True, type=click.Path(),
              help="A .zip, a folder of images, or a .npy (N,32,32[,3]) array.")
@click.option("--out", "out_dir", required=True, type=click.Path(),
              help="Output folder (weights, model card, checkpoints).")
@click.option("--prefix", default=None, help="Keep only zip members / paths starting with this (e.g. train/).")
@click.option("--epochs", default=20, show_default=True, help="Epochs (paper IV.A: 20).")
@click.option("--batch-size", default=100, show_default=True, help="Mini-batch (paper IV.A: 100).")
@click.option("--lr", default=1.0, show_default=True, help="Learning rate (paper IV.A: 1).")
@click.option("--weight-penalty", default=1e-4, show_default=True, help="L2 weight penalty (paper IV.A: 1e-4).")
@click.option("--momentum", default=0.5, show_default=True, help="Momentum (gap: DeepLearnToolbox default).")
@click.option("--views", default=300_000, show_default=True, help="Training views (paper III.A: 0.3 million).")
@click.option("--holdout", default=1000, show_default=True, help="Images held out to measure reconstruction error.")
@click.option("--seed", default=0, show_default=True)
@click.option("--channels", default="gray,gradient", show_default=True)
@click.option("--dtype", type=click.Choice(["float32", "float16"]), default="float32", show_default=True,
              help="Precision of the written weights (the shipped ones are float16).")
@click.option("--schedule", type=click.Choice(["layerwise", "end-to-end"]), default="layerwise", show_default=True,
              help="Greedy layer-wise (stacked auto-encoders, as DLT) or the whole network at once.")
@click.option("--threads", default=1, show_default=True,
              help="Torch threads per channel. Part of the result (float sums depend on it): the same seed, "
              "input and --threads give the same weights, byte for byte.")
@click.option("--precision", type=click.Choice(["float32", "bfloat16"]), default="float32", show_default=True,
              help="Precision of the matrix products (bfloat16: autocast, float32 weights and optimiser).")
@click.option("--parallel/--sequential", default=False, show_default=True,
              help="Train the two channels in two processes at once (same weights as --sequential).")
@click.option("--resume/--no-resume", default=True, show_default=True, help="Continue from OUT's checkpoints.")
def train(images, out_dir, prefix, epochs, batch_size, lr, weight_penalty, momentum, views, holdout, seed, channels,
          dtype, schedule, threads, precision, parallel, resume):
    """Train the gray and gradient auto-encoders and write .safetensors + a JSON model card."""
    import torch

    from ..training.train import TrainConfig, train_autoencoders

    cfg = TrainConfig(epochs=epochs, batch_size=batch_size, learning_rate=lr, weight_penalty=weight_penalty,
                      momentum=momentum, schedule=schedule, num_views=views, holdout=holdout, seed=seed,
                      threads=threads, precision=precision,
                      channels=tuple(c.strip() for c in channels.split(",") if c.strip()))

    path = train_autoencoders(images, out_dir, cfg, prefix=prefix,
                              dtype=torch.float16 if dtype == "float16" else torch.float32, resume=resume,
                              progress_factory=TqdmProgress, parallel=parallel,
                              command="caftrack train " + shlex.join(sys.argv[2:] if len(sys.argv) > 2 else []))
    import json

    card = json.loads(path.with_suffix(".json").read_text())
    click.echo(f"wrote {path} and {path.with_suffix('.json')} in {card['wall_seconds']:.0f} s "
               f"(wall time, recorded in the card)")
