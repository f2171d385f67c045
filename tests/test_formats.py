"""Result layouts (caftrack.bench.formats): a bench run exported to got10k's and pysot-toolkit's
layouts scores exactly as the original after ``caftrack score --format`` reads it back."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from caftrack.bench.formats import GOT10K_LEFT_OUT, export_run, file_name, target_name, times_file
from caftrack.cli import main
from caftrack.foundation.errors import DatasetError

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"


def _score_json(capsys, *args) -> dict:
    assert main(["score", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_names_both_ways():
    for ours, theirs in (("Jogging-1", "Jogging.1"), ("Skating2-2", "Skating2.2"), ("Human4-2", "Human4"),
                         ("CarDark", "CarDark")):
        assert file_name(ours, "got10k") == f"{theirs}.txt"
        assert target_name(theirs, "got10k") == ours
        assert file_name(ours, "pysot") == f"{ours}.txt" == file_name(ours, "otb")
    assert times_file("T", "Jogging-1", "got10k") == Path("T/times/Jogging.1_time.txt")
    assert times_file("T", "Jogging-1", "pysot") is None
    with pytest.raises(DatasetError):
        file_name("CarDark", "lasot")


@pytest.mark.slow
def test_bench_export_round_trip(tmp_path, capsys):
    """caftrack bench (opencv-kcf, opencv-csrt on the bundled clip) -> export -> score: same JSON."""
    runs = tmp_path / "runs"
    assert main(["bench", "--root", str(CLIP.parent), "--subset", CLIP.name, "--trackers", "opencv-kcf,opencv-csrt",
                 "--out", str(runs), "--no-progress"]) == 0
    capsys.readouterr()
    ann = tmp_path / "annotations"
    ann.mkdir()
    shutil.copyfile(CLIP / "groundtruth_rect.txt", ann / f"{CLIP.name}.txt")
    common = ["--annotations", str(ann), "--subset", CLIP.name]
    for tracker in ("opencv-kcf", "opencv-csrt"):
        original = _score_json(capsys, str(runs / tracker), *common)
        assert original["overall"]["auc"] > 0.5  # the trackers follow the car (a still box: 0.22 mean IoU)
        for fmt in ("got10k", "pysot"):
            out = tmp_path / fmt
            assert main(["export", str(runs), "--format", fmt, "--out", str(out)]) == 0
            capsys.readouterr()
            back = _score_json(capsys, str(out / tracker), *common, "--format", fmt)
            assert back["overall"] == original["overall"] and back["sequences"] == original["sequences"]
    # got10k's layout carries the seconds per frame beside the boxes
    secs = np.loadtxt(tmp_path / "got10k" / "opencv-kcf" / "times" / f"{CLIP.name}_time.txt")
    np.testing.assert_allclose(secs, np.loadtxt(runs / "opencv-kcf" / f"{CLIP.name}.times.txt"))
    assert len(secs) == 100


def test_export_names_and_tiger1_from_published(shared_dir, tmp_path, capsys):
    """Published KCF results as a run folder: Jogging-1 becomes Jogging.1 for got10k, Tiger1 (OPE
    from image 6 in the toolkit, image 1 in got10k's reader) is left out with a note, and the
    exported files score exactly as the published ones."""
    otb = shared_dir / "data" / "otb"
    names = ["Jogging-1", "Tiger1", "CarDark"]
    runs = tmp_path / "runs" / "KCF"
    runs.mkdir(parents=True)
    for n in names:
        shutil.copyfile(otb / "results" / "KCF" / f"{n}.txt", runs / f"{n}.txt")
    g = export_run(tmp_path / "runs", tmp_path / "g", "got10k")
    assert sorted(g.files["KCF"]) == ["CarDark", "Jogging-1"]
    assert any("Tiger1" in n and GOT10K_LEFT_OUT["Tiger1"] in n for n in g.notes)
    assert (tmp_path / "g" / "KCF" / "Jogging.1.txt").is_file()
    p = export_run(tmp_path / "runs", tmp_path / "p", "pysot")
    assert sorted(p.files["KCF"]) == sorted(names)
    common = ["--annotations", str(otb / "annotations")]
    ref = _score_json(capsys, str(otb / "results" / "KCF"), *common, "--subset", ",".join(names))
    back = _score_json(capsys, str(tmp_path / "p" / "KCF"), *common, "--subset", ",".join(names), "--format", "pysot")
    assert back["sequences"] == ref["sequences"] and back["overall"] == ref["overall"]
    ref2 = _score_json(capsys, str(otb / "results" / "KCF"), *common, "--subset", "Jogging-1,CarDark")
    back2 = _score_json(capsys, str(tmp_path / "g" / "KCF"), *common, "--subset", "Jogging-1,CarDark",
                        "--format", "got10k")
    assert back2["sequences"] == ref2["sequences"]
