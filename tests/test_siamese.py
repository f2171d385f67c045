"""caf-plus's Siamese classifier (NanoTrack v2 in the fusion) and recovery after loss, on
synthetic truth: a real object (the bundled clip's car) pasted into a textured scene at known
places, moving, jumping far away, vanishing and coming back."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from caftrack.classifiers.base import FrameView
from caftrack.foundation.boxes import iou_many
from caftrack.foundation.errors import ConfigError
from caftrack.patches.warping import box_to_state
from caftrack.registry import make_tracker
from caftrack.tracking.config import CAFConfig
from caftrack.tracking.tracker import CAFTracker, classifier_class

CLIP = Path(__file__).resolve().parents[1] / "data" / "clips" / "CarDark-100"
W, H = 320, 240
M5 = {"classifiers": ("gray", "gradient", "dcf", "color", "siamese"), "siamese.seed_fraction": 0.25}
#: the read-out of the probability alone (the preset reads the margin times the IoU)
PROB = {"siamese.readout": "prob", "siamese.overlap": False}


def _car() -> np.ndarray:
    """The clip's car (its first ground-truth box, 29 x 23) enlarged to 58 x 46."""
    img = cv2.imread(str(CLIP / "img" / "0001.jpg"))
    x, y, w, h = 72, 125, 29, 23  # groundtruth_rect.txt line 1, 0-based
    return cv2.resize(img[y:y + h, x:x + w], (2 * w, 2 * h), interpolation=cv2.INTER_CUBIC)


def _background(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    noise = rng.integers(0, 256, (H // 16, W // 16, 3), dtype=np.uint8)
    return (cv2.resize(noise, (W, H), interpolation=cv2.INTER_CUBIC) * 0.5 + 60).astype(np.uint8)


def _scene(places) -> tuple[list[np.ndarray], list[tuple[float, float, float, float] | None]]:
    """Frames with the car's top-left at each of ``places`` (None: not in the frame) and the boxes."""
    car, bg = _car(), _background()
    h, w = car.shape[:2]
    frames, boxes = [], []
    for p in places:
        img = bg.copy()
        if p is not None:
            x, y = int(p[0]), int(p[1])
            img[y:y + h, x:x + w] = car
        frames.append(img)
        boxes.append(None if p is None else (float(p[0]), float(p[1]), float(w), float(h)))
    return frames, boxes


def _siamese(frame, box, **settings):
    cfg = CAFConfig.plus(**M5, **(settings or PROB))
    cls = classifier_class("siamese")
    handed = cfg.settings_for(cls)
    clf = cls("siamese", handed, torch.Generator().manual_seed(0), cls.load(handed, ("siamese",)))
    clf.start(FrameView(frame), box)
    return clf


@pytest.mark.parametrize("shift", [(0, 0), (20, -10), (-24, 14), (30, 20)])
def test_readout_peaks_where_the_target_is_pasted(shift):
    (f0, f1), (b0, b1) = _scene([(100, 90), (100 + shift[0], 90 + shift[1])])
    clf = _siamese(f0, b0)
    view = FrameView(f1, 2)
    view.prediction = box_to_state(b0)  # the search is around the old place
    proposal = clf.look(view)
    truth = box_to_state(b1)
    # particles on a 2-px grid around the prediction, at the target's size
    xs, ys = np.meshgrid(np.arange(60, 200, 2.0), np.arange(50, 180, 2.0))
    states = truth.repeat(xs.size, 1)
    states[:, 0] = torch.from_numpy(xs.ravel())
    states[:, 1] = torch.from_numpy(ys.ravel())
    conf = clf.score(view, states).numpy()
    assert conf.dtype == np.float32 and 0.0 <= conf.min() and conf.max() <= 1.0
    best = states[int(np.argmax(conf)), :2].numpy()
    cell = clf.out.geometry.cell_pixels  # the map's stride in image pixels
    assert np.abs(best - truth[:2].numpy()).max() <= cell, (best, truth[:2])
    at_truth = clf.score(view, truth[None]).numpy()[0]
    far = truth.clone()
    far[0] += 3 * cell
    assert at_truth > 0.9 and clf.score(view, far[None]).numpy()[0] < 0.5
    # NanoTrack's own box is the proposal: at the target, at its size
    assert np.abs(np.array(proposal.center) - truth[:2].numpy()).max() < cell
    assert proposal.fraction == 0.25 and proposal.score > 0.9
    assert abs(proposal.scale * 32 - b1[2]) < 0.2 * b1[2]


def test_overlap_readout_prefers_the_right_size():
    (f0, f1), (b0, b1) = _scene([(100, 90), (110, 95)])
    clf = _siamese(f0, b0)
    clf.config = CAFConfig.plus(**M5, **{**PROB, "siamese.overlap": True})
    view = FrameView(f1, 2)
    view.prediction = box_to_state(b0)
    clf.look(view)
    truth = box_to_state(b1)
    sizes = truth.repeat(3, 1)
    sizes[:, 2] *= torch.tensor([0.5, 1.0, 2.0], dtype=torch.float64)
    conf = clf.score(view, sizes).numpy()
    assert conf[1] > 0.6 and conf[1] > 1.5 * conf[0] and conf[1] > 1.5 * conf[2]
    clf.config = CAFConfig.plus(**M5, **PROB).settings_for(type(clf))
    same = clf.score(view, sizes).numpy()  # the probability alone ignores the size
    assert np.allclose(same, same[1])


def test_report_calibration_divides_the_reported_box_and_leaves_the_tracking_alone():
    """``siamese.report_calibration``: the first frame's bias is the network's box at the first box's
    centre over the first box (measured here with a search of our own), clipped to [1/1.5, 1.5]; a
    box is reported with its sides divided by it about the same centre. In caf-plus over a
    synthetic video every reported box has the centre of the box tracked without the setting, to
    float rounding, and its sides divided by the bias."""
    (f0, _), (b0, _) = _scene([(100, 90), (106, 93)])
    clf = _siamese(f0, b0, **{"siamese.report_calibration": True})
    x, y, w, h = b0
    center = (x + (w - 1) / 2, y + (h - 1) / 2)
    found = clf._search(FrameView(f0), center, (w, h)).boxes_at(np.array([[center[0] + 0.5, center[1] + 0.5]]))[0]
    measured = clf.report_bias
    np.testing.assert_allclose(measured, (found[2] / w, found[3] / h), rtol=1e-6)
    assert measured != (1.0, 1.0)

    class Regressed:  # a search whose box is 3 x as wide and a fifth as tall as the given box
        def boxes_at(self, points):
            return np.array([[x, y, 3 * w, h / 5]])

    search = clf._search
    clf._search = lambda *args: Regressed()
    assert clf._first_frame_bias(FrameView(f0), b0) == (1.5, 1 / 1.5)
    clf._search = search
    x, y, w, h = clf.report((10.0, 20.0, 30.0, 40.0))
    assert (w, h) == pytest.approx((30.0 / measured[0], 40.0 / measured[1]))
    assert (x + (w - 1) / 2, y + (h - 1) / 2) == pytest.approx((10.0 + 14.5, 20.0 + 19.5))
    off = _siamese(f0, b0, **{"siamese.report_calibration": False})
    assert off.report_bias == (1.0, 1.0) and off.report((10.0, 20.0, 30.0, 40.0)) == (10.0, 20.0, 30.0, 40.0)
    frames, truth = _scene([(100 + 4 * i, 90 + 2 * i) for i in range(6)])
    runs = []
    for on in (False, True):
        tr = make_tracker(f"caf-plus[siamese.report_calibration={str(on).lower()}]", seed=0)
        tr.init(frames[0], truth[0])
        runs.append(np.array([tr.update(f).box for f in frames[1:]]))
    plain, reported = runs
    centre = lambda b: b[:, :2] + (b[:, 2:] - 1) / 2  # noqa: E731
    np.testing.assert_allclose(centre(reported), centre(plain), atol=1e-9)
    np.testing.assert_allclose(reported[:, 2:], plain[:, 2:] / np.array(measured), rtol=1e-9)


def test_redetect_finds_the_target_anywhere_in_the_frame():
    (f0, f1), (b0, b1) = _scene([(20, 20), (240, 170)])
    clf = _siamese(f0, b0, **{"siamese.readout": "margin"})  # the preset's: finds on the margin's scale
    first = FrameView(f0, 1)
    first.prediction = box_to_state(b0)
    clf.look(first)  # sets the margin's reference peak
    view = FrameView(f1, 2)
    find = clf.redetect(view, (b0[2], b0[3]), max_crops=16)
    truth = box_to_state(b1)
    assert find is not None and find.score > 0.8
    assert np.abs(np.array(find.center) - truth[:2].numpy()).max() < 6.0
    empty = clf.redetect(FrameView(_background(), 3), (b0[2], b0[3]), max_crops=16)
    assert empty is None or empty.score < find.score


def test_redetect_on_two_threads_finds_what_one_thread_finds(monkeypatch):
    """The whole-frame search runs its crops on two threads with onnxruntime: the same find, to
    the last bit, as the crops one after another (what cv2.dnn's nets, not thread-safe, get)."""
    from caftrack.networks.nanotrack import NanoTrackNet

    (f0, f1), (b0, b1) = _scene([(20, 20), (240, 170)])
    clf = _siamese(f0, b0, **{"siamese.readout": "margin"})
    first = FrameView(f0, 1)
    first.prediction = box_to_state(b0)
    clf.look(first)
    assert clf.net.thread_safe
    threaded = clf.redetect(FrameView(f1, 2), (b0[2], b0[3]), max_crops=16)
    monkeypatch.setattr(NanoTrackNet, "thread_safe", property(lambda self: False))
    serial = clf.redetect(FrameView(f1, 2), (b0[2], b0[3]), max_crops=16)
    assert threaded is not None and threaded == serial
    assert not NanoTrackNet(runtime="cv2").thread_safe


def _track(name, frames, box):
    return [r for r, _ in make_tracker(name, seed=0, threads=1).track(frames, box)]


def _variant(**extra):
    items = {**M5, **GATED, **extra}
    return "caf-plus[" + ",".join(f"{k}={v}".replace("'", "").replace(" ", "") for k, v in items.items()) + "]"


RECOVER = {"recovery.enabled": "true", "update.pause_when_lost": "true", "recovery.threshold": 0.15,
           "recovery.gain": 2.0}
GATED = {"siamese.readout": "margin", "siamese.overlap": "true", "fusion.gate": "siamese", "motion.velocity": 0.0}


def _path():
    """12 frames of slow motion on the left, 14 with the car gone, then 14 far right."""
    left = [(30 + 2 * i, 40 + i) for i in range(12)]
    right = [(230 - i, 160 - i) for i in range(14)]
    return left + [None] * 14 + right


def test_recovery_finds_the_target_after_it_vanished_and_came_back_elsewhere():
    frames, boxes = _scene(_path())
    on = _track(_variant(**RECOVER), frames, boxes[0])
    off = _track(_variant(**{"recovery.enabled": "false"}), frames, boxes[0])
    gt = np.array(boxes[-14:])
    iou_on = iou_many(np.array([r.box for r in on[-14:]]), gt)
    iou_off = iou_many(np.array([r.box for r in off[-14:]]), gt)
    assert iou_on[-8:].mean() > 0.6, iou_on  # found again within a few frames of its return
    assert iou_off.mean() < 0.1, iou_off  # without recovery it stays where it lost the car
    lost = [r.info.get("lost", False) for r in on]  # frame 1 (init) has no info
    assert not any(lost[:12]) and any(lost[12:26]) and not lost[-1]
    # nothing is learned while lost: no fine-tuning on the frames flagged lost
    assert not any(r.info["updated"] for r, was in zip(on[1:], lost[:-1]) if was)


def test_a_jump_beyond_the_search_windows_is_recovered():
    path = [(30 + 2 * i, 40 + i) for i in range(10)] + [(240 - i, 170) for i in range(20)]
    frames, boxes = _scene(path)
    on = _track(_variant(**RECOVER), frames, boxes[0])
    iou = iou_many(np.array([r.box for r in on]), np.array(boxes))
    assert iou[:10].mean() > 0.6 and iou[-6:].mean() > 0.6, iou
    assert any(r.info["lost"] for r in on[10:])


def test_recovery_is_deterministic_and_off_by_default_in_the_paper_config():
    frames, boxes = _scene(_path()[:20])
    a = [r.box for r in _track(_variant(**RECOVER), frames, boxes[0])]
    b = [r.box for r in _track(_variant(**RECOVER), frames, boxes[0])]
    assert a == b
    assert not CAFConfig().recovery.enabled and not CAFConfig().update.pause_when_lost
    assert "siamese" not in CAFTracker().classifier_names


def test_the_loss_signal_alone_lets_recovery_work_without_the_gates_vote():
    """fusion.signal = siamese: the Siamese confidence multiplies the tracker's confidence (the
    signal of loss) but not the particles' likelihood. Without it (and without the gate) the
    other classifiers stay confident on the empty background and the loss is never seen."""
    frames, boxes = _scene(_path())
    no_referee = {"fusion.gate": "", "fusion.gate_while_lost": "false"}
    signal = _track(_variant(**RECOVER, **no_referee, **{"fusion.signal": "siamese"}), frames, boxes[0])
    blind = _track(_variant(**RECOVER, **no_referee, **{"fusion.signal": ""}), frames, boxes[0])
    gt = np.array(boxes[-14:])
    assert iou_many(np.array([r.box for r in signal[-14:]]), gt)[-8:].mean() > 0.6
    assert any(r.info["lost"] for r in signal[12:26])
    assert not any(r.info["lost"] for r in blind[1:])
    # the likelihood is the same: until the car vanishes the two trackers give the same boxes
    assert [r.box for r in signal[:12]] == [r.box for r in blind[:12]]


def test_gate_while_lost_lets_the_network_referee_only_while_the_target_is_lost():
    """fusion.gate_while_lost: the signal classifier's confidence multiplies the likelihood on the
    frames after the target was declared lost, and on no other: until then the boxes are those of
    the signal alone, and the car is found again when it returns elsewhere."""
    frames, boxes = _scene(_path())
    base = {**RECOVER, "fusion.gate": "", "fusion.signal": "siamese"}
    signal = _track(_variant(**base, **{"fusion.gate_while_lost": "false"}), frames, boxes[0])
    referee = _track(_variant(**base, **{"fusion.gate_while_lost": "true"}), frames, boxes[0])
    lost = [bool(r.info.get("lost", False)) for r in referee]
    first = lost.index(True)  # the frame that declared the loss was scored before it
    assert 12 <= first < 26
    assert [r.box for r in referee[:first + 1]] == [r.box for r in signal[:first + 1]]
    assert [r.box for r in referee] != [r.box for r in signal]
    gt = np.array(boxes[-14:])
    assert iou_many(np.array([r.box for r in referee[-14:]]), gt)[-8:].mean() > 0.6


def test_the_likelihood_gate_follows_the_lost_state():
    cfg = CAFConfig.plus()  # the preset referees while lost
    assert cfg.fusion.gate_while_lost
    tracker = CAFTracker(cfg)
    frames, boxes = _scene(_path()[:2])
    tracker.init(frames[0], boxes[0])
    siamese = tracker.classifier_names.index("siamese")
    assert tracker._likelihood_gate() is None
    tracker._recovery.low = cfg.recovery.frames
    assert tracker._likelihood_gate() == siamese
    tracker._recovery.observe(1.0)  # one confident frame ends the loss
    assert tracker._likelihood_gate() is None
    assert CAFTracker(CAFConfig.plus(**{"fusion.gate_while_lost": False}))._likelihood_gate() is None
    with pytest.raises(ConfigError, match="gate_while_lost needs fusion.signal"):
        CAFConfig.plus(**{"fusion.gate_while_lost": True, "fusion.signal": ""})


def test_recovery_searches_on_every_kth_lost_frame_and_not_when_no_find_could_pass():
    from caftrack.classifiers.base import Classifier
    from caftrack.tracking.config import RecoveryConfig
    from caftrack.tracking.recovery import Recovery

    class Finder(Classifier):
        def __init__(self):
            self.calls = []
            self.presence = 0.0

        def redetect(self, view, size, max_crops):
            self.calls.append(view.number)
            return None

    previous = box_to_state((10.0, 10.0, 20.0, 20.0))
    for every, want in ((1, [5, 6, 7, 8, 9, 10, 11]), (3, [5, 8, 11])):
        recovery, finder = Recovery(RecoveryConfig(enabled=True, threshold=0.5, frames=5, every=every)), Finder()
        for n in range(12):  # the confidence is low on every frame: lost from the 5th on
            recovery.search(FrameView(np.zeros((60, 80), np.uint8), n), [finder], previous)
            recovery.observe(0.1)
        assert finder.calls == want
    recovery, finder = Recovery(RecoveryConfig(enabled=True, threshold=0.5, frames=1, gain=2.0)), Finder()
    recovery.observe(0.1)
    finder.presence = 0.6  # 2 x 0.6 > 1: no find could pass
    recovery.search(FrameView(np.zeros((60, 80), np.uint8), 1), [finder], previous)
    finder.presence = 0.4
    recovery.search(FrameView(np.zeros((60, 80), np.uint8), 2), [finder], previous)
    assert finder.calls == [2]


def test_local_first_tries_the_own_track_before_the_whole_frame_search():
    """recovery.local_first: the own track's find is taken when it passes the bar (no whole-frame
    search then); when it does not, the whole-frame search runs; local_score replaces the bar
    for the local find only (even when gain x presence is above 1), and a whole-frame find then
    replaces it only if it scores at least gain x the local find's score."""
    from caftrack.classifiers.base import Classifier, Proposal
    from caftrack.tracking.config import RecoveryConfig
    from caftrack.tracking.recovery import Recovery

    class Finder(Classifier):
        def __init__(self, local, far=0.9):
            self.presence, self.local, self.far, self.calls = 0.2, local, far, []

        def track_find(self, view):
            self.calls.append("track")
            return Proposal((5.0, 5.0), 0.5, 0.1, score=self.local)

        def redetect(self, view, size, max_crops):
            self.calls.append("frame")
            return Proposal((50.0, 40.0), 0.5, 0.1, score=self.far)

    previous = box_to_state((10.0, 10.0, 20.0, 20.0))
    view = FrameView(np.zeros((60, 80), np.uint8), 3)

    def search(local, far=0.9, **settings):
        recovery = Recovery(RecoveryConfig(enabled=True, threshold=0.5, frames=1, min_score=0.5, gain=2.0, **settings))
        recovery.observe(0.1)
        finder = Finder(local, far)
        find = recovery.search(view, [finder], previous)
        return (None if find is None else find.center), finder.calls

    assert search(0.6, local_first=True) == ((5.0, 5.0), ["track"])  # 0.6 >= max(0.5, 2 x 0.2)
    assert search(0.45, local_first=True) == ((50.0, 40.0), ["track", "frame"])  # below the bar
    # local_score: the local find is taken at 0.45; a far find must score 2 x 0.45 = 0.9
    assert search(0.45, 0.85, local_first=True, local_score=0.3) == ((5.0, 5.0), ["track", "frame"])
    assert search(0.45, 0.9, local_first=True, local_score=0.3) == ((50.0, 40.0), ["track", "frame"])
    assert search(0.2, 0.3, local_first=True, local_score=0.0) == ((5.0, 5.0), ["track", "frame"])  # < min_score
    assert search(0.2, 0.3, local_first=True) == (None, ["track", "frame"])
    assert search(0.6) == ((50.0, 40.0), ["frame"])  # off: the own track is not asked
    recovery = Recovery(RecoveryConfig(enabled=True, threshold=0.5, frames=1, gain=2.0, local_first=True,
                                       local_score=0.0))
    recovery.observe(0.1)
    finder = Finder(0.1)
    finder.presence = 0.8  # 2 x 0.8 > 1: no whole-frame find could pass, the local one still can
    assert recovery.search(view, [finder], previous).center == (5.0, 5.0) and finder.calls == ["track"]


def test_last_seen_searches_where_the_target_was_last_confident():
    """recovery.last_seen: while lost, the finder also searches at the last estimate whose
    confidence was at or above the threshold (its centre and size, not the drifted estimate's),
    under the whole-frame find's bar; the best passing find wins; off, it is never asked."""
    from caftrack.classifiers.base import Classifier, Proposal
    from caftrack.patches.warping import state_to_box
    from caftrack.tracking.config import RecoveryConfig
    from caftrack.tracking.recovery import Recovery

    class Finder(Classifier):
        def __init__(self, near):
            self.presence, self.near, self.calls = 0.2, near, []

        def redetect(self, view, size, max_crops):
            self.calls.append(("frame", tuple(round(v, 6) for v in size)))
            return Proposal((70.0, 50.0), 0.5, 0.1, score=0.55)

        def search_at(self, view, center, size):
            self.calls.append(("at", tuple(round(v, 6) for v in center), tuple(round(v, 6) for v in size)))
            return Proposal(center, 0.5, 0.1, score=self.near)

    seen, later, drifted = (box_to_state(b) for b in ((10.0, 12.0, 20.0, 30.0), (14.0, 12.0, 22.0, 30.0),
                                                        (40.0, 30.0, 60.0, 50.0)))
    view = FrameView(np.zeros((60, 80), np.uint8), 9)

    def search(near, **settings):
        recovery = Recovery(RecoveryConfig(enabled=True, threshold=0.5, frames=2, min_score=0.5, gain=2.0,
                                           **settings))
        recovery.observe(0.9, seen)
        recovery.observe(0.5, later)  # at the threshold: still seen
        recovery.observe(0.1, drifted)  # below: not kept
        recovery.observe(0.2, drifted)
        finder = Finder(near)
        find = recovery.search(view, [finder], drifted)
        return (None if find is None else find.score), finder.calls

    cx, cy = (float(v) for v in later[:2])
    size = tuple(round(v, 6) for v in state_to_box(drifted)[2:])
    assert search(0.8, last_seen=True) == (0.8, [("frame", size), ("at", (round(cx, 6), round(cy, 6)), (22.0, 30.0))])
    assert search(0.52, last_seen=True)[0] == 0.55  # both pass: the higher score
    assert search(0.45, last_seen=True)[0] == 0.55  # below min_score: not a find
    assert search(0.8) == (0.55, [("frame", size)])  # off
    recovery = Recovery(RecoveryConfig(enabled=True, threshold=0.5, frames=1, last_seen=True))
    recovery.observe(0.1, drifted)  # never seen confidently: nowhere to look
    finder = Finder(0.9)
    recovery.search(view, [finder], drifted)
    assert [c[0] for c in finder.calls] == ["frame"]


def test_search_at_finds_a_small_target_the_enlarged_whole_frame_search_misses():
    """A small car (29 x 23 px) in a large frame (1024 x 544): covering the frame in 16 crops
    enlarges the whole-frame search to about twice the car's size, where the network scores the
    car lower; one crop at the car's own size where it was last seen finds it, on the car."""
    car = cv2.imread(str(CLIP / "img" / "0001.jpg"))[125:148, 72:101]
    rng = np.random.default_rng(3)
    noise = rng.integers(0, 256, (544 // 16, 1024 // 16, 3), dtype=np.uint8)
    bg = (cv2.resize(noise, (1024, 544), interpolation=cv2.INTER_CUBIC) * 0.5 + 60).astype(np.uint8)
    frames, boxes = [], []
    for x, y in ((500, 260), (506, 263)):
        img = bg.copy()
        img[y:y + 23, x:x + 29] = car
        frames.append(img)
        boxes.append((float(x), float(y), 29.0, 23.0))
    clf = _siamese(frames[0], boxes[0], **{"siamese.readout": "margin"})
    first = FrameView(frames[0], 1)
    first.prediction = box_to_state(boxes[0])
    clf.look(first)
    seen = box_to_state(boxes[0])
    at = clf.search_at(FrameView(frames[1], 2), (float(seen[0]), float(seen[1])), (29.0, 23.0))
    wide = clf.redetect(FrameView(frames[1], 2), (29.0, 23.0), max_crops=16)
    truth = box_to_state(boxes[1])[:2].numpy()
    assert np.abs(np.array(at.center) - truth).max() < 3.0 and at.score > 0.8
    assert wide is None or wide.score < 0.5  # below min_score: the whole-frame search has no find


def test_the_tracker_keeps_the_last_confident_estimate_as_the_place_last_seen():
    """The tracker hands each frame's estimate to recovery: the place last seen is the first box
    until a frame is confident, then the last confident frame's estimate."""
    frames, boxes = _scene(_path()[:6])
    tracker = make_tracker("caf-plus", seed=0, threads=1)
    tracker.init(frames[0], boxes[0])
    assert torch.equal(tracker._recovery.seen, box_to_state(boxes[0]))
    for f in frames[1:]:
        result = tracker.update(f)
        assert result.confidence >= tracker.config.recovery.threshold  # the car is there
        assert torch.equal(tracker._recovery.seen, tracker._estimate)


@pytest.mark.slow
def test_caf_plus_finds_the_aerial_car_again_after_the_sign_has_passed(shared_dir):
    """../shared/data/vehicles: a 21 x 26 px car in 1024 x 540 frames, hidden from about frame 26 to
    40 by a sign that moves across it. caf-plus 0.10 follows the sign and never comes back; 0.11
    (recovery.last_seen) searches where the car was last seen and tracks it to the end. The
    contrast is the point: both halves are asserted, 0.10's failure as well as 0.11's hold."""
    from caftrack.bench.datasets import load_otb_sequence

    root = shared_dir / "data" / "vehicles" / "sequences"
    if not (root / "UAVDT-S0601").is_dir():
        pytest.skip(f"{root / 'UAVDT-S0601'} not found")
    seq = load_otb_sequence(root, "UAVDT-S0601")
    frames = [seq.read_frame(i) for i in range(len(seq))]
    gt = np.asarray(seq.ground_truth)
    after = {}
    for name in ("caf-plus-0.10", "caf-plus"):
        boxes = np.array([r.box for r in _track(name, frames, seq.init_box)])
        assert iou_many(boxes[:24], gt[:24]).mean() > 0.6, name  # both hold it before the sign
        after[name] = iou_many(boxes[50:], gt[50:]).mean()
    assert after["caf-plus"] > 0.6 and after["caf-plus-0.10"] < 0.1, after


def test_the_siamese_own_track_is_nanotrack_itself():
    """With recovery.local_first the Siamese classifier steps NanoTrack's own state on every frame,
    apart from the fusion: it is caftrack's NanoTrack replica's state to the bit, frame by frame
    (the replica gives cv2.TrackerNano's boxes, tests/test_nanotrack.py). Both step with
    NanoTrackState.step; what this checks is that the track starts at the first box, is stepped
    exactly once a frame (recovery and look share the step) and is never set from the fusion."""
    from caftrack.baselines.nanotrack import NanoTrackReplica
    from caftrack.io.frames import open_source

    src = open_source(CLIP)
    box = tuple(float(v) for v in src.init_box)
    frames = [f for f, _ in zip(src, range(25))]
    tracker = make_tracker("caf-plus[recovery.local_first=true]", seed=0, threads=1)
    replica = NanoTrackReplica()
    tracker.init(frames[0], box)
    replica.init(frames[0], box)
    siamese = tracker._classifiers[tracker.classifier_names.index("siamese")]
    apart = 0.0
    for f in frames[1:]:
        result = tracker.update(f)
        replica.update(f)
        assert siamese.track == replica.state
        c, (w, h) = siamese.track.center, siamese.track.size
        apart = max(apart, abs(result.box[0] - (c[0] - w / 2)) + abs(result.box[1] - (c[1] - h / 2)))
    assert apart > 0.5  # the fusion's box is not the track's: the track is kept apart


def test_local_first_leaves_the_boxes_of_a_target_never_lost():
    """The own track only acts while the target is lost: on the clip (never lost) the boxes are
    caftrack 0.3's preset's (without it; at 0.5's particle count) and 0.5's (with it; 0.6's two
    speed settings change the boxes), and the random draws keep their order."""
    from caftrack.io.frames import open_source

    src = open_source(CLIP)
    box = tuple(float(v) for v in src.init_box)
    frames = [f for f, _ in zip(src, range(25))]
    a = _track(f"caf-plus-0.3[particles.num_particles={CAFConfig.plus().particles.num_particles}]", frames, box)
    b = _track("caf-plus-0.5", frames, box)
    assert make_tracker("caf-plus-0.5").config.recovery.local_first
    assert not make_tracker("caf-plus-0.3").config.recovery.local_first
    assert not any(r.info.get("lost", False) for r in b)
    assert [r.box for r in a] == [r.box for r in b]


def test_local_first_still_finds_a_target_that_came_back_elsewhere():
    """The own track (NanoTrack) cannot follow a car that vanished and came back far away; the
    whole-frame search still runs when the track's find does not pass, and finds it."""
    frames, boxes = _scene(_path())
    on = _track(_variant(**RECOVER, **{"recovery.local_first": "true"}), frames, boxes[0])
    iou = iou_many(np.array([r.box for r in on[-14:]]), np.array(boxes[-14:]))
    assert iou[-8:].mean() > 0.6, iou


def test_caf_plus_answers_whether_the_target_is_present():
    """caf-plus 0.10 (recovery.absent_below = 0.13): present is the confidence (the loss signal) at
    or above the threshold on every frame; on the synthetic video the car's frames are answered
    present and the empty ones absent; the paper's caf does not answer (None)."""
    frames, boxes = _scene(_path())
    results = _track("caf-plus", frames, boxes[0])
    assert make_tracker("caf-plus").config.recovery.absent_below == 0.13
    assert all(r.present == (r.confidence >= 0.13) for r in results[1:])
    gone = [r.present for r, b in zip(results, boxes) if b is None]
    there = [r.present for r, b in zip(results[1:12], boxes[1:12])]  # before it leaves
    assert all(there) and sum(not p for p in gone) >= 0.8 * len(gone), (there, gone)
    assert all(r.present is None for r in _track("caf-plus-0.9", frames[:4], boxes[0]))
