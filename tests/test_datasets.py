"""caftrack.bench.datasets and caftrack.io.otb: OTB loaders on tiny synthetic sequences in each
quirky layout, subsets and attribute tables."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from caftrack.bench import datasets as D
from caftrack.foundation.errors import AnnotationError, DatasetError, FrameError, FrameRangeError
from caftrack.io import otb
from caftrack.io.frames import open_source
from caftrack.io.results import read_boxes

_RGB = cv2.imencode(".jpg", np.full((6, 8, 3), (10, 120, 240), np.uint8))[1].tobytes()
_GRAY = cv2.imencode(".jpg", np.full((6, 8), 77, np.uint8))[1].tobytes()


def make_seq(root: Path, folder: str, n_images: int, gt_lines: dict[str, list[str]], gray=False, first=1):
    """Write ``root/folder/img/0001.jpg ...`` (images first..n_images) and the given gt files."""
    img = root / folder / "img"
    img.mkdir(parents=True)
    data = _GRAY if gray else _RGB
    for i in range(first, n_images + 1):
        (img / f"{i:04d}.jpg").write_bytes(data)
    for fname, lines in gt_lines.items():
        (root / folder / fname).write_text("\n".join(lines) + "\n")
    return root / folder


def lines(n, sep=",", start=1):
    """n ground-truth lines, line k = ``k, k+100, 20, 30`` (1-based image k+start-1 ... )."""
    return [sep.join(str(v) for v in (k, k + 100, 20, 30)) for k in range(start, start + n)]


def test_tab_delimited_rgb_sequence(tmp_path):
    make_seq(tmp_path, "Foo", 5, {"groundtruth_rect.txt": lines(5, "\t")})
    s = D.load_otb_sequence(tmp_path, "Foo")
    assert s.name == "Foo" and len(s) == 5
    assert s.init_box == (0.0, 100.0, 20.0, 30.0)  # 1-based (1, 101) -> 0-based (0, 100)
    np.testing.assert_array_equal(s.ground_truth[4], [4, 104, 20, 30])
    f = s.read_frame(0)
    assert f.dtype == np.uint8 and f.shape == (6, 8, 3)
    assert abs(int(f[0, 0, 0]) - 10) < 6 and abs(int(f[0, 0, 2]) - 240) < 6  # BGR order kept
    assert s.attributes == frozenset()


def test_gray_jpeg_is_returned_as_bgr(tmp_path):
    make_seq(tmp_path, "Car4", 659, {"groundtruth_rect.txt": lines(659, "\t")}, gray=True)
    s = D.load_otb_sequence(tmp_path, "Car4")
    f = s.read_frame(3)
    assert f.shape == (6, 8, 3) and f.dtype == np.uint8
    assert (f[..., 0] == f[..., 1]).all() and (f[..., 1] == f[..., 2]).all()
    assert s.attributes == frozenset({"IV", "SV"})


def test_david_starts_at_image_300(tmp_path):
    make_seq(tmp_path, "David", 770, {"groundtruth_rect.txt": lines(471)})
    s = D.load_otb_sequence(tmp_path, "David")
    assert len(s) == 471
    assert s.frames[0].name == "0300.jpg" and s.frames[-1].name == "0770.jpg"
    assert s.init_box == (0.0, 100.0, 20.0, 30.0)  # gt line 1 belongs to image 300


def test_david_needs_only_its_own_images(tmp_path):
    make_seq(tmp_path, "David", 770, {"groundtruth_rect.txt": lines(471)}, first=300)
    assert len(D.load_otb_sequence(tmp_path, "David")) == 471


def test_football1_uses_frames_1_to_74_of_81(tmp_path):
    make_seq(tmp_path, "Football1", 81, {"groundtruth_rect.txt": lines(74)})
    s = D.load_otb_sequence(tmp_path, "Football1")
    assert len(s) == 74 and s.frames[-1].name == "0074.jpg"


def test_jogging_two_targets_share_one_folder(tmp_path):
    make_seq(tmp_path, "Jogging", 307, {
        "groundtruth_rect.1.txt": lines(307),
        "groundtruth_rect.2.txt": lines(307, start=50),
    })
    j1 = D.load_otb_sequence(tmp_path, "Jogging-1")
    j2 = D.load_otb_sequence(tmp_path, "Jogging-2")
    assert j1.frames == j2.frames and len(j1) == 307
    assert j1.init_box == (0.0, 100.0, 20.0, 30.0)
    assert j2.init_box == (49.0, 149.0, 20.0, 30.0)
    assert j1.attributes == frozenset({"OPR", "OCC", "DEF"})
    assert otb.otb_names("available", tmp_path) == ["Jogging-1", "Jogging-2"]


def test_tiger1_ope_starts_at_image_6(tmp_path):
    make_seq(tmp_path, "Tiger1", 354, {"groundtruth_rect.txt": lines(354)})
    s = D.load_otb_sequence(tmp_path, "Tiger1")
    assert len(s) == 349 and s.ground_truth.shape == (349, 4)
    assert s.frames[0].name == "0006.jpg" and s.frames[-1].name == "0354.jpg"
    assert s.init_box == (5.0, 105.0, 20.0, 30.0)  # gt line 6


def test_ground_truth_falls_back_to_annotations_dir(tmp_path):
    seqs = tmp_path / "sequences"
    make_seq(seqs, "Tiger1", 354, {})
    (tmp_path / "annotations").mkdir()
    (tmp_path / "annotations" / "Tiger1.txt").write_text("\n".join(lines(354)))
    s = D.load_otb_sequence(seqs, "Tiger1")
    assert len(s) == 349 and s.init_box == (5.0, 105.0, 20.0, 30.0)


def test_invalid_ground_truth_rows_are_kept(tmp_path):
    gt = lines(4)
    gt[2] = "0,0,0,0"
    make_seq(tmp_path, "Foo", 4, {"groundtruth_rect.txt": gt})
    s = D.load_otb_sequence(tmp_path, "Foo")
    assert len(s) == 4
    np.testing.assert_array_equal(s.ground_truth[2], [-1, -1, 0, 0])


def test_missing_image_raises_dataset_error(tmp_path):
    d = make_seq(tmp_path, "Football1", 81, {"groundtruth_rect.txt": lines(74)})
    (d / "img" / "0040.jpg").unlink()
    with pytest.raises(DatasetError, match=r"Football1.*missing.*40"):
        D.load_otb_sequence(tmp_path, "Football1")


def test_fewer_images_than_ground_truth_raises(tmp_path):
    make_seq(tmp_path, "Foo", 3, {"groundtruth_rect.txt": lines(5)})
    with pytest.raises(DatasetError, match="Foo"):
        D.load_otb_sequence(tmp_path, "Foo")


def test_ground_truth_count_mismatch_with_table_raises(tmp_path):
    make_seq(tmp_path, "Football1", 81, {"groundtruth_rect.txt": lines(70)})
    with pytest.raises(FrameRangeError,
                       match=r"Football1.*groundtruth_rect.txt has 70 boxes.*expects 74 \(frames 1-74\)"):
        D.load_otb_sequence(tmp_path, "Football1")
    # the toolkit annotations are cut by the same rule, with the same error
    (tmp_path / "annotations").mkdir()
    (tmp_path / "annotations" / "Football1.txt").write_text("\n".join(lines(70)) + "\n")
    with pytest.raises(FrameRangeError, match=r"Football1.*Football1.txt has 70 boxes.*expects 74"):
        otb.annotation_ground_truth(tmp_path / "annotations", "Football1")
    assert issubclass(FrameRangeError, AnnotationError) and issubclass(FrameRangeError, DatasetError)


def test_missing_folder_and_ground_truth(tmp_path):
    with pytest.raises(DatasetError, match="Nope"):
        D.load_otb_sequence(tmp_path, "Nope")
    make_seq(tmp_path, "Foo", 3, {})
    with pytest.raises(DatasetError, match="Foo.*ground truth"):
        D.load_otb_sequence(tmp_path, "Foo")


def test_corrupt_frame_raises_frame_error_naming_file(tmp_path):
    d = make_seq(tmp_path, "Foo", 3, {"groundtruth_rect.txt": lines(3)})
    (d / "img" / "0002.jpg").write_bytes(b"not a jpeg")
    s = D.load_otb_sequence(tmp_path, "Foo")
    s.read_frame(0)
    with pytest.raises(FrameError, match="0002.jpg"):
        s.read_frame(1)


def test_load_otb_subset_list(tmp_path):
    make_seq(tmp_path, "Foo", 3, {"groundtruth_rect.txt": lines(3)})
    make_seq(tmp_path, "Bar", 2, {"groundtruth_rect.txt": lines(2)})
    seqs = D.load_otb(tmp_path, "Bar, Foo")
    assert [s.name for s in seqs] == ["Bar", "Foo"] and [len(s) for s in seqs] == [2, 3]


def test_folder_sequence_natural_order_and_errors(tmp_path):
    frames = tmp_path / "clip"
    frames.mkdir()
    png = cv2.imencode(".png", np.zeros((4, 4, 3), np.uint8))[1].tobytes()
    for n in ("frame10.png", "frame2.png", "frame1.PNG", "notes.txt"):
        (frames / n).write_bytes(png)
    gt = tmp_path / "gt.txt"
    gt.write_text("1,1,2,2\n2,2,2,2\n3,3,2,2\n")
    s = D.load_folder_sequence(frames, gt)
    assert s.name == "clip" and [f.name for f in s.frames] == ["frame1.PNG", "frame2.png", "frame10.png"]
    assert s.read_frame(2).shape == (4, 4, 3)
    gt.write_text("1,1,2,2\n")
    with pytest.raises(DatasetError, match="mine.*1 boxes for 3 images"):
        D.load_folder_sequence(frames, gt, name="mine")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DatasetError, match="no images"):
        D.load_folder_sequence(empty, gt)


def test_sequence_is_frozen_and_ground_truth_read_only(tmp_path):
    make_seq(tmp_path, "Foo", 2, {"groundtruth_rect.txt": lines(2)})
    s = D.load_otb_sequence(tmp_path, "Foo")
    with pytest.raises(AttributeError):
        s.name = "x"
    with pytest.raises(ValueError):
        s.ground_truth[0, 0] = 5
    with pytest.raises(DatasetError):
        D.Sequence("bad", (Path("a.jpg"),), np.zeros((2, 4)))


def test_otb_names_and_attribute_tables():
    n13 = otb.otb_names("otb2013")
    assert len(n13) == 51 and n13[0] == "Basketball" and n13[-1] == "Woman"
    assert "Jogging-1" in n13 and "Jogging-2" in n13 and "Jogging" not in n13
    n100 = otb.otb_names("otb100")
    assert len(n100) == 100 and set(n13) <= set(n100) and "Human4-2" in n100
    assert otb.otb_names("Car4, David,Car4") == ["Car4", "David"]
    assert otb.otb_names(["Tiger1"]) == ["Tiger1"]
    with pytest.raises(DatasetError):
        otb.otb_names("available")
    t = otb.attributes_table("otb2013")
    assert len(t) == 51 and t["Tiger1"] == frozenset({"IV", "OPR", "OCC", "DEF", "MB", "FM", "IPR"})
    counts = {a: sum(a in f for f in t.values()) for a in otb.ATTRIBUTES}
    # the OTB-2013 paper's attribute counts
    assert counts == {"IV": 25, "OPR": 39, "SV": 28, "OCC": 29, "DEF": 19, "MB": 12, "FM": 17,
                      "IPR": 31, "OV": 6, "BC": 21, "LR": 4}
    assert len(otb.attributes_table("otb100")) == 100
    assert otb.ATTRIBUTES == ("IV", "OPR", "SV", "OCC", "DEF", "MB", "FM", "IPR", "OV", "BC", "LR")
    assert otb.ATTRIBUTE_NAMES["IV"] == "illumination variation"
    with pytest.raises(DatasetError):
        otb.attributes_table("vot")


def test_shared_sequences_load(shared_dir):
    root = shared_dir / "data" / "otb" / "sequences"
    if not root.is_dir():
        pytest.skip(f"{root} not found")
    names = otb.otb_names("available", root)
    assert "Football1" in names and "Car4" in names
    f1 = D.load_otb_sequence(root, "Football1")
    assert len(f1) == 74
    car4 = D.load_otb_sequence(root, "Car4")
    assert car4.read_frame(0).ndim == 3
    ann = shared_dir / "data" / "otb" / "annotations" / "Car4.txt"
    np.testing.assert_array_equal(car4.ground_truth, read_boxes(ann))


def test_target_not_in_otb2013_table_starts_at_its_lowest_image(tmp_path):
    # OTB-100 folders such as BlurCar1 do not start at 0001; BlurCar1 is not an OTB-2013 target
    assert "BlurCar1" not in otb.otb2013_frames()
    make_seq(tmp_path, "BlurCar1", 260, {"groundtruth_rect.txt": lines(14, start=247)}, first=247)
    s = D.load_otb_sequence(tmp_path, "BlurCar1")
    assert len(s) == 14
    assert s.frames[0].name == "0247.jpg" and s.frames[-1].name == "0260.jpg"
    assert s.init_box == (246.0, 346.0, 20.0, 30.0)


def test_sequence_and_open_source_read_the_same_frames(tmp_path):
    """One frame-source contract: the benchmark's Sequence and caftrack track's open_source give
    the same frames of an OTB target and the same ground truth; gray images come out of the
    Sequence as three equal BGR channels and out of open_source as stored."""
    make_seq(tmp_path, "Tiger1", 354, {"groundtruth_rect.txt": lines(354)}, gray=True)
    seq = D.load_otb_sequence(tmp_path, "Tiger1")
    src = open_source(tmp_path / "Tiger1")
    assert seq.frames == src.files and len(seq) == len(src) == 349
    np.testing.assert_array_equal(seq.ground_truth, src.ground_truth)
    assert seq.init_box == src.init_box == (5.0, 105.0, 20.0, 30.0)
    for a, b in zip(list(seq)[:3], list(src)[:3]):
        assert b.shape == (6, 8) and a.shape == (6, 8, 3)
        assert all((a[..., c] == b).all() for c in range(3))


def test_target_folders_frame_ranges_and_annotation_folders(tmp_path):
    assert otb.target_folder("Jogging-2", tmp_path) == ("Jogging", "groundtruth_rect.2.txt")
    assert otb.target_folder("Car4", tmp_path) == ("Car4", "groundtruth_rect.txt")
    (tmp_path / "Odd-1").mkdir()  # a folder named like a shared-folder target is its own target
    assert otb.target_folder("Odd-1", tmp_path) == ("Odd-1", "groundtruth_rect.txt")
    assert otb.frame_range("David") == (300, 770, 300) and otb.frame_range("Tiger1") == (1, 354, 6)
    assert otb.frame_range("BlurCar1", first_image=247, n_boxes=14) == (247, 260, 247)
    seqs = tmp_path / "sequences"
    seqs.mkdir()
    assert otb.annotation_folders(seqs) == []
    (tmp_path / "annotations").mkdir()
    assert otb.annotation_folders(seqs) == [tmp_path / "annotations"]
    (seqs / "annotations").mkdir()
    assert otb.annotation_folders(seqs) == [seqs / "annotations", tmp_path / "annotations"]
    d = make_seq(tmp_path, "Jogging", 3, {"groundtruth_rect.1.txt": lines(3)})
    assert otb.target_of_folder(d) == "Jogging-1" and otb.target_of_folder(tmp_path / "Odd-1") is None
