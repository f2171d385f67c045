#!/usr/bin/env python
"""The caf-plus ablation table (or ``--per-sequence`` scores) from ``caftrack bench`` run folders.

    python benchmarks/ablation_table.py RUNS [RUNS ...] --root ../shared/data/otb/sequences \
        [--trackers caf-plus,'caf-plus[velocity=0.0]',...] [--labels FILE.tsv] [--per-sequence | --oracle]

For every tracker found (or named) in the run folders: OPE success AUC and precision at 20 px,
the mean over the sequences for each seed, then the mean and the sample std over the seeds, on
all sequences and on the splits of docs/splits.md: the tuning split (13), the validation split
(10), and the validation split's two parts, the four vehicle sequences (Car4, CarDark, CarScale,
Suv) and the six new ones. Sequences outside both splits count in "all" only. Then, per set, the
robustness (:mod:`caftrack.bench.robustness`): how many targets each tracker ends below 0.40 AUC
(mean over its seeds), its worst three, and which of its failures another tracker of the table
holds at 0.55 or more. Markdown on stdout. ``--labels`` maps a tracker name to a label (``name<TAB>label`` lines).

``--oracle`` prints instead, per set, each tracker's AUC / P@20 (the mean over its seeds) beside two
upper bounds on choosing between the trackers (:mod:`caftrack.bench.oracle`): the per-sequence
oracle (on each sequence the best tracker's seed-mean AUC, and separately the best seed-mean P@20)
and the per-frame oracle (on each frame the box that overlaps the truth most; for seed k, each
tracker's seed k modulo its number of seeds, so a deterministic tracker's one seed pairs with all).

Every tracker is scored on the same sequences: those of the run folders that each of them has
results for with every seed (ground truth from ``--root``). When some are missing (a run on a
subset, an unfinished run) the table is of the rest and a note on stderr names what is left out;
no sequence in common, an unknown tracker, a missing folder or sequence is a one-line error (exit
status 2).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from caftrack.bench.datasets import load_otb_sequence  # noqa: E402
from caftrack.bench.formats import find_results_file  # noqa: E402
from caftrack.bench.layout import job_dir, list_seeds, result_names, run_trackers  # noqa: E402
from caftrack.bench.oracle import frame_oracle, sequence_oracle  # noqa: E402
from caftrack.bench.robustness import robustness  # noqa: E402
from caftrack.bench.scoring import score_folder  # noqa: E402
from caftrack.foundation.errors import CaftrackError, DatasetError  # noqa: E402
from caftrack.registry import check_names, split_top_level  # noqa: E402

#: docs/splits.md
TUNING = ("Couple", "Crossing", "Deer", "Dog1", "FaceOcc1", "Football1", "Freeman1", "Girl", "Jumping",
          "MotorRolling", "Skiing", "Subway", "Woman")
VEHICLES = ("Car4", "CarDark", "CarScale", "Suv")
NEW = ("Bird1", "BlurBody", "Dog", "KiteSurf", "Soccer", "Surfer")
VALIDATION = VEHICLES + NEW


def split_of(name: str) -> str:
    return ("tuning" if name in TUNING else "validation (vehicle)" if name in VEHICLES
            else "validation (new)" if name in NEW else "-")


def seed_scores(runs: Path, tracker: str, gt: dict) -> list:
    """One :class:`~caftrack.bench.scoring.TrackerScore` per seed of ``tracker`` in ``runs``."""
    return [score_folder(job_dir(runs, tracker, k), gt, {}, tracker, seed=k) for k in list_seeds(runs, tracker)]


def seed_means(per_seed: list, names: list[str]) -> np.ndarray:
    """``(seeds, 2)`` mean AUC and P@20 over ``names`` for each seed (``(0, 2)`` without names)."""
    if not names:
        return np.zeros((0, 2))
    return np.asarray([[np.mean([ts.sequences[n].auc for n in names]),
                        np.mean([ts.sequences[n].precision20 for n in names])] for ts in per_seed])


def sequence_means(per_seed: list, names) -> dict[str, tuple[float, float]]:
    """Each sequence of ``names``: its AUC and P@20, each the mean over the seeds of ``per_seed``."""
    return {n: (float(np.mean([ts.sequences[n].auc for ts in per_seed])),
                float(np.mean([ts.sequences[n].precision20 for ts in per_seed]))) for n in names}


def cell(v: np.ndarray, j: int) -> str:
    if v.size == 0 or not np.isfinite(v[:, j]).all():
        return "-"
    return f"{v[:, j].mean():.3f} ± {v[:, j].std(ddof=1) if len(v) > 1 else 0:.3f}"


def covered(found: dict, names: list[str], sequences: list[str]) -> tuple[list[str], dict[str, list[str]]]:
    """The sequences every tracker of ``names`` has results for with each of its seeds, and per
    tracker the ones it lacks."""
    lacks = {t: [n for n in sequences
                 if not all(find_results_file(job_dir(found[t], t, k), n) for k in list_seeds(found[t], t))]
             for t in names}
    return [n for n in sequences if not any(n in miss for miss in lacks.values())], lacks


def per_sequence(found: dict, names: list[str], gt: dict, labels: dict) -> None:
    """One row per sequence (tuning split marked), cells ``AUC / P@20`` averaged over the seeds."""
    cells = {}
    for t in names:
        cells[t] = sequence_means(seed_scores(found[t], t, gt), gt)
    print("| sequence | split | " + " | ".join(labels.get(t, t) for t in names) + " |")
    print("| --- | --- |" + " --- |" * len(names))
    for n in sorted(gt, key=lambda s: (split_of(s), s)):
        print(f"| {n} | {split_of(n)} | " + " | ".join(f"{cells[t][n][0]:.3f} / {cells[t][n][1]:.3f}" for t in names)
              + " |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--root", required=True, type=Path)
    ap.add_argument("--trackers", default=None)
    ap.add_argument("--labels", type=Path, default=None)
    what = ap.add_mutually_exclusive_group()
    what.add_argument("--per-sequence", action="store_true",
                      help="instead: one row per sequence, mean AUC / P@20 over the seeds for each tracker")
    what.add_argument("--oracle", action="store_true",
                      help="instead: per set, each tracker beside the per-sequence and per-frame oracles over them")
    args = ap.parse_args(argv)
    try:
        table(args)
    except CaftrackError as exc:
        print(f"ablation_table: error: {exc}", file=sys.stderr)
        return 2
    return 0


def table(args: argparse.Namespace) -> None:
    for r in args.runs:
        if not r.is_dir():
            raise DatasetError(f"run folder {r} not found")
    labels = {}
    if args.labels:
        for line in args.labels.read_text().splitlines():
            if "\t" in line:
                k, v = line.split("\t", 1)
                labels[k] = v
    found = {t: r for r in args.runs for t in run_trackers(r)}
    names = check_names(split_top_level(args.trackers)) if args.trackers else list(found)
    unknown = [t for t in names if t not in found]
    if unknown:
        raise DatasetError(f"no results of {', '.join(unknown)} in {', '.join(map(str, args.runs))} "
                           f"(trackers there: {', '.join(found) or 'none'})")
    if not names:
        raise DatasetError(f"no tracker results in {', '.join(map(str, args.runs))}")
    in_runs = sorted({n for t in names for k in list_seeds(found[t], t) for n in result_names(job_dir(found[t], t, k))})
    common, lacks = covered(found, names, in_runs)
    if not common:
        raise DatasetError(f"no sequence has results from every tracker (and seed) in {', '.join(map(str, args.runs))}")
    left_out = [n for n in in_runs if n not in common]
    if left_out:
        who = "; ".join(f"{t} lacks {', '.join(miss)}" for t, miss in lacks.items() if miss)
        print(f"note: scored on {len(common)} of the {len(in_runs)} sequences in the runs; left out "
              f"{', '.join(left_out)} ({who})", file=sys.stderr)
    seqs = {n: load_otb_sequence(args.root, n, attributes=None) for n in common}
    gt = {n: seqs[n].ground_truth for n in common}
    all_names = sorted(gt)
    groups = {"all": all_names, "tuning": [n for n in all_names if n in TUNING],
              "validation": [n for n in all_names if n in VALIDATION],
              "vehicles": [n for n in all_names if n in VEHICLES], "new": [n for n in all_names if n in NEW]}
    if args.per_sequence:
        per_sequence(found, names, gt, labels)
        return
    if args.oracle:
        oracles(found, names, gt, groups, labels)
        return
    print("| tracker | seeds | " + " | ".join(f"{g} {len(ns)}: AUC | P@20" for g, ns in groups.items()) + " |")
    print("| --- | --- |" + " --- | --- |" * len(groups))
    mean_auc = {}
    for t in names:
        per = seed_scores(found[t], t, gt)
        means = [seed_means(per, ns) for ns in groups.values()]
        print(f"| {labels.get(t, f'`{t}`')} | {len(means[0])} | "
              + " | ".join(f"{cell(m, 0)} | {cell(m, 1)}" for m in means) + " |")
        mean_auc[t] = {n: v[0] for n, v in sequence_means(per, all_names).items()}
    print()
    print("| tracker | " + " | ".join(f"{g} {len(ns)}: robustness" for g, ns in groups.items()) + " |")
    print("| --- |" + " --- |" * len(groups))
    for t in names:
        others = [mean_auc[o] for o in names if o != t]
        cells = []
        for ns in groups.values():
            r = robustness(mean_auc[t], others, names=ns)
            held = f"; held by another: {', '.join(r.held_by_others)}" if r.held_by_others else ""
            cells.append(r.cell() + held)
        print(f"| {labels.get(t, f'`{t}`')} | " + " | ".join(cells) + " |")


def oracles(found: dict, names: list[str], gt: dict, groups: dict, labels: dict) -> None:
    """Per set: each tracker's seed-mean AUC / P@20, the per-sequence and the per-frame oracle (module docstring)."""
    per = {t: seed_scores(found[t], t, gt) for t in names}
    mean = {t: sequence_means(per[t], gt) for t in names}
    seeds = max(len(v) for v in per.values())
    frame = {n: [frame_oracle([per[t][k % len(per[t])].sequences[n] for t in names]) for k in range(seeds)]
             for n in gt}
    print("| set | " + " | ".join(labels.get(t, f"`{t}`") for t in names)
          + " | per-sequence oracle | per-frame oracle |")
    print("| --- |" + " --- |" * (len(names) + 2))
    for g, ns in groups.items():
        if not ns:
            continue
        cells = [f"{np.mean([mean[t][n][0] for n in ns]):.3f} / {np.mean([mean[t][n][1] for n in ns]):.3f}"
                 for t in names]
        by_seq = [np.mean([sequence_oracle({t: mean[t][n][j] for t in names})[1] for n in ns]) for j in (0, 1)]
        by_frame = [np.mean([np.mean([f.auc for f in frame[n]]) for n in ns]),
                    np.mean([np.mean([f.precision20 for f in frame[n]]) for n in ns])]
        print(f"| {g} {len(ns)} | " + " | ".join(cells) + f" | {by_seq[0]:.3f} / {by_seq[1]:.3f} | "
              f"{by_frame[0]:.3f} / {by_frame[1]:.3f} |")


if __name__ == "__main__":
    sys.exit(main())
