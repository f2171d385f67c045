"""Every preset, read from its data file (src/caftrack/presets/), gives the boxes its release gave;
caf-plus end to end.

* every preset file names a parent that exists, a version, a description and the fixture that
  pins its boxes on the bundled clip (seed 0, threads 1): ``caf`` and its three ablations recorded
  from the code before any caf-plus lever was added, ``caf-plus-0.1`` from commit b4ff40d,
  ``caf-plus-0.2`` from 0693bc7, the later ones from 0.9.0's code before the redesign of issue 30
  (so nothing but code moved); the registry, ``tracker_name`` and ``caftrack trackers`` read them;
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
from caftrack.foundation.cpu import bfloat16_is_native, cpu_flags
from caftrack.presets import presets
from caftrack.registry import make_tracker, parse

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"
FIXTURES = ROOT / "tests" / "fixtures"
PRESETS = presets()


@pytest.fixture(scope="module")
def clip():
    seq = load_folder_sequence(CLIP / "img", CLIP / "groundtruth_rect.txt", name="CarDark-100")
    return seq, [seq.read_frame(i) for i in range(len(seq))]


def _boxes(tracker, frames, box):
    return np.array([r.box for r, _ in tracker.track(frames, box)])


def _fixture(spec: str) -> np.ndarray:
    """A preset's ``fixture``: ``file`` (rows ``frame x y w h``) or ``file:label`` (rows ``label frame x y w h``)."""
    file, _, label = spec.partition(":")
    rows = [ln.split() for ln in (FIXTURES / file).read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    if label:
        rows = [r[1:] for r in rows if r[0] == label]
    return np.array([[float(v) for v in r[1:]] for r in rows])


def test_every_preset_file_is_complete_and_its_chain_resolves():
    assert {"caf", "caf-plus"} <= set(PRESETS) and len(PRESETS) >= 12
    for name, p in PRESETS.items():
        assert p.description and "\n" not in p.description, name
        assert len(_fixture(p.fixture)) >= 30, name
        if p.parent is not None:  # a child ships in its parent's release or later
            assert tuple(map(int, p.version.split("."))) >= tuple(map(int, PRESETS[p.parent].version.split("."))), name
    # caf-plus is the newest caf-plus, a diff over the release before it
    newest = max((p for p in PRESETS.values() if p.name.startswith("caf-plus")),
                 key=lambda p: tuple(map(int, p.version.split("."))))
    assert newest.name == "caf-plus" and PRESETS["caf-plus"].parent == "caf-plus-0.10"


@pytest.mark.parametrize("name", list(PRESETS))
def test_the_registry_tracker_name_and_config_read_the_preset_files(name):
    cfg = CAFConfig.preset(name)
    tracker = make_tracker(name)
    assert tracker.name == name and tracker.config == cfg
    assert CAFTracker(cfg).name == name  # one naming rule: a config names itself as the registry does


def test_one_naming_rule_for_variants():
    """A config that is no preset is named after the preset it differs from least, with the keys
    that differ, as the registry names the variant (0.9 named both ``caf-plus``, or ``caf-custom``)."""
    variant = "caf-plus[particles.num_particles=400]"
    assert CAFTracker(CAFConfig.plus(particles__num_particles=400)).name == make_tracker(variant).name == variant
    assert parse("caf[motion.velocity=0.5]").name == CAFTracker(CAFConfig().replace(motion__velocity=0.5)).name
    old = CAFConfig.preset("caf-plus-0.8", autoencoder__precision="float32")
    assert CAFTracker(old).name == "caf-plus-0.8[autoencoder.precision=float32]"


#: the CPU the fixtures of presets with Siamese (onnxruntime) or bfloat16 arithmetic were recorded
#: on: AVX-512 with bfloat16 units (the 2-core AMD EPYC VM). onnxruntime's convolutions take
#: AVX-512 or AVX2 kernels by the CPU's flags (no variable caps them), and oneDNN's bfloat16
#: products differ without units; an AVX2 EPYC put caf-plus-0.2's boxes up to 1.49 px from its
#: fixture (issue 27). There such presets are held to the same track and accuracy, not to the bit.
def _needs(name: str) -> tuple[bool, bool]:
    """``(AVX-512, bfloat16 units)``: what this CPU needs to do ``name``'s arithmetic as the
    recording's did. PyTorch and NumPy on one thread round alike on every x86 width (caf and
    caf-plus-0.1: neither); with the Siamese network (and bfloat16 products) the recording's vector
    width (and units) are needed."""
    cfg = CAFConfig.preset(name)
    a = cfg.autoencoder
    if "siamese" not in cfg.classifiers and a.precision == a.tune_precision == "float32":
        return False, False
    # "auto" was bfloat16 where the fixtures were recorded: the same boxes need the units in use
    return True, any(p != "float32" for p in (a.precision, a.tune_precision))


def _exact_here(name: str) -> bool:
    avx512, units = _needs(name)
    return (not avx512 or "avx512f" in cpu_flags()) and (not units or bfloat16_is_native())


#: each preset's boxes on the clip, tracked once for the two fixture tests
_TRACKED: dict[str, np.ndarray] = {}


def _tracked(clip, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(got, want)``: preset ``name``'s boxes on the clip (seed 0, one thread) and its fixture's."""
    seq, frames = clip
    want = _fixture(PRESETS[name].fixture)
    if name not in _TRACKED:
        _TRACKED[name] = _boxes(make_tracker(name, threads=1), frames[: len(want)], seq.init_box)
    return _TRACKED[name], want


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_keeps_its_fixtures_track(clip, name):
    """On every CPU: the same track as the fixture's (a kernel that rounds differently moves a box
    by a pixel or two, and the particle filter carries it on) and the same accuracy."""
    seq, _ = clip
    got, want = _tracked(clip, name)
    assert got.shape == want.shape
    assert iou_many(got, want).mean() >= 0.9
    truth = seq.ground_truth[: len(want)]
    assert abs(iou_many(got, truth).mean() - iou_many(want, truth).mean()) <= 0.03


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_gives_its_fixtures_boxes(clip, name):
    """Byte for byte (to the fixture's 6 decimals) where this CPU does the recording's arithmetic
    (:func:`_exact_here`); elsewhere skipped, naming the CPU, so that the report shows it."""
    if not _exact_here(name):
        from caftrack.foundation.cpu import features_line

        need = "AVX-512 with bfloat16 units" if _needs(name)[1] else "AVX-512"
        pytest.skip(f"{name}: its fixture's arithmetic needs {need} (the recording's); {features_line()}")
    got, want = _tracked(clip, name)
    assert got.shape == want.shape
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


def test_the_cli_listing_and_the_docs_name_every_preset(capsys):
    from caftrack.cli import main

    assert main(["trackers"]) == 0
    lines = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines()}
    docs = "".join((ROOT / f).read_text() for f in ("README.md", "docs/caf-plus.md", "docs/changelog.md"))
    for name, p in PRESETS.items():
        assert p.description in lines[name] and p.version in lines[name]
        assert f"`{name}`" in docs, f"no doc names preset {name}"
    assert "opencv-csrt" in lines and "(recommended)" in lines["caf-plus"]
