"""caf-plus end to end, and the paper's caf held to its recorded boxes.

* ``caf`` and its three ablations must give exactly the boxes they gave before caf-plus
  existed (``fixtures/caf-cardark100-boxes.txt``, recorded from the code before any caf-plus
  lever was added: threads=1, seed 0, shipped weights);
* ``caf-plus`` on the bundled clip (bar from measurement: mean IoU 0.926 / 0.918 / 0.926 with
  seeds 0 / 1 / 2);
* on OTB Deer (fast motion and blur, in ../shared), where the paper's random walk loses the
  target, caf-plus keeps it.
"""

from pathlib import Path

import numpy as np
import pytest

from caftrack import CAFConfig, CAFTracker
from caftrack.bench.datasets import load_folder_sequence, load_otb_sequence
from caftrack.foundation.boxes import iou_many
from caftrack.registry import make_tracker
from caftrack.tracking.config import FUSION_MODES, PLUS, PLUS_01, PLUS_02, PLUS_03, PLUS_05, PLUS_06, PLUS_07, PLUS_08

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"
FIXTURE = ROOT / "tests" / "fixtures" / "caf-cardark100-boxes.txt"
FIXTURE_01 = ROOT / "tests" / "fixtures" / "caf-plus-0.1-cardark100-boxes.txt"
FIXTURE_02 = ROOT / "tests" / "fixtures" / "caf-plus-0.2-cardark100-boxes.txt"


@pytest.fixture(scope="module")
def clip():
    seq = load_folder_sequence(CLIP / "img", CLIP / "groundtruth_rect.txt", name="CarDark-100")
    return seq, [seq.read_frame(i) for i in range(len(seq))]


def _boxes(tracker, frames, box):
    return np.array([r.box for r, _ in tracker.track(frames, box)])


def _recorded() -> dict[str, np.ndarray]:
    rows: dict[str, list] = {}
    for line in FIXTURE.read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        fusion, _, *box = line.split()
        rows.setdefault(fusion, []).append([float(v) for v in box])
    return {k: np.array(v) for k, v in rows.items()}


@pytest.mark.parametrize("fusion", ["adaptive", "average", "gray", "gradient"])
def test_caf_boxes_are_unchanged(clip, fusion):
    seq, frames = clip
    want = _recorded()[fusion]
    got = _boxes(CAFTracker(CAFConfig().replace(**FUSION_MODES[fusion]), threads=1), frames[: len(want)], seq.init_box)
    assert got.shape == want.shape
    assert np.abs(got - want).max() < 1e-3  # the fixture has 6 decimals


def test_plus_preset_values_and_names():
    cfg = CAFConfig.plus()
    cfg08 = CAFConfig().replace(**PLUS_08)
    documented = {  # docs/caf-plus.md "The levers" and its tuning tables
        "classifiers": ("gray", "gradient", "dcf", "color", "siamese"), "particles.num_particles": 400,
        "particles.transition_std": (0.0,) * 6, "motion.relative_translation_std": 0.1,
        "motion.relative_scale_std": 0.01, "motion.relative_aspect_std": 0.0, "motion.velocity": 0.0,
        "dcf.seed_fraction": 0.25, "window.padding": 2.0, "siamese.seed_fraction": 0.25,
        "siamese.readout": "margin", "siamese.overlap": True, "siamese.box_size": True, "scale.enabled": False,
        "motion.aspect_bound": 0.0, "fusion.signal": "siamese", "update.gate": 0.3, "update.pause_when_lost": True,
        "autoencoder.keep_first_positives": True, "recovery.enabled": True, "recovery.threshold": 0.15,
        "recovery.gain": 2.0}
    assert PLUS_02 == documented
    documented.update({"fusion.gate_while_lost": True, "autoencoder.precision": "bfloat16",
                       "autoencoder.tune_precision": "bfloat16"})  # round 5 (0.3)
    assert PLUS_03 == documented
    assert make_tracker("caf-plus-0.3").name == "caf-plus-0.3"
    documented.update({"recovery.local_first": True, "recovery.local_score": 0.0,  # round 6 (0.4)
                       "particles.num_particles": 300})  # round 7 (0.5)
    assert PLUS_05 == documented
    assert make_tracker("caf-plus-0.5").name == "caf-plus-0.5"
    assert make_tracker("caf-plus-0.5").config == cfg08.replace(autoencoder__tune_interval=1,
                                                              window__learn_from_look=False,
                                                              autoencoder__tune_solver="autograd",
                                                              siamese__report_calibration=False)
    documented.update({"autoencoder.tune_interval": 2, "window.learn_from_look": True})  # round 8 (0.6)
    assert PLUS_06 == documented
    assert make_tracker("caf-plus-0.6").name == "caf-plus-0.6"
    assert make_tracker("caf-plus-0.6").config == cfg08.replace(autoencoder__tune_solver="autograd",
                                                              siamese__report_calibration=False)
    documented.update({"autoencoder.tune_solver": "gram"})  # round 9 (0.7)
    assert PLUS_07 == documented
    assert make_tracker("caf-plus-0.7").name == "caf-plus-0.7"
    assert make_tracker("caf-plus-0.7").config == cfg08.replace(autoencoder__tune_solver="gram",
                                                              siamese__report_calibration=False)
    documented.update({"autoencoder.tune_solver": "joint",  # round 10 (0.8)
                       "siamese.report_calibration": True})  # round 11 (0.8)
    assert PLUS_08 == documented
    assert make_tracker("caf-plus-0.8").name == "caf-plus-0.8"
    assert make_tracker("caf-plus-0.8").config == cfg08 == cfg.replace(autoencoder__precision="bfloat16",
                                                              autoencoder__tune_precision="bfloat16",
                                                              fusion__cascade=(), fusion__cascade_keep=0,
                                                              autoencoder__tune_interval=2)
    documented.update({"autoencoder.precision": "auto", "autoencoder.tune_precision": "auto",  # round 12 (0.9)
                       "fusion.cascade": ("gray", "gradient"), "fusion.cascade_keep": 30,
                       "autoencoder.tune_interval": 3})
    assert PLUS == documented
    assert {k: cfg.value(k) for k in documented} == documented
    assert CAFTracker(cfg).name == "caf-plus" and CAFTracker().name == "caf"
    assert CAFTracker(cfg.replace(motion__velocity=0.5)).name == "caf-custom"
    assert make_tracker("caf-plus").config == cfg
    assert make_tracker("caf-plus[particles.num_particles=400]").config == cfg.replace(particles__num_particles=400)
    old = make_tracker("caf-plus-0.1")
    assert old.name == "caf-plus-0.1" and old.config.classifiers == ("gray", "gradient", "dcf", "color")
    assert (old.config.motion.velocity, old.config.scale.enabled, old.config.motion.aspect_bound) == (0.5, True, 1.0)


#: presets whose arithmetic is the same on every x86 vector width (PyTorch and NumPy only, one
#: thread): held to their fixture to the last printed decimal everywhere. caf-plus-0.2 runs
#: NanoTrack's networks on onnxruntime, whose convolutions take AVX-512 or AVX2 kernels by the
#: CPU's flags (no variable caps them); an AVX2 EPYC put its boxes up to 1.49 px from the fixture
#: (issue 27), so there it is held to the same track and accuracy, not to the bit.
SAME_ON_EVERY_ISA = ("caf-plus-0.1",)


def _recording_isa() -> bool:
    """Whether this CPU has the vector width the fixtures were recorded with (AVX-512: AMD EPYC
    and Intel Xeon VMs), so onnxruntime picks the same kernels."""
    from caftrack.foundation.cpu import cpu_flags

    return "avx512f" in cpu_flags()


def _fixture(path: Path) -> np.ndarray:
    rows = [ln.split() for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    return np.array([[float(v) for v in r[1:]] for r in rows])


@pytest.mark.parametrize("name, fixture, preset", [("caf-plus-0.1", FIXTURE_01, PLUS_01),
                                                   ("caf-plus-0.2", FIXTURE_02, PLUS_02)])
def test_earlier_caf_plus_presets_give_their_releases_boxes(clip, name, fixture, preset):
    """The 0.1 and 0.2 presets, kept as caf-plus-0.1 and caf-plus-0.2, give the boxes those
    releases' caf-plus gave: 0.1's recorded from commit b4ff40d (the classifier interface and
    per-component config changed no number), 0.2's from commit 0693bc7 and again, byte for byte,
    after round 5's settings were added. To the bit where the arithmetic is the same
    (:data:`SAME_ON_EVERY_ISA`, or the recording's vector width); everywhere, the same track."""
    seq, frames = clip
    want = _fixture(fixture)
    tracker = make_tracker(name, threads=1)
    assert tracker.name == name and tracker.config == CAFConfig(threads=1).replace(**preset)
    got = _boxes(tracker, frames[: len(want)], seq.init_box)
    assert got.shape == want.shape == (100, 4)
    # what must hold on every CPU: the same track (a kernel that rounds differently moves a box by
    # a pixel or two, and the particle filter carries it on) and the same accuracy
    assert iou_many(got, want).mean() >= 0.9
    truth = seq.ground_truth[: len(want)]
    assert abs(iou_many(got, truth).mean() - iou_many(want, truth).mean()) <= 0.03
    if name in SAME_ON_EVERY_ISA or _recording_isa():
        assert np.abs(got - want).max() < 1e-5  # the fixtures have 6 decimals


def test_plus_tracks_the_clip_and_reports_five_weights(clip):
    seq, frames = clip
    results = [r for r, _ in CAFTracker(CAFConfig.plus(threads=1)).track(frames, seq.init_box)]
    boxes = np.array([r.box for r in results])
    assert iou_many(boxes, seq.ground_truth).mean() > 0.8
    for r in results[1:]:
        w = [r.info[f"weight_{c}"] for c in ("gray", "gradient", "dcf", "color", "siamese")]
        assert min(w) >= 0 and sum(w) == pytest.approx(1.0)
        assert 0.0 <= r.confidence <= 1.0
    # the box's size follows the Siamese network's regression (siamese.box_size): not fixed
    assert len({round(b[2], 3) for b in boxes}) > 10


def test_plus_is_deterministic(clip):
    seq, frames = clip
    a = _boxes(CAFTracker(CAFConfig.plus(seed=2, threads=1)), frames[:15], seq.init_box)
    b = _boxes(CAFTracker(CAFConfig.plus(seed=2, threads=1)), frames[:15], seq.init_box)
    c = _boxes(CAFTracker(CAFConfig.plus(seed=3, threads=1)), frames[:15], seq.init_box)
    assert (a == b).all() and not (a == c).all()


@pytest.mark.slow
def test_plus_keeps_a_fast_blurred_target_that_caf_loses(shared_dir):
    # Deer: a deer's head jumping 20-40 px per frame with motion blur (OTB attributes MB, FM).
    # Measured over the 71 frames: caf 0.05 mean IoU (lost by frame 10), caf-plus 0.73.
    seq = load_otb_sequence(shared_dir / "data" / "otb" / "sequences", "Deer")
    frames = [seq.read_frame(i) for i in range(len(seq))]
    plus = iou_many(_boxes(CAFTracker(CAFConfig.plus(threads=1)), frames, seq.init_box), seq.ground_truth).mean()
    caf_boxes = _boxes(CAFTracker(particles__num_particles=300, threads=1), frames, seq.init_box)
    caf = iou_many(caf_boxes, seq.ground_truth).mean()
    assert plus > 0.5 and plus > caf + 0.3, (plus, caf)
