"""The classifier interface is open: a classifier defined here, with its settings section beside
it and one registration call, joins caf-plus's fusion (M = 6), with its settings in every config,
its weight in the results, the log and the CLI, and only its own settings handed to it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import torch

from caftrack import CAFConfig
from caftrack.classifiers.base import CLASSIFIERS, Classifier, register_classifier
from caftrack.cli import main
from caftrack.foundation.errors import ConfigError
from caftrack.foundation.settings import Section, setting
from caftrack.io.frames import open_source
from caftrack.io.run_loop import run_tracker
from caftrack.io.track_log import read_track_log
from caftrack.registry import make_tracker

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"
SIX = "caf-plus[classifiers=(gray,gradient,dcf,color,siamese,center)]"


@dataclass(frozen=True)
class CenterConfig(Section):
    """The toy classifier's settings: its std in units of the target's first size."""

    KEY = "center"
    width: float = setting(1.0, 0.0, 10.0, lo_open=True)


class CenterPrior(Classifier):
    """A Gaussian prior on the particles' distance to the motion model's prediction, std
    ``center.width`` x the target's first size. It learns nothing."""

    sections = (CenterConfig,)
    handed: tuple[str, ...] = ()
    widths: list[float] = []

    def start(self, view, box):
        CenterPrior.handed = self.config.keys()
        CenterPrior.widths.append(self.config.center.width)
        self.size = self.config.center.width * float(box[2] * box[3]) ** 0.5

    def score(self, view, states):
        d2 = ((states[:, :2] - view.prediction[:2]) ** 2).sum(1)
        return torch.exp(-d2 / (2 * self.size**2)).float()

    def learn(self, view, estimate, step):
        return False


@pytest.fixture
def center():
    register_classifier("center", CenterPrior)  # the one registration call
    yield
    CLASSIFIERS.pop("center")


def test_unregistered_classifier_is_a_config_error():
    with pytest.raises(ConfigError, match="classifiers must be distinct names of gray, gradient"):
        make_tracker(SIX)
    with pytest.raises(ConfigError, match="no section 'center'"):
        CAFConfig().replace(center__width=2.0)


def test_its_settings_are_typed_checked_and_in_every_config(center):
    cfg = CAFConfig.plus(classifiers=("gray", "gradient", "dcf", "color", "siamese", "center"))
    assert cfg.center == CenterConfig() and cfg.replace(center__width=2.5).center.width == 2.5
    assert cfg.to_dict()["center"] == {"width": 1.0}
    with pytest.raises(ConfigError, match=r"center.width must be in \(0, 10\], got 0.0"):
        cfg.replace(center__width=0.0)
    assert make_tracker(SIX, threads=1).config.center.width == 1.0
    assert make_tracker("caf-plus[center.width=3.0]").config.center.width == 3.0


def test_a_classifier_is_handed_its_own_settings_only(center):
    settings = CAFConfig().settings_for(CenterPrior)
    assert settings.keys() == ("center",)
    with pytest.raises(AttributeError, match="'siamese' was not handed"):
        settings.siamese  # noqa: B018
    siamese = CAFConfig().settings_for(CLASSIFIERS["siamese"])
    assert siamese.keys() == ("siamese", "recovery", "motion")


def test_a_sixth_classifier_joins_the_fusion(center, tmp_path):
    tracker = make_tracker(SIX, threads=1)
    assert tracker.classifier_names == ("gray", "gradient", "dcf", "color", "siamese", "center")
    run = run_tracker(tracker, open_source(CLIP), None, max_frames=30, log_path=tmp_path / "log.csv", progress=False)
    assert run.error is None and run.n_frames == 30
    assert CenterPrior.handed == ("center",)
    weights = np.array([[r.weights[n] for n in tracker.classifier_names] for r in run.rows[1:]])
    assert weights.shape == (29, 6) and np.allclose(weights.sum(1), 1.0)
    assert (weights[:, 5] > 0.01).any()  # Eq. (4)-(5) give the prior a share of the fusion
    assert run.mean_iou > 0.8
    header = (tmp_path / "log.csv").read_text().splitlines()[0]
    assert header.endswith(",weight_dcf,weight_color,weight_siamese,weight_center,present")  # caf-plus answers
    # its scores move the particles: the same seed without it gives other boxes
    five = run_tracker(make_tracker("caf-plus", threads=1), open_source(CLIP), None, max_frames=30, progress=False)
    assert [r.box for r in five.rows] != [r.box for r in run.rows]
    # a variant's value of its setting reaches it (a wider prior ranks the particles alike, so
    # Eq. 4-5's weights, which see only the top 10%'s spread, are the same: its value is checked)
    CenterPrior.widths.clear()
    run_tracker(make_tracker(SIX[:-1] + ",center.width=5.0]", threads=1), open_source(CLIP), None,
                max_frames=2, progress=False)
    assert CenterPrior.widths == [5.0]


def test_the_cli_tracks_with_it(center, tmp_path, capfd):
    log = tmp_path / "c.csv"
    code = main(["track", str(CLIP), "--tracker", SIX, "--frames", "8", "--log", str(log)])
    assert code == 0, capfd.readouterr().err
    rows = read_track_log(log)
    assert len(rows) == 8 and all(0 <= r.weight_center <= 1 for r in rows[1:])
