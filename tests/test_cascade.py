"""``fusion.cascade``: the named classifiers score only the particles the others rank best.

* its settings are checked (names, count, rule);
* on one frame, the cascade classifiers' row is 0 outside exactly the ``cascade_keep`` particles that
  the other classifiers' fused confidence (Eq. 1-5 and 8 over them alone) ranks best, and on those it
  is what the classifier gives them when it scores every particle;
* ``cascade_keep`` >= N is full scoring, to the bit;
* on a fixed synthetic video (tests/synthetic.py, 40 frames) caf-plus with the cascade keeps the
  boxes of full scoring: mean IoU between the two tracks >= 0.85, and both hold the target (mean IoU
  with the truth >= 0.7). The bound is the stated tolerance: the cascade changes which particles the
  auto-encoders see, so their Eq. (1)-(2) spread and the fused maximum move.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from caftrack import CAFConfig, CAFTracker
from caftrack.foundation.boxes import iou_many
from caftrack.foundation.errors import ConfigError
from caftrack.tracking.fusion import fuse, fusion_weights

from synthetic import frames as synthetic_frames

FULL = {"fusion.cascade": (), "fusion.cascade_keep": 0, "threads": 1}


def test_cascade_settings_are_checked():
    with pytest.raises(ConfigError, match="cascade_keep >= 2"):
        CAFConfig.plus(fusion__cascade=("gray",), fusion__cascade_keep=0)
    with pytest.raises(ConfigError, match="'nothing', not a classifier"):
        CAFConfig.plus(fusion__cascade=("gray", "nothing"))
    # a preset's cascade survives a variant without one of its classifiers, or with none to rank
    assert CAFConfig.plus(classifiers=("gray", "dcf", "siamese")).fusion.cascade == ("gray", "gradient")
    CAFConfig().replace(fusion__cascade=("gray", "gradient"), fusion__cascade_keep=50)
    with pytest.raises(ConfigError, match="names a classifier twice"):
        CAFConfig.plus(fusion__cascade=("gray", "gray"))
    with pytest.raises(ConfigError, match="takes a name"):
        CAFConfig.plus(fusion__cascade=(1, 2))
    with pytest.raises(ConfigError, match="fusion.rule=adaptive"):
        CAFConfig.plus(fusion__rule="average")
    cfg = CAFConfig.plus()
    assert cfg.fusion.cascade == ("gray", "gradient") and cfg.fusion.cascade_keep == 30


def _started(cfg: CAFConfig, video):
    tracker = CAFTracker(cfg)
    tracker.init(video[0][0], video[0][1])
    return tracker


def test_the_cascade_scores_the_best_ranked_particles_only():
    video = list(synthetic_frames(3))
    keep = 40
    tracker = _started(CAFConfig.plus(threads=1, fusion__cascade_keep=keep), video)
    view = tracker._view(video[1][0], 2)
    running = [tracker._classifiers[i] for i in tracker._running]
    proposals = tracker._look(view, tracker._estimate, running)
    states = tracker._motion.propagate(tracker._pf, tracker._estimate, proposals)
    from caftrack.tracking.tracker import _Stopwatch

    clock = _Stopwatch()
    conf = tracker._score(view, states, clock)
    names = tracker.classifier_names
    later = [names.index("gray"), names.index("gradient")]
    first = [i for i in range(len(names)) if i not in later]
    ranked = fuse(conf[first], fusion_weights(tracker.config.fusion, states, conf[first]))
    want = set(torch.topk(ranked, keep).indices.tolist())
    for i in later:
        scored = set(torch.nonzero(conf[i]).flatten().tolist())
        assert scored == want  # a sigmoid is > 0: every kept particle has a confidence
        full = tracker._classifiers[i].score(view, states)  # the same classifier on every particle
        idx = torch.tensor(sorted(want))
        assert torch.allclose(conf[i, idx], full[idx], atol=1e-5)
        assert torch.count_nonzero(conf[i]) == keep
    assert {"cascade", "score_gray", "score_siamese"} <= set(clock.laps)
    assert states.shape[0] == 300


def test_a_cascade_of_every_classifier_or_of_absent_ones_is_full_scoring():
    video = list(synthetic_frames(6))
    frames, box = [f for f, _ in video], video[0][1]
    plain = CAFConfig(threads=1).replace(particles__num_particles=300)
    want = np.array([r.box for r, _ in CAFTracker(plain).track(frames, box)])
    for cascade in (("gray", "gradient"), ("dcf",)):  # all of caf's classifiers; none of them
        cfg = plain.replace(fusion__cascade=cascade, fusion__cascade_keep=40)
        got = np.array([r.box for r, _ in CAFTracker(cfg).track(frames, box)])
        assert np.array_equal(got, want)


def test_cascade_keep_at_least_the_particle_count_is_full_scoring():
    video = list(synthetic_frames(8))
    full = CAFTracker(CAFConfig.plus(**FULL))
    wide = CAFTracker(CAFConfig.plus(threads=1, fusion__cascade_keep=300))
    a = np.array([r.box for r, _ in full.track([f for f, _ in video], video[0][1])])
    b = np.array([r.box for r, _ in wide.track([f for f, _ in video], video[0][1])])
    assert np.array_equal(a, b)


def test_the_cascade_keeps_the_boxes_of_full_scoring_on_a_synthetic_video():
    video = list(synthetic_frames(40, size=(160, 120), step=(2.0, 1.0), seed=5))
    truth = np.array([b for _, b in video])
    frames = [f for f, _ in video]
    full = np.array([r.box for r, _ in CAFTracker(CAFConfig.plus(**FULL)).track(frames, truth[0])])
    cascade = np.array([r.box for r, _ in CAFTracker(CAFConfig.plus(threads=1)).track(frames, truth[0])])
    assert not np.array_equal(full, cascade)  # the cascade does change the arithmetic ...
    assert iou_many(full, cascade).mean() >= 0.85  # ... within the stated tolerance
    assert iou_many(full, truth).mean() >= 0.7 and iou_many(cascade, truth).mean() >= 0.7
