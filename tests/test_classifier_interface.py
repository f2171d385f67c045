"""The classifier interface is open: a classifier in one file (tests/center_prior.py) plus one
registration line joins caf-plus's fusion (M = 6), with its weight in the results, the log and the CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from caftrack.cli import main
from caftrack.foundation.errors import ConfigError
from caftrack.io.frames import open_source
from caftrack.io.run_loop import run_tracker
from caftrack.io.track_log import read_track_log
from caftrack.registry import make_tracker
from caftrack.tracking.config import CLASSIFIERS, register_classifier

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"
SIX = "caf-plus[classifiers=(gray,gradient,dcf,color,siamese,center)]"


@pytest.fixture
def center():
    register_classifier("center", "center_prior:CenterPrior")  # the one registration line
    yield
    CLASSIFIERS.pop("center")


def test_unregistered_classifier_is_a_config_error():
    with pytest.raises(ConfigError, match="classifiers must be distinct names of gray, gradient"):
        make_tracker(SIX)


def test_a_sixth_classifier_joins_the_fusion(center, tmp_path):
    tracker = make_tracker(SIX, threads=1)
    assert tracker.classifier_names == ("gray", "gradient", "dcf", "color", "siamese", "center")
    run = run_tracker(tracker, open_source(CLIP), None, max_frames=30, log_path=tmp_path / "log.csv", progress=False)
    assert run.error is None and run.n_frames == 30
    weights = np.array([[r.weights[n] for n in tracker.classifier_names] for r in run.rows[1:]])
    assert weights.shape == (29, 6) and np.allclose(weights.sum(1), 1.0)
    assert (weights[:, 5] > 0.01).any()  # Eq. (4)-(5) give the prior a share of the fusion
    assert run.mean_iou > 0.8
    header = (tmp_path / "log.csv").read_text().splitlines()[0]
    assert header.endswith(",weight_dcf,weight_color,weight_siamese,weight_center")
    # its scores move the particles: the same seed without it gives other boxes
    four = run_tracker(make_tracker("caf-plus", threads=1), open_source(CLIP), None, max_frames=30, progress=False)
    assert [r.box for r in four.rows] != [r.box for r in run.rows]


def test_the_cli_tracks_with_it(center, tmp_path, capfd):
    log = tmp_path / "c.csv"
    code = main(["track", str(CLIP), "--tracker", SIX, "--frames", "8", "--log", str(log)])
    assert code == 0, capfd.readouterr().err
    rows = read_track_log(log)
    assert len(rows) == 8 and all(0 <= r.weight_center <= 1 for r in rows[1:])
