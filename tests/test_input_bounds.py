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
