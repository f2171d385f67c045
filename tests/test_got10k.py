"""got10k's own ExperimentOTB runs a caftrack tracker (caftrack.integrations.got10k), and its
scores sit within the difference measured in docs/got10k-vs-otb-toolkit.md of ``caftrack score``
on the same result files."""

from __future__ import annotations

import contextlib
import io
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("got10k", reason="got10k not installed (pip install 'caftrack[toolkits]')")

from caftrack.bench.scoring import score_results_dir  # noqa: E402
from caftrack.integrations.got10k import Got10kOTBDataset, Got10kTracker, experiment, local_otb_experiment  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"
#: docs/got10k-vs-otb-toolkit.md: on result files without NaN or zero-size rows, got10k's and the
#: toolkit's AUC differ by at most 0.00035 per target (threshold bits and IoU rounding; 591
#: published targets), precision at 20 px not at all
AUC_BOUND = 0.00035


def test_pil_to_bgr():
    from PIL import Image

    rgb = np.zeros((4, 5, 3), np.uint8)
    rgb[..., 0] = 200  # red
    bgr = Got10kTracker.to_bgr(Image.fromarray(rgb))
    assert bgr.shape == (4, 5, 3) and bgr.dtype == np.uint8
    assert (bgr[..., 2] == 200).all() and (bgr[..., :2] == 0).all()
    gray = Got10kTracker.to_bgr(Image.fromarray(np.full((3, 3), 7, np.uint8)))
    assert gray.shape == (3, 3, 3) and (gray == 7).all()


@pytest.mark.slow
def test_experiment_otb_runs_caf_and_scores_like_caftrack(shared_dir, tmp_path):
    """ExperimentOTB (got10k's OTB reader without the download, its run loop and report())
    runs CAF on two shared sequences; got10k's scores equal caftrack's within the bound."""
    otb = shared_dir / "data" / "otb"
    names = ["Crossing", "Football1"]
    exp = local_otb_experiment(otb / "sequences", tmp_path / "results", tmp_path / "reports", names=names)
    assert exp.dataset.seq_names == names  # the reader found exactly the linked sequences
    tracker = Got10kTracker("caf[particles.num_particles=200]", threads=1)
    with contextlib.redirect_stdout(io.StringIO()):
        exp.run(tracker)
        perf = exp.report([tracker.name])[tracker.name]
    results = tmp_path / "results" / "OTB2015" / tracker.name
    assert sorted(p.name for p in results.glob("*.txt")) == ["Crossing.txt", "Football1.txt"]
    assert (tmp_path / "reports" / "OTB2015" / tracker.name / "success_plots.png").is_file()
    ours = score_results_dir(results, otb / "annotations", subset=names)
    for n in names:
        g, c = perf["seq_wise"][n], ours.sequences[n]
        assert abs(g["success_score"] - c.auc) <= AUC_BOUND, n
        assert abs(g["precision_score"] - c.precision20) < 1e-12, n
    o = ours.overall()
    assert abs(perf["overall"]["success_score"] - o.auc) <= AUC_BOUND
    # and CAF followed the targets (a box left where it started scores far lower on both)
    assert o.auc > 0.4 and o.precision20 > 0.6, (o.auc, o.precision20)


def test_report_on_published_results_explains_the_difference(shared_dir, tmp_path):
    """TLD's published files mark lost frames NaN: the toolkit carries the previous box over
    them, got10k scores them as failures. After the toolkit's repair, got10k agrees."""
    from caftrack.bench.scoring import _repair
    from caftrack.foundation.boxes import from_otb, to_otb
    from caftrack.io.results import read_boxes

    otb = shared_dir / "data" / "otb"
    names = ["CarScale", "Deer", "Football1"]  # TLD marks 94, 37 and 38 frames NaN there
    dataset = Got10kOTBDataset.from_annotations(otb / "annotations", names)
    res = tmp_path / "results" / "OTBlocal"
    for t, fix in (("TLD", False), ("TLD-repaired", True)):
        (res / t).mkdir(parents=True)
        for n in names:
            src = otb / "results" / "TLD" / f"{n}.txt"
            if fix:
                gt0 = np.array([from_otb(b) for b in dataset[n][1]])
                boxes = np.array([to_otb(b) for b in _repair(read_boxes(src), gt0)])
                np.savetxt(res / t / f"{n}.txt", boxes, fmt="%.4f", delimiter=",")
            else:
                shutil.copyfile(src, res / t / f"{n}.txt")
    exp = experiment(dataset, tmp_path / "results", tmp_path / "reports")
    with contextlib.redirect_stdout(io.StringIO()):
        perf = exp.report(["TLD", "TLD-repaired"])
    ours = score_results_dir(otb / "results" / "TLD", otb / "annotations", subset=names)
    raw, fixed, toolkit = perf["TLD"]["overall"], perf["TLD-repaired"]["overall"], ours.overall()
    assert raw["success_score"] < toolkit.auc - 0.01  # NaN rows count against TLD in got10k
    assert abs(fixed["success_score"] - toolkit.auc) <= AUC_BOUND
    assert abs(fixed["precision_score"] - toolkit.precision20) < 1e-12


@pytest.mark.slow
def test_dataset_object_over_caftrack_sequences(tmp_path):
    """ExperimentOTB over a dataset object of caftrack sequences (the bundled clip): its run loop
    feeds the wrapper PIL images, and the boxes follow the car."""
    from caftrack.bench.datasets import load_folder_sequence

    seq = load_folder_sequence(CLIP / "img", CLIP / "groundtruth_rect.txt", name="CarDark-100")
    exp = experiment(Got10kOTBDataset.from_sequences([seq]), tmp_path / "r", tmp_path / "p")
    tracker = Got10kTracker("opencv-kcf")
    with contextlib.redirect_stdout(io.StringIO()):
        exp.run(tracker)
        perf = exp.report([tracker.name])[tracker.name]
    boxes = np.loadtxt(tmp_path / "r" / "OTBlocal" / "opencv-kcf" / "CarDark-100.txt", delimiter=",")
    assert boxes.shape == (100, 4)
    np.testing.assert_allclose(boxes[0], np.loadtxt(CLIP / "groundtruth_rect.txt", delimiter=",")[0])
    assert perf["overall"]["success_score"] > 0.6 and perf["overall"]["speed_fps"] > 0


@pytest.mark.slow
def test_the_docs_got10k_snippet_runs_and_prints_no_missing_sequence_warnings(shared_dir, tmp_path):
    """Issue 16 case 8: the got10k snippet of docs/toolkits.md (the README's until issue 30), run as
    written (the data path pointed at the shared folder), tracks both sequences and reports without
    got10k's ~96 'sequence X not exists' lines (which its own OTB reader prints for every OTB-2015
    sequence it does not find)."""
    import re
    import subprocess
    import sys

    page = (ROOT / "docs" / "toolkits.md").read_text()
    block = re.search(r"## got10k toolkit\n\n```python\n(.*?)```", page, re.S).group(1)
    code = block.replace('"../shared/', f'"{shared_dir}/')
    assert code != block  # it reads the shared data
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "not exists" not in proc.stdout + proc.stderr
    assert len(proc.stdout.splitlines()) < 20, proc.stdout
    results = sorted(p.name for p in (tmp_path / "results").rglob("*.txt") if "times" not in p.parts)
    assert results == ["Crossing.txt", "Football1.txt"]
    assert list((tmp_path / "reports").rglob("performance.json"))
