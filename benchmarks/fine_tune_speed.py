"""The auto-encoder classifiers' fine-tuning (paper III.B, III.C): the three solvers at two precisions.

    python benchmarks/fine_tune_speed.py [--threads 2] [--rounds 15] [--per-round 8] [--iterations 5]

The shipped gray encoder plus its sigmoid unit is fine-tuned on 21 positives and 100 negatives (the
online update's counts in caf-plus: the first frame's 10 positives, the first patch and the last ten
tracked ones; 100 negatives), CIFAR-shaped 32x32 patches drawn with a fixed seed, at the online rate
and penalty (lr 1, weight decay 2e-3). Each round times ``--per-round`` fine-tunings of each variant in
turn ("autograd" / "gram" / "joint" x float32 / bfloat16, ``autoencoder.tune_solver`` and
``tune_precision``), so that a load from another process hits all of them alike; the median of the
round medians and the range over the rounds are printed, in milliseconds, with the thread count and
whether the CPU has bfloat16 units. It also prints each variant's largest weight difference from
float32 autograd. The "pair" lines time what a tracker's frame does when both classifiers fine-tune:
the gray and the gradient network on their features of the same patches, one after the other with
"gram", in one batch with "joint" (:mod:`caftrack.classifiers.autoencoder.joint_descent`).
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from caftrack.classifiers.autoencoder.channels import Channel  # noqa: E402
from caftrack.classifiers.autoencoder.classifier import EncoderClassifier, head_init  # noqa: E402
from caftrack.classifiers.autoencoder.features import channel_features  # noqa: E402
from caftrack.classifiers.autoencoder.joint_descent import joint_descent  # noqa: E402
from caftrack.classifiers.autoencoder.weights import Autoencoders  # noqa: E402
from caftrack.foundation.cpu import bfloat16_is_native, features_line  # noqa: E402
from caftrack.tracking.malloc_tuning import keep_frame_buffers  # noqa: E402

VARIANTS = (("autograd", "float32"), ("autograd", "bfloat16"), ("gram", "float32"), ("gram", "bfloat16"),
            ("joint", "float32"), ("joint", "bfloat16"))
PAIRS = (("gram", "bfloat16"), ("joint", "bfloat16"), ("gram", "float32"), ("joint", "float32"))


def _alternate(variants, make: Callable[[], Any], run: Callable[..., None], rounds: int,
               per_round: int) -> dict[tuple[str, str], list[float]]:
    """``rounds`` rounds in which each variant in turn runs ``run(subject, *variant)`` on ``per_round``
    subjects made by ``make`` (after one warm-up each); each variant's round medians, in ms."""
    subjects = [make() for _ in range(per_round)]
    for v in variants:  # warm-up
        run(make(), *v)
    medians: dict[tuple[str, str], list[float]] = {v: [] for v in variants}
    for _ in range(rounds):
        for v in variants:
            times = []
            for subject in subjects:
                t = time.perf_counter()
                run(subject, *v)
                times.append(time.perf_counter() - t)
            medians[v].append(float(np.median(times)) * 1e3)
    return medians


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--per-round", type=int, default=8)
    ap.add_argument("--iterations", type=int, default=5)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    keep_frame_buffers()
    g = torch.Generator().manual_seed(0)
    samples = torch.rand(121, 32, 32, generator=g)
    x = channel_features(samples, Channel("gray"))
    x_gradient = channel_features(samples, Channel("gradient"))
    y = torch.cat([torch.ones(21), torch.zeros(100)])
    networks = Autoencoders(None, ("gray", "gradient"))
    base = EncoderClassifier(networks.network(Channel("gray")), head_init(g))
    base_gradient = EncoderClassifier(networks.network(Channel("gradient")), head_init(g))

    def tune(net: EncoderClassifier, solver: str, precision: str) -> None:
        net.fine_tune(x, y, args.iterations, 1.0, 2e-3, precision=precision, solver=solver)

    medians = _alternate(VARIANTS, lambda: copy.deepcopy(base), tune, args.rounds, args.per_round)
    reference = copy.deepcopy(base)
    tune(reference, *VARIANTS[0])
    print(f"# {args.iterations} iterations on {len(y)} samples, threads={torch.get_num_threads()}, "
          f"bfloat16 units={'yes' if bfloat16_is_native() else 'no'}, {args.rounds} rounds of {args.per_round}")
    print(f"# {features_line()}")
    for v in VARIANTS:
        net = copy.deepcopy(base)
        tune(net, *v)
        gap = max(float((p - q).abs().max()) for p, q in zip(net.state_dict().values(),
                                                             reference.state_dict().values()))
        r = np.array(medians[v])
        print(f"{v[0]:9s} {v[1]:9s} median {np.median(r):6.2f} ms  range {r.min():6.2f}-{r.max():6.2f}  "
              f"max |dW| from float32 autograd {gap:.1e}")

    def tune_pair(pair: tuple[EncoderClassifier, EncoderClassifier], solver: str, precision: str) -> None:
        if solver == "joint":
            joint_descent(list(pair), [x, x_gradient], [y, y], args.iterations, 1.0, 2e-3, precision == "bfloat16")
            return
        for net, features in zip(pair, (x, x_gradient)):
            net.fine_tune(features, y, args.iterations, 1.0, 2e-3, precision=precision, solver=solver)

    pair_medians = _alternate(PAIRS, lambda: (copy.deepcopy(base), copy.deepcopy(base_gradient)), tune_pair,
                              args.rounds, args.per_round)
    print("# pair: the gray and the gradient network, the same 121 patches")
    for v in PAIRS:
        r = np.array(pair_medians[v])
        how = "in one batch" if v[0] == "joint" else "one by one"
        print(f"pair {v[0]:9s} {v[1]:9s} median {np.median(r):6.2f} ms  range {r.min():6.2f}-{r.max():6.2f}  ({how})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
