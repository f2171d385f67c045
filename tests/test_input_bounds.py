"""Counts and names a user gives get a bound or a check before any work (issue 29 cases 8, 11-14, 16,
and the new-user list's flat-key help text and classifier count)."""

from __future__ import annotations

import sys

import pytest

from caftrack.foundation.errors import ConfigError
from caftrack.foundation.images import natural_key
from caftrack.registry import make_tracker, parse
from test_cli_track import CLIP, StubTracker, one_line_error, run

from synthetic import write_dataset


def test_bench_refuses_a_huge_seed_count_before_listing_jobs(tmp_path, capfd):
    root = write_dataset(tmp_path / "data", n_frames=3, names=["SynA"])
    code, _, err = run(["bench", "--root", root, "--subset", "SynA", "--trackers", "opencv-kcf",
                        "--seeds", 100000000, "--out", tmp_path / "runs", "--no-progress"], capfd)
    assert code == 2 and "--seeds must be at most 1000" in one_line_error(err)
    assert not (tmp_path / "runs").exists()


def test_train_refuses_views_that_cannot_fit_in_memory(tmp_path, capfd):
    code, _, err = run(["train", "--images", tmp_path / "none.npy", "--out", tmp_path / "w",
                        "--views", 100000000], capfd)
    assert code == 2 and "--views must be at most" in one_line_error(err)


def test_natural_sort_takes_digits_that_are_not_decimal():
    # '²'.isdigit() is True but int('²') fails: it used to crash the sort of a folder's frames
    names = ["a1²0.jpg", "a10.jpg", "a2.jpg", "a1.jpg"]
    assert sorted(names, key=natural_key) == ["a1.jpg", "a1²0.jpg", "a2.jpg", "a10.jpg"]


def test_the_librarys_keyword_spelling_works_in_a_variant():
    spec = parse("caf[particles__num_particles=50]")
    assert spec.name == "caf[particles.num_particles=50]"
    assert make_tracker("caf[particles__num_particles=50]").config.particles.num_particles == 50


def test_a_variant_nested_thousands_deep_is_refused_in_one_line():
    with pytest.raises(ConfigError, match="nested 3001 deep"):
        parse("caf[fusion.weights=" + "(" * 3000 + ")" * 3000 + "]")
    with pytest.raises(ConfigError, match="nested"):
        make_tracker("caf" + "[" * 50)


def test_a_frame_count_beyond_any_integer_tracks_every_frame(monkeypatch, tmp_path, capfd):
    import caftrack.cli.track as track_mod

    StubTracker.made = []
    monkeypatch.setattr(track_mod, "make_tracker", StubTracker)
    out = tmp_path / "b.txt"
    code, so, err = run(["track", CLIP / "img", "--box", "10,20,30,40", "--frames", 10 ** 20, "--out", out], capfd)
    assert code == 0, err
    assert len(out.read_text().splitlines()) == 100 and 10 ** 20 > sys.maxsize


def test_help_texts_suggest_keys_that_work_and_count_caf_plus_classifiers(capfd):
    for cmd in ("bench", "vot"):
        code, so, _ = run([cmd, "--help"], capfd)
        assert code == 0 and "num_particles=600" in so
        assert "caf[num_particles=600]" not in so
        assert "particles.num_particles=600" in so
    code, _, err = run(["track", CLIP / "img", "--box", "10,20,30,40", "--fusion", "gray"], capfd)
    assert code == 2 and "fuses 5 classifiers" in one_line_error(err)


@pytest.mark.parametrize("shape, box", [((1, 1), (0, 0, 1, 1)), ((1, 5000), (0, 0, 1, 1)),
                                        ((8, 8), (1, 1, 5, 5)), ((32, 32), (2, 2, 20, 20))])
def test_tld_refuses_frames_it_crashes_or_hangs_on(shape, box):
    """Issue 29 case 7: a segfault on 1 x 1 and 1 x 5000 frames, a hang on 8 x 8 with a 5 x 5 box."""
    import numpy as np

    from caftrack.baselines.opencv import OpenCVTracker
    from caftrack.foundation.errors import FrameError

    frame = np.full((*shape, 3), 128, np.uint8)
    with pytest.raises(FrameError, match="opencv-tld needs frames of at least 48x48 pixels"):
        OpenCVTracker("tld").init(frame, box)


def test_trax_descriptors_from_the_environment_are_checked(monkeypatch):
    """Issue 29 cases 17 and 20: TRAX_IN=abc gave a ValueError; a closed TRAX_OUT lost every reply."""
    import os

    from caftrack.foundation.errors import CaftrackError
    from caftrack.integrations.vot import _trax_fd

    for value, message in (("abc", "not a file descriptor number"), ("-1", "not a file descriptor number"),
                           ("987", "not an open file descriptor")):
        monkeypatch.setenv("TRAX_OUT", value)
        with pytest.raises(CaftrackError, match=message):
            _trax_fd("TRAX_OUT", os.W_OK)
    r, w = os.pipe()
    try:
        monkeypatch.setenv("TRAX_OUT", str(r))
        with pytest.raises(CaftrackError, match="open only for reading"):
            _trax_fd("TRAX_OUT", os.W_OK)
        monkeypatch.setenv("TRAX_IN", str(r))
        assert _trax_fd("TRAX_IN", os.R_OK) == r
    finally:
        os.close(r)
        os.close(w)


def test_linking_an_otb_subset_never_leaves_its_folder(tmp_path):
    """Issue 29 case 24: link_otb_subset(root, ['../Tiny'], out) made a link outside out."""
    from caftrack.foundation.errors import DatasetError
    from caftrack.integrations.got10k import link_otb_subset

    root = write_dataset(tmp_path / "data", n_frames=2, names=["SynA"])
    (tmp_path / "Tiny" / "img").mkdir(parents=True)
    for bad in ("../Tiny", "/abs/Tiny", "..", "a/b"):
        with pytest.raises(DatasetError, match="not a path"):
            link_otb_subset(root, [bad], tmp_path / "links")
    assert not (tmp_path / "links").exists()
    assert (link_otb_subset(root, ["SynA"], tmp_path / "links") / "SynA").is_symlink()


def test_export_into_the_run_folder_is_refused(tmp_path, capfd):
    """Issue 29 case 26: export RUNS --out RUNS gave a raw 'are the same file' message."""
    root = write_dataset(tmp_path / "data", n_frames=3, names=["SynA"])
    runs = tmp_path / "runs"
    code, _, err = run(["bench", "--root", root, "--subset", "SynA", "--trackers", "opencv-kcf", "--out", runs,
                        "--no-progress"], capfd)
    assert code == 0, err
    for out in (runs, runs / "sub"):
        code, _, err = run(["export", runs, "--out", out, "--format", "got10k"], capfd)
        assert code == 2 and "is inside the run folder" in one_line_error(err)


@pytest.mark.parametrize("manifest", ['{"trackers": 5}', '{"seeds": "x"}', '{"trackers": [null]}',
                                      '{"folders": {"caf": 3}}', '{"sequences": [1]}'])
def test_a_manifest_with_wrong_field_types_is_refused_before_any_job(tmp_path, capfd, manifest):
    """Issue 29 case 10: valid JSON with wrong types ran every job, then failed (or kept a folder
    named None); report failed on it too."""
    root = write_dataset(tmp_path / "data", n_frames=3, names=["SynA"])
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "manifest.json").write_text(manifest)
    code, _, err = run(["bench", "--root", root, "--subset", "SynA", "--trackers", "opencv-kcf", "--out", runs,
                        "--no-progress"], capfd)
    assert code == 2 and "manifest.json is damaged" in one_line_error(err)
    assert sorted(p.name for p in runs.iterdir()) == ["manifest.json"]  # no job ran
    assert (runs / "manifest.json").read_text() == manifest  # and it was not replaced
    code, _, err = run(["report", runs, "--out", tmp_path / "rep"], capfd)
    assert code == 2 and "manifest.json is damaged" in one_line_error(err)


def test_scale_settings_whose_combination_explodes_are_refused():
    """Issue 29 case 9: scale.count=101 with step 1.5 gave a raw cv2.error; 41 tried to allocate 22 GB."""
    for count in (101, 41):
        with pytest.raises(ConfigError, match="searches up to .* at most 4x"):
            make_tracker(f"caf-plus[scale.enabled=true,scale.count={count},scale.step=1.5]")
    assert make_tracker("caf-plus[scale.enabled=true,scale.count=101,scale.step=1.02]").config.scale.count == 101


def test_files_that_are_not_utf8_or_not_numbers_give_one_line(tmp_path, capfd):
    """Issue 29 case 15: a non-UTF-8 attributes TSV, a binary existing vot --log, binary or
    non-numeric times.txt / frames.csv under report: tracebacks."""
    from caftrack.foundation.errors import AnnotationError, DatasetError
    from caftrack.integrations.vot import _FrameLog
    from caftrack.io.otb import read_attribute_tsv
    from caftrack.io.track_log import read_track_log

    tsv = tmp_path / "attrs.tsv"
    tsv.write_bytes(b"sequence\tIV\nSyn\xe9A\t1\n")
    with pytest.raises(DatasetError, match="is not UTF-8 text"):
        read_attribute_tsv(tsv)
    binary = tmp_path / "f.csv"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    with pytest.raises(AnnotationError, match="not UTF-8 text"):
        read_track_log(binary)
    from caftrack.foundation.errors import CaftrackError

    with pytest.raises(CaftrackError, match="holds a log with other columns"):
        _FrameLog(binary, ("gray",))
    root = write_dataset(tmp_path / "data", n_frames=3, names=["SynA"])
    runs = tmp_path / "runs"
    code, _, err = run(["bench", "--root", root, "--subset", "SynA", "--trackers", "opencv-kcf", "--out", runs,
                        "--no-progress"], capfd)
    assert code == 0, err
    times = runs / "opencv-kcf" / "SynA.times.txt"
    for bad in (b"\xff\xfe\x00", b"0.1\nabc\n"):
        times.write_bytes(bad)
        code, _, err = run(["report", runs, "--root", root, "--out", tmp_path / "rep", "--no-plots"], capfd)
        assert code == 2 and "is not a list of seconds" in one_line_error(err)


def test_report_says_when_a_result_changed_after_bench_wrote_it(tmp_path, capfd):
    """Issue 29 case 25: report scored a file whose checksum no longer matched its job.json without a word."""
    root = write_dataset(tmp_path / "data", n_frames=4, names=["SynA", "SynB"])
    runs = tmp_path / "runs"
    code, _, err = run(["bench", "--root", root, "--subset", "SynA,SynB", "--trackers", "opencv-kcf", "--out", runs,
                        "--no-progress"], capfd)
    assert code == 0, err
    code, _, err = run(["report", runs, "--out", tmp_path / "rep", "--no-plots", "--no-html"], capfd)
    assert code == 0 and "changed after bench" not in err
    res = runs / "opencv-kcf" / "SynB.txt"
    res.write_text(res.read_text().replace("\n", "\n", 1).replace(res.read_text().splitlines()[1], "1,1,5,5", 1))
    code, _, err = run(["report", runs, "--out", tmp_path / "rep", "--no-plots", "--no-html"], capfd)
    assert code == 0 and "opencv-kcf seed 0: SynB.txt changed after bench wrote them" in err
    assert "SynB.txt changed after bench wrote them" in (tmp_path / "rep" / "report.md").read_text()


def test_a_bad_opencv_thread_variable_is_named(monkeypatch):
    """Issue 29 case 28: OPENCV_FOR_THREADS_NUM=abc was reported as 'cannot start on box ...'."""
    from caftrack.baselines.opencv import OpenCVTracker
    from caftrack.foundation.errors import CaftrackError

    monkeypatch.setenv("OPENCV_FOR_THREADS_NUM", "abc")
    with pytest.raises(CaftrackError, match="OPENCV_FOR_THREADS_NUM='abc' is not a whole number"):
        OpenCVTracker("kcf")
    monkeypatch.setenv("OPENCV_FOR_THREADS_NUM", "2")
    assert OpenCVTracker("kcf").kind == "kcf"


def test_bench_says_what_it_leaves_out_and_refuses_bad_folders_and_flags(tmp_path, capfd):
    """Issue 29 case 27: fewer ground-truth lines than images tracked silently; a missing
    --annotations folder and attribute values like 'yes' or unknown columns were ignored."""
    root = write_dataset(tmp_path / "data", n_frames=5, names=["SynA"])
    gt = root / "SynA" / "groundtruth_rect.txt"
    gt.write_text("\n".join(gt.read_text().splitlines()[:3]) + "\n")
    args = ["bench", "--root", root, "--subset", "SynA", "--trackers", "opencv-kcf", "--no-progress"]
    code, _, err = run(args + ["--out", tmp_path / "r1"], capfd)
    assert code == 0 and "SynA: its ground truth has 3 boxes for 5 images: only the first 3 frames" in err
    code, _, err = run(args + ["--out", tmp_path / "r2", "--annotations", tmp_path / "nowhere"], capfd)
    assert code == 2 and "--annotations" in one_line_error(err) and "is not a folder" in err
    for table, message in (("sequence\tIV\nSynA\tyes\n", "IV='yes': each flag is 0 or 1"),
                           ("sequence\tIV\tXX\nSynA\t1\t0\n", "unknown column(s) XX")):
        tsv = tmp_path / "a.tsv"
        tsv.write_text(table)
        code, _, err = run(args + ["--out", tmp_path / "r3", "--attributes", tsv], capfd)
        assert code == 2 and message in one_line_error(err)


def test_a_fine_tuning_of_minutes_is_refused_before_init():
    """Issue 29 case 30: init_iterations=10000 with 10000 negatives spent over a minute in init, silently."""
    with pytest.raises(ConfigError, match=r"init fine-tuning's iterations x samples is 10000 x 10010"):
        make_tracker("caf[autoencoder.init_iterations=10000,autoencoder.init_negatives=10000]")
    with pytest.raises(ConfigError, match="online fine-tuning"):
        make_tracker("caf[autoencoder.iterations=10000,autoencoder.num_negatives=1000]")
    assert make_tracker("caf[autoencoder.init_iterations=5000]").config.autoencoder.init_iterations == 5000


def test_new_user_stumbles(tmp_path, capfd):
    """Issue 29's new-user list: -h, bare caftrack, bench's default tracker, --box 1_00, export
    --seed -1, one gray JPEG among colour frames."""
    code, so, _ = run(["-h"], capfd)
    assert code == 0 and "Commands:" in so
    code, so, _ = run(["track", "-h"], capfd)
    assert code == 0 and "--box" in so and "caf needs at least 15" in " ".join(so.split())
    code, so, err = run([], capfd)
    assert code == 0 and "Commands:" in so + err
    code, so, _ = run(["bench", "--help"], capfd)
    assert "[default: caf-plus]" in " ".join(so.split())  # as track and vot
    code, _, err = run(["track", CLIP / "img", "--box", "1_00,20,30,40"], capfd)
    assert code == 2 and "is not 4 numbers" in one_line_error(err)
    code, _, err = run(["export", tmp_path, "--out", tmp_path / "x", "--seed", -1], capfd)
    assert code == 2 and "-1 is not in the range x>=0" in one_line_error(err)
    # a gray JPEG among colour ones is tracked, as bench tracks it
    import shutil

    import cv2

    from caftrack.io.frames import open_source

    seq = tmp_path / "mixed"
    seq.mkdir()
    for i in range(1, 4):
        shutil.copy(CLIP / "img" / f"{i:04d}.jpg", seq / f"{i:04d}.jpg")
    img = cv2.imread(str(seq / "0002.jpg"), cv2.IMREAD_GRAYSCALE)
    cv2.imwrite(str(seq / "0002.jpg"), img)
    frames = list(open_source(seq))
    assert [f.shape for f in frames] == [frames[0].shape] * 3 and frames[0].ndim == 3


def test_messages_that_say_where_and_what_to_do(tmp_path, capfd):
    """Issue 29's new-user list: a URL source was mangled ('http:/127.0.0.1:9/x.mp4 does not exist'; since
    issue 31 streams are read, and one that cannot be opened says so); a NaN first ground-truth box named
    no file or line; an OTB-named folder with fewer frames did not say why; report after its manifest's
    root vanished said only 'pass --root'."""
    code, _, err = run(["track", "http://127.0.0.1:9/x.mp4", "--box", "1,2,3,4"], capfd)
    assert code == 2 and "http://127.0.0.1:9/x.mp4 cannot be opened (unreachable" in one_line_error(err)
    from test_cli_track import copy_clip

    seq = copy_clip(tmp_path, 3)
    gt = seq / "groundtruth_rect.txt"
    gt.write_text("nan,2,3,4\n" + "\n".join(gt.read_text().splitlines()[1:]) + "\n")
    code, _, err = run(["track", seq], capfd)
    line = one_line_error(err)
    assert code == 2 and f"{gt} line 1" in line and "give --box" in line
    otb_named = tmp_path / "Deer"  # OTB's Deer has 71 frames
    seq.rename(otb_named)
    gt = otb_named / "groundtruth_rect.txt"
    gt.write_text("\n".join((CLIP / "groundtruth_rect.txt").read_text().splitlines()[:3]) + "\n")
    code, _, err = run(["track", otb_named], capfd)
    assert code == 2 and "rename the folder" in one_line_error(err)
    root = write_dataset(tmp_path / "data", n_frames=3, names=["SynA"])
    runs = tmp_path / "runs"
    code, _, err = run(["bench", "--root", root, "--subset", "SynA", "--trackers", "opencv-kcf", "--out", runs,
                        "--no-progress"], capfd)
    assert code == 0, err
    root.rename(tmp_path / "moved")
    code, _, err = run(["report", runs, "--out", tmp_path / "rep", "--no-plots", "--no-html"], capfd)
    line = one_line_error(err)
    assert code == 2 and f"the sequences root {root}" in line and "is not a folder" in line and "--root" in line


def test_stale_keeps_every_generation(tmp_path):
    """Issue 29's new-user list: stale/ kept only the last generation of a job rerun twice."""
    from caftrack.bench.layout import JobFiles

    files = JobFiles.of(tmp_path, "opencv-kcf", "SynA", 0)
    files.folder.mkdir(parents=True)
    for generation in ("first", "second", "third"):
        files.results.write_text(f"{generation}\n")
        files.set_aside()
        assert not files.results.exists()
    stale = files.stale
    assert (stale / "SynA.txt").read_text() == "third\n"
    assert (stale / "SynA.txt.1").read_text() == "first\n" and (stale / "SynA.txt.2").read_text() == "second\n"
