"""``caftrack bench``: run trackers over a dataset's sequences (one-pass evaluation), resumable.

Datasets: OTB (the raw results behind the paper's Tables 1-2 / Figs. 4-5; score and lay them out
with ``caftrack report RUNS``), OTB-style folders of any name, UAV123, LaSOT, GOT-10k and VOT
(:mod:`caftrack.bench.datasets`, ``--dataset``, detected from the layout by default); after the
run, each benchmark's own measures are printed (:mod:`caftrack.bench.benchmark_scores`).
Run folder layout: :mod:`caftrack.bench.layout`; jobs, executors
and the Dask/SLURM recipe: :mod:`caftrack.bench.runner`.
"""

from __future__ import annotations

from pathlib import Path

import click

from ..foundation.errors import CaftrackError, DatasetError
from ..registry import RECOMMENDED


@click.command("bench")
@click.option("--root", required=True, type=click.Path(path_type=Path),
              help="Sequences folder: OTB (<Seq>/img, groundtruth_rect.txt) or a UAV123, LaSOT, GOT-10k or VOT "
                   "dataset folder (see --dataset).")
@click.option("--dataset", default="auto", show_default=True,
              type=click.Choice(["auto", "otb", "folders", "uav123", "lasot", "got10k", "vot"]),
              help="Layout of --root (auto: detected). Each is scored by its benchmark's measure after the run.")
@click.option("--subset", default="available", show_default=True,
              help="available (every OTB-style folder under --root, any name: img/ and a ground truth), "
                   "otb2013, otb100, or a comma list of sequence names.")
@click.option("--trackers", default=RECOMMENDED, show_default=True,
              help="Comma list of registry names (caf, caf-plus, opencv-kcf, ...) or variants with CAFConfig "
                   "overrides, e.g. 'caf[particles.num_particles=600]'.")
@click.option("--out", "runs", required=True, type=click.Path(path_type=Path), help="Run folder RUNS.")
@click.option("--seeds", default=1, show_default=True, type=int, help="Number of seeds per job (0..K-1).")
@click.option("--workers", default=1, show_default=True, type=int, help="Parallel jobs.")
@click.option("--executor", default="local", show_default=True, type=click.Choice(["local", "dask"]))
@click.option("--scheduler", default=None, help="Dask scheduler address (tcp://host:8786); default: a LocalCluster.")
@click.option("--attributes", default="otb2013", show_default=True,
              help="Attribute flags: otb2013, otb100, or a TSV file (sequence<TAB>IV<TAB>...).")
@click.option("--annotations", default=None, type=click.Path(path_type=Path),
              help="Toolkit annotations folder for sequences without ground truth.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
def bench(root, dataset, subset, trackers, runs, seeds, workers, executor, scheduler, attributes, annotations,
          no_progress):
    """Run TRACKERS on the SUBSET of ROOT into OUT; rerunning resumes (finished jobs are skipped)."""
    from ..bench.datasets import available_sequences, detect_dataset, load_dataset, load_otb
    from ..bench.runner import run_benchmark
    from ..io.otb import available_targets, canonical_target, count_images, otb2013_frames, resolve_attributes
    from ..registry import check_names, split_top_level

    given = split_top_level(trackers)
    names = _once("--trackers", given, check_names(given))
    if not names:
        raise CaftrackError("--trackers names no tracker")
    if scheduler and executor != "dask":
        raise CaftrackError("--scheduler needs --executor dask")
    if annotations is not None and not Path(annotations).is_dir():
        raise DatasetError(f"--annotations {annotations} is not a folder")
    if dataset == "auto":
        dataset = detect_dataset(root)
    if dataset not in ("otb", "folders"):
        _bench_dataset(root, dataset, subset, names, runs, seeds, workers, executor, scheduler, no_progress,
                       available_sequences, load_dataset)
        return
    attrs = resolve_attributes(attributes)
    if subset.strip() == "available":
        found, skipped = available_targets(root)
        if skipped and found:
            click.echo(f"--subset available: {len(found)} sequence(s); skipped {len(skipped)} folder(s) of {root}: "
                       + "; ".join(f"{d} ({why})" for d, why in skipped.items()), err=True)
    key = subset.strip()
    if key not in ("available", "otb2013", "otb100"):
        entries = [e for e in key.split(",") if e.strip()]
        subset = ",".join(_once("--subset", entries, [canonical_target(e) for e in entries]))
    sequences = load_otb(root, subset, attributes=attrs, annotations=annotations)
    for seq in sequences:
        unannotated = count_images(root, seq.name) - len(seq)
        if seq.name not in otb2013_frames() and unannotated > 0:  # OTB's own targets have fixed ranges
            click.echo(f"warning: sequence {seq.name}: its ground truth has {len(seq)} boxes for "
                       f"{len(seq) + unannotated} images: only the first {len(seq)} frames are benchmarked", err=True)
    meta = {
        "root": str(Path(root).resolve()),
        "dataset": dataset,
        "subset": subset,
        "attributes_source": str(attributes),
        "annotations": str(Path(annotations).resolve()) if annotations else None,
    }
    _run(run_benchmark(sequences, names, runs, seeds=seeds, workers=workers, executor=executor,
                       scheduler=scheduler, progress=not no_progress, meta=meta), runs)


def _bench_dataset(root, dataset, subset, names, runs, seeds, workers, executor, scheduler, no_progress,
                   available_sequences, load_dataset) -> None:
    """``bench`` on a UAV123, LaSOT, GOT-10k or VOT folder: its reader's sequences, the run, its measures."""
    from ..bench.benchmark_scores import format_scores, score_run
    from ..bench.runner import run_benchmark

    key = subset.strip()
    if key in ("otb2013", "otb100"):
        raise CaftrackError(f"--subset {key} names OTB targets; {root} is a {dataset} folder: give available or "
                            "sequence names")
    found, skipped = available_sequences(root, dataset)
    if skipped:
        click.echo(f"{dataset}: {len(found)} sequence(s); skipped {len(skipped)}: "
                   + "; ".join(f"{d} ({why})" for d, why in list(skipped.items())[:10]), err=True)
    if key == "available":
        chosen = None
    else:
        entries = [e.strip() for e in key.split(",") if e.strip()]
        chosen = _once("--subset", entries, entries)
        unknown = [n for n in chosen if n not in found]
        if unknown:
            raise DatasetError(f"--subset: no {dataset} sequence {unknown[0]} under {root}")
    sequences = load_dataset(root, dataset, chosen)
    meta = {"root": str(Path(root).resolve()), "dataset": dataset, "subset": subset,
            "attributes_source": None, "annotations": None}
    _run(run_benchmark(sequences, names, runs, seeds=seeds, workers=workers, executor=executor,
                       scheduler=scheduler, progress=not no_progress, meta=meta), runs)
    click.echo(format_scores(dataset, score_run(runs, names, sequences)))


def _once(option: str, given: list[str], canonical: list[str]) -> list[str]:
    """``canonical`` (the canonical names of the ``given`` entries of ``option``) without
    repeats, the first kept; a note on stderr names each entry that repeats an earlier one."""
    seen: dict[str, str] = {}
    for g, c in zip(given, canonical):
        if c in seen:
            same = f" (the same as {seen[c]!r})" if seen[c].strip() != g.strip() else ""
            click.echo(f"note: {option}: {g.strip()!r} is named again{same}; it runs once", err=True)
        else:
            seen[c] = g.strip()
    return list(seen)


def _run(summary, runs) -> None:
    """Print a finished run's summary (and what was rerun); failed jobs raise :class:`CaftrackError`
    (the CLI prints its one line and exits with status 2)."""
    rerun = summary.rerun_line()
    if rerun:
        click.echo(rerun, err=True)
    click.echo(summary.line())
    if summary.failed:
        raise CaftrackError(f"{len(summary.failed)} of {summary.total} jobs failed; "
                            f"tracebacks in {Path(runs) / 'errors.log'}")
