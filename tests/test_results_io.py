"""caftrack.io.results: OTB box files (1-based on disk, 0-based in memory)."""

import os

import numpy as np
import pytest

from caftrack.foundation.errors import AnnotationError
from caftrack.io.results import format_box_line, read_boxes, write_boxes


@pytest.mark.parametrize(
    "text",
    [
        "11,21,30,40\n2,3,4,5\n",
        "11\t21\t30\t40\r\n2\t3\t4\t5\r\n",
        "11 21  30 40\n2 3 4 5",  # spaces, no final newline
        "11, 21, 30, 40\n2,3,4,5\n\n\n",  # comma + space, trailing blank lines
    ],
)
def test_read_boxes_delimiters_and_1_based_shift(tmp_path, text):
    p = tmp_path / "gt.txt"
    p.write_bytes(text.encode())
    b = read_boxes(p)
    assert b.dtype == float and b.shape == (2, 4)
    np.testing.assert_array_equal(b, [[10, 20, 30, 40], [1, 2, 4, 5]])


def test_read_boxes_keeps_nan_rows(tmp_path):
    p = tmp_path / "r.txt"
    p.write_text("5,5,10,10\nNaN,NaN,NaN,NaN\nnan,nan,nan,nan\n")
    b = read_boxes(p)
    assert b.shape == (3, 4)
    np.testing.assert_array_equal(b[0], [4, 4, 10, 10])
    assert np.isnan(b[1:]).all()


@pytest.mark.parametrize(
    "text,lineno",
    [("1,2,3,4\n1,2,3\n", 2), ("1,2,3,4\n1,2,x,4\n", 2), ("1,2,3,4,5\n", 1), ("1,2,3,4\n\n1,2,3,4\n", 2)],
)
def test_read_boxes_malformed_line_names_file_and_line(tmp_path, text, lineno):
    p = tmp_path / "bad.txt"
    p.write_text(text)
    with pytest.raises(AnnotationError) as ei:
        read_boxes(p)
    msg = str(ei.value)
    assert "bad.txt" in msg and f"line {lineno}" in msg and "\n" not in msg


def test_read_boxes_missing_file(tmp_path):
    with pytest.raises(AnnotationError, match="not found"):
        read_boxes(tmp_path / "nope.txt")


def test_write_boxes_format_and_round_trip(tmp_path):
    boxes = np.array([[11.0, 33.0, 50.0, 60.0], [0.5, 1.25, 10.123449, 7.0], [np.nan] * 4, [-1.0, -2.0, 3.0, 4.0]])
    p = tmp_path / "out" / "Seq.txt"
    write_boxes(p, boxes)
    assert p.read_text() == "12,34,50,60\n1.5,2.25,10.1234,7\nNaN,NaN,NaN,NaN\n0,-1,3,4\n"
    back = read_boxes(p)
    np.testing.assert_allclose(back[[0, 1, 3]], boxes[[0, 1, 3]], atol=1e-4)
    assert np.isnan(back[2]).all()
    # atomic: no temporary file left behind, file readable by others
    assert os.listdir(p.parent) == ["Seq.txt"]


def test_format_box_line_no_negative_zero():
    assert format_box_line((-1.00001, 0.0, 2.0, 3.0)) == "0,1,2,3"


def test_write_boxes_rejects_bad_shape(tmp_path):
    with pytest.raises(AnnotationError):
        write_boxes(tmp_path / "x.txt", np.zeros((3, 3)))
    assert not (tmp_path / "x.txt").exists()
