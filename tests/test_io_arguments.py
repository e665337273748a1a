"""io entries: tables, paths and in-memory loops (a new user's report, items 5, 7, 14, 15)."""

from __future__ import annotations

import numpy as np
import pytest

import pennaview as pv
from pennaview.errors import ArgumentError, UnsupportedFormatError
from pennaview.io.frames import _fps_ignored
from pennaview.io.tables import table_format, write_table


@pytest.mark.parametrize("name", ["r.csv", "r.json", "r.xlsx"])
def test_rows_of_the_wrong_length_are_refused_and_nothing_is_written(tmp_path, name):
    with pytest.raises(ValueError, match="^`rows`: row 1 has 3 values for 2 columns$"):
        write_table(tmp_path / name, ["a", "b"], [[1, 2], [1, 2, 3]])
    with pytest.raises(ValueError, match="row 0 has 1 values for 2 columns"):
        write_table(tmp_path / name, ["a", "b"], iter([[1]]))
    assert not [p for p in tmp_path.iterdir() if p.is_file()]


def test_columns_and_rows_of_the_wrong_kind(tmp_path):
    with pytest.raises(TypeError, match="`columns` must be a sequence of column names, got the string 'ab'"):
        write_table(tmp_path / "c.csv", "ab", [[1, 2]])
    with pytest.raises(TypeError, match="`rows` must be an iterable of rows"):
        write_table(tmp_path / "c.csv", ["a"], 5)
    with pytest.raises(TypeError, match="row 0 must be a sequence of 1 values, got str"):
        write_table(tmp_path / "c.csv", ["a"], ["x"])
    assert write_table(tmp_path / "c.csv", ("a",), [(1,)]).read_text() == "a\n1\n"


def test_a_bad_ending_names_the_argument(tmp_path):
    with pytest.raises(UnsupportedFormatError, match="^`path` o.txt: the format is chosen by the name's ending"):
        write_table(tmp_path / "o.txt", ["a"], [[1]])
    with pytest.raises(UnsupportedFormatError, match="^`--out` o.txt"):
        table_format(tmp_path / "o.txt", option="--out")  # the command line names its option


def test_a_path_is_expected():
    with pytest.raises(TypeError, match="`path` must be an image file's path .* got NoneType"):
        pv.load_image(None)
    with pytest.raises(TypeError, match="got ndarray; an array in memory is measured as it is"):
        pv.load_image(np.zeros((8, 8)))
    with pytest.raises(TypeError, match="for a loop in memory use pennaview.array_frames"):
        pv.open_frames(np.zeros((3, 8, 8)))
    with pytest.raises(TypeError, match="`path` must be a file or folder path .* got int"):
        pv.open_frames(5)
    with pytest.raises(ArgumentError, match="`fps_hz` must be a positive number"):
        pv.open_frames("x.avi", fps_hz="30")


@pytest.mark.parametrize("mm", [-1, 0, float("nan"), "0.1", True])
def test_array_frames_refuses_a_bad_scale(mm):
    with pytest.raises(ArgumentError, match="^`mm_per_px` must be a positive number"):
        pv.array_frames(np.zeros((2, 8, 8)), fps_hz=10, mm_per_px=mm)
    assert pv.array_frames(np.zeros((2, 8, 8)), fps_hz=10, mm_per_px=0.1)[1].image.mm_per_px == 0.1


def test_an_overridden_fps_is_warned_in_the_librarys_words():
    (w,) = _fps_ignored("the video", 30.0, 100.0)
    assert w.startswith("`fps_hz` 100 Hz ignored") and "--fps" not in w
