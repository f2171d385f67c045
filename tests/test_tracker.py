"""The CAF tracker end to end on the bundled real clip (CarDark frames 1-100, shipped weights)."""

from pathlib import Path

import numpy as np
import pytest

from caftrack import CAFTracker
from caftrack.bench.datasets import load_folder_sequence
from caftrack.foundation.boxes import iou_many
from caftrack.foundation.errors import BoxError, FrameError
from caftrack.presets import settings as preset_settings

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"


@pytest.fixture(scope="module")
def clip():
    seq = load_folder_sequence(CLIP / "img", CLIP / "groundtruth_rect.txt", name="CarDark-100")
    return seq, [seq.read_frame(i) for i in range(len(seq))]


def _run(tracker, frames, box):
    return [r for r, _ in tracker.track(frames, box)]


def test_same_seed_same_boxes_other_seed_other_boxes(clip):
    seq, frames = clip
    a = [r.box for r in _run(CAFTracker(seed=3, particles__num_particles=300), frames[:8], seq.init_box)]
    b = [r.box for r in _run(CAFTracker(seed=3, particles__num_particles=300), frames[:8], seq.init_box)]
    c = [r.box for r in _run(CAFTracker(seed=4, particles__num_particles=300), frames[:8], seq.init_box)]
    assert a == b
    assert a != c


def test_reinit_restarts_from_the_offline_encoders(clip):
    seq, frames = clip
    tracker = CAFTracker(seed=1, particles__num_particles=300)
    first = [r.box for r in _run(tracker, frames[:6], seq.init_box)]
    again = [r.box for r in _run(tracker, frames[:6], seq.init_box)]
    assert first == again


def test_result_reports_weights_confidence_and_updates(clip):
    seq, frames = clip
    results = _run(CAFTracker(particles__num_particles=300), frames[:6], seq.init_box)[1:]
    for r in results:
        a1, a2 = r.info["weight_gray"], r.info["weight_gradient"]
        assert a1 >= 0 and a2 >= 0 and a1 + a2 == pytest.approx(1.0)
        assert 0.0 < r.confidence < 1.0
        assert r.info["updated"] == (r.confidence < 0.8)
    gray = _run(CAFTracker(particles__num_particles=300, **preset_settings("caf-gray")), frames[:3], seq.init_box)[1:]
    assert all((r.info["weight_gray"], r.info["weight_gradient"]) == (1.0, 0.0) for r in gray)


def test_tracks_the_car_much_better_than_a_box_that_never_moves(clip):
    """Bar chosen from measurement: with the shipped weights (1000 particles) CAF scores a mean IoU
    of 0.904 / 0.862 / 0.926 on these 100 frames with seeds 0 / 1 / 2, while the first box held
    still scores 0.217. We require a margin of 0.4 and an absolute 0.7, well inside both."""
    seq, frames = clip
    boxes = np.array([r.box for r in _run(CAFTracker(), frames, seq.init_box)])
    gt = seq.ground_truth
    tracked = iou_many(boxes, gt).mean()
    static = iou_many(np.repeat(gt[:1], len(gt), 0), gt).mean()
    assert static < 0.3  # the clip really moves
    assert tracked > static + 0.4, (tracked, static)
    assert tracked > 0.7, tracked


def test_bad_box_and_frame_size_change(clip):
    seq, frames = clip
    tracker = CAFTracker(particles__num_particles=100)
    for box in [(10, 10, 0, 20), (10, 10, 20, -1), (float("nan"), 1, 20, 20), (1000, 1000, 20, 20)]:
        with pytest.raises(BoxError):
            tracker.init(frames[0], box)
    tracker.init(frames[0], seq.init_box)
    with pytest.raises(FrameError, match="frame size changed"):
        tracker.update(frames[1][:100, :100])
