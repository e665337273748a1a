"""analyse_cine / write_cine_csv argument checks (a new user's report, items 3, 4, 7)."""

from __future__ import annotations

import numpy as np
import pytest

import pennaview as pv
from pennaview.errors import ArgumentError, TimingError, UnsupportedFormatError
from pennaview.phantom import phantom_frames


@pytest.fixture(scope="module")
def stack():
    return np.stack([p.pixels for p in phantom_frames([18.0, 18.5, 19.0], shape=(240, 280), thickness_px=120)])


def test_a_loop_in_memory_needs_fps_hz(stack):
    # the docstring's promise: no timestamps and no fps_hz -> TimingError, naming fps_hz
    for src in (stack, list(stack)):
        with pytest.raises(TimingError, match="a loop in memory records no frame times; give `fps_hz`"):
            pv.analyse_cine(src, workers=1)


@pytest.mark.parametrize("fps", ["30", [30], True, -1, float("nan")])
def test_fps_hz_of_the_wrong_kind_is_named(stack, fps):
    with pytest.raises(ArgumentError, match=r"^`fps_hz` must be a positive number \(frames per second\)"):
        pv.analyse_cine(stack, fps_hz=fps, workers=1)


def test_parallel_lists_its_values(stack):
    with pytest.raises(ArgumentError, match="`parallel` must be one of 'processes', 'threads'; got 'gpu'"):
        pv.analyse_cine(stack, fps_hz=30, parallel="gpu")


def test_a_region_as_a_tuple_or_list_is_taken(stack):
    for roi in ((0, 0, 280, 240), [0, 0, 280, 240], "0,0,280,240"):
        with pv.analyse_cine(stack[:1], fps_hz=30, roi=roi, workers=1) as run:
            fr = list(run)
        assert run.roi == pv.Roi(0, 0, 280, 240) and fr[0].measurement is not None
    with pytest.raises(TypeError, match="`roi` must be a Roi, 'x,y,w,h' or four integers"):
        pv.analyse_cine(stack, fps_hz=30, roi=(0, 0, 280))


def test_a_loop_in_memory_has_the_frame_rate_it_was_given(stack):
    with pv.analyse_cine(stack, fps_hz=30, workers=1) as run:
        assert (run.frame_rate_hz, run.n_frames) == (30.0, 3)
        list(run)
    assert run.frame_rate_hz == 30.0


@pytest.mark.parametrize("call, name", [
    (lambda a: pv.analyse_cine(a, fps_hz=30, workers=1), "source_or_path"),
    (lambda a: pv.array_frames(a, fps_hz=30), "stack"),
    (lambda a: pv.measure_series(a, fps_hz=30, mm_per_px=0.1), "path"),
    (lambda a: pv.compare(a, fps_hz=30, mm_per_px=0.1), "source"),
])
def test_a_single_image_as_the_loop_names_the_argument(stack, call, name):
    with pytest.raises(ArgumentError, match=rf"^`{name}` must be a \(frames, rows, cols\) array, got one of shape "
                                            r"\(240, 280\) \(one image: measure it with pennaview.measure\)"):
        call(stack[0])


def test_no_source_is_a_clear_type_error():
    with pytest.raises(TypeError, match="`source_or_path` must be a path"):
        pv.analyse_cine(None)


@pytest.mark.parametrize("name", ["x.xlsx", "x.json", "x.txt", "x"])
def test_write_cine_csv_refuses_other_endings_before_any_work(tmp_path, stack, name):
    with pytest.raises(UnsupportedFormatError, match=f"^`out` {name}"):
        pv.write_cine_csv(stack, tmp_path / name, fps_hz=30, workers=1)
    assert not list(tmp_path.iterdir())


def test_write_cine_csv_words_its_run_warnings(tmp_path, stack):
    import cv2

    avi = tmp_path / "loop.avi"
    vw = cv2.VideoWriter(str(avi), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (280, 240), False)
    for f in stack:
        vw.write((f * 255).astype(np.uint8))
    vw.release()
    done = pv.write_cine_csv(avi, tmp_path / "x.csv", fps_hz=100, workers=1)
    assert any(w.startswith("`fps_hz` 100 Hz ignored: the video records its own timing (30 Hz)") for w in done.warnings)
    done = pv.write_cine_csv(avi, tmp_path / "x.csv", fps_hz=100, workers=1, wording=lambda w: w.replace("`fps_hz`", "F"))
    assert any(w.startswith("F 100 Hz ignored") for w in done.warnings)
    assert "F 100 Hz ignored" in (tmp_path / "x.csv").read_text()
