"""Frame streaming on inputs the tests build: AVI, multi-frame DICOM, TIFF stack, folders."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import tifffile

from pennaview.errors import ImageReadError, TimingError, UnsupportedFormatError
from pennaview.io import Frame, FrameSourceKind, TimingSource, natural_key, open_frames
from writers import write_avi, write_dicom as write_dicom_frames

LEVELS = [20, 60, 100, 140, 180, 220]


def _frames(rows=48, cols=64):
    return [np.full((rows, cols), v, np.uint8) for v in LEVELS]


def _levels(src) -> list[float]:
    return [round(float(f.image.pixels.mean()) * 255) for f in src]


def test_avi_frames_times_and_order(tmp_path: Path):
    p = write_avi(tmp_path / "loop.avi", _frames(), fps=25.0)
    with open_frames(p) as src:
        assert src.kind is FrameSourceKind.VIDEO
        assert src.n_frames == 6
        assert src.frame_rate_hz == pytest.approx(25.0)
        assert src.timing is TimingSource.SOURCE
        assert src.mm_per_px is None
        frames = list(src)
    assert [f.index for f in frames] == list(range(6))
    assert [f.time_s for f in frames] == pytest.approx([k * 0.04 for k in range(6)])
    assert all(isinstance(f, Frame) and f.error is None for f in frames)
    assert frames[0].image.shape == (48, 64)
    assert [round(float(f.image.pixels.mean()) * 255) for f in frames] == pytest.approx(
        LEVELS, abs=3
    )


def test_mp4_frames_and_times(tmp_path: Path):
    p = tmp_path / "loop.mp4"
    h, w = 48, 64
    writer = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (w, h))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MP4")
    for f in _frames(h, w):
        writer.write(cv2.cvtColor(f, cv2.COLOR_GRAY2BGR))
    writer.release()
    with open_frames(p, fps_hz=99) as src:  # the container's own rate wins over fps_hz
        assert src.kind is FrameSourceKind.VIDEO and src.n_frames == 6
        frames = list(src)
    assert [f.time_s for f in frames] == pytest.approx([k / 30 for k in range(6)], abs=1e-6)
    assert _levels(frames) == pytest.approx(LEVELS, abs=4)


def test_truncated_video_ends_with_a_warning_frame(tmp_path: Path):
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (48, 64), dtype=np.uint8) for _ in range(30)]
    p = write_avi(tmp_path / "full.avi", frames)
    data = p.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with open_frames(cut) as src:
        got = list(src)
    assert src.n_frames == 30
    good = [f for f in got if f.image is not None]
    assert 5 < len(good) < 30
    last = got[-1]
    assert last.image is None
    assert last.index == len(good)
    assert f"ended after {len(good)} of the 30 frames its header announces (truncated file?)" in last.error


def test_dicom_frame_time(tmp_path: Path):
    p = write_dicom_frames(tmp_path / "ft.dcm", _frames(), FrameTime=12.5, PixelSpacing=[0.1, 0.1])
    with open_frames(p) as src:
        assert src.kind is FrameSourceKind.DICOM
        assert src.n_frames == 6
        assert src.frame_rate_hz == pytest.approx(80.0)
        assert src.mm_per_px == pytest.approx(0.1)
        frames = list(src)
    assert [f.time_s for f in frames] == pytest.approx([k * 0.0125 for k in range(6)])
    assert _levels(frames) == LEVELS
    assert frames[2].image.mm_per_px == pytest.approx(0.1)


def test_dicom_frame_time_vector_is_cumulative(tmp_path: Path):
    increments = [0, 10, 20, 10, 40, 10]  # uneven, as a scanner dropping frames records
    p = write_dicom_frames(tmp_path / "ftv.dcm", _frames(), FrameTimeVector=increments)
    with open_frames(p) as src:
        times = [f.time_s for f in src]
    assert times == pytest.approx(list(np.cumsum(increments) / 1000.0))


def test_dicom_cine_rate_and_user_fps(tmp_path: Path):
    p = write_dicom_frames(tmp_path / "cr.dcm", _frames(), CineRate=50)
    with open_frames(p, fps_hz=10) as src:  # the file's own timing wins
        assert [f.time_s for f in src] == pytest.approx([k * 0.02 for k in range(6)])
    bare = write_dicom_frames(tmp_path / "bare.dcm", _frames())
    with pytest.raises(TimingError, match=r"records no frame times; give `fps_hz`"):
        open_frames(bare)
    with open_frames(bare, fps_hz=20) as src:
        assert src.timing is TimingSource.FPS
        assert [f.time_s for f in src] == pytest.approx([k * 0.05 for k in range(6)])


def test_truncated_dicom_streams_what_is_there(tmp_path: Path):
    rng = np.random.default_rng(1)
    frames = [rng.integers(0, 256, (64, 64), dtype=np.uint8) for _ in range(10)]
    p = write_dicom_frames(tmp_path / "full.dcm", frames, FrameTime=10.0)
    data = p.read_bytes()
    cut = tmp_path / "cut.dcm"
    cut.write_bytes(data[: len(data) - 64 * 64 * 4 - 100])  # frames 5.. are gone
    with open_frames(cut) as src:
        got = list(src)
    assert [f.index for f in got] == list(range(6))
    for f, truth in zip(got[:5], frames):
        np.testing.assert_allclose(f.image.pixels, truth / 255.0, atol=1e-6)
    assert got[5].image is None
    assert "could not decode DICOM frame 5" in got[5].error and "truncated or corrupt" in got[5].error


def test_tiff_stack_streams_pages(tmp_path: Path):
    p = tmp_path / "stack.tif"
    with tifffile.TiffWriter(p) as tw:
        for f in _frames():
            tw.write(f, photometric="minisblack")
    with pytest.raises(TimingError, match=r"TIFF stack records no frame times; give `fps_hz`"):
        open_frames(p)
    with open_frames(p, fps_hz=30) as src:
        assert src.kind is FrameSourceKind.TIFF_STACK
        assert src.n_frames == 6
        frames = list(src)
    assert _levels(frames) == LEVELS
    assert [f.time_s for f in frames] == pytest.approx([k / 30 for k in range(6)])


def test_imagej_stack_interval(tmp_path: Path):
    p = tmp_path / "ij.tif"
    tifffile.imwrite(p, np.stack(_frames()), imagej=True, metadata={"axes": "TYX", "finterval": 0.01})
    with open_frames(p) as src:
        assert src.timing is TimingSource.SOURCE
        assert [f.time_s for f in src] == pytest.approx([k * 0.01 for k in range(6)])


def test_folder_natural_order_broken_frame_and_other_files(tmp_path: Path):
    for k, v in zip([1, 2, 10, 11], [20, 60, 100, 140]):
        cv2.imwrite(str(tmp_path / f"frame_{k}.png"), np.full((16, 16), v, np.uint8))
    (tmp_path / "frame_3.png").write_bytes(b"\x89PNG\r\n\x1a\n broken")
    (tmp_path / "notes.txt").write_text("not a frame")
    (tmp_path / ".hidden.png").write_bytes(b"junk")
    with pytest.raises(TimingError, match=r"folder of frames records no frame times; give `fps_hz`"):
        open_frames(tmp_path)
    with open_frames(tmp_path, fps_hz=100) as src:
        assert src.kind is FrameSourceKind.FOLDER
        assert src.n_frames == 5
        frames = list(src)
    names = [Path(f.image.source).name if f.image else None for f in frames]
    assert names == ["frame_1.png", "frame_2.png", None, "frame_10.png", "frame_11.png"]
    assert frames[2].error is not None and "frame_3.png" in frames[2].error
    assert "truncated or corrupt" in frames[2].error
    assert [f.time_s for f in frames] == pytest.approx([0, 0.01, 0.02, 0.03, 0.04])
    assert [round(float(f.image.pixels.mean()) * 255) for f in frames if f.image] == [20, 60, 100, 140]


def test_iterating_twice_restarts(tmp_path: Path):
    p = write_dicom_frames(tmp_path / "r.dcm", _frames(), FrameTime=10.0)
    with open_frames(p) as src:
        assert _levels(src) == _levels(src) == LEVELS
    with pytest.raises(ValueError, match=r"is closed"):
        list(src)


@pytest.mark.parametrize("bad", [0, -5, float("nan"), float("inf"), "fast"])
def test_fps_must_be_positive(tmp_path: Path, bad):
    p = write_avi(tmp_path / "a.avi", _frames())
    with pytest.raises(ValueError, match=r"`fps_hz` must be a positive number"):
        open_frames(p, fps_hz=bad)


def test_bad_cine_inputs(tmp_path: Path):
    with pytest.raises(ImageReadError, match=r"^no such file: "):
        open_frames(tmp_path / "missing.avi")
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "readme.txt").write_text("x")
    with pytest.raises(ImageReadError, match=r"holds no frame images"):
        open_frames(empty, fps_hz=10)
    still = tmp_path / "one.png"
    cv2.imwrite(str(still), np.zeros((8, 8), np.uint8))
    with pytest.raises(UnsupportedFormatError, match=r"single PNG image, not a cine loop"):
        open_frames(still)
    txt = tmp_path / "clip.avi"
    txt.write_text("hello")
    with pytest.raises(UnsupportedFormatError, match=r"holds text data, not a cine loop"):
        open_frames(txt)
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"\x00\x00\x00\x18ftypmp42" + bytes(200))
    with pytest.raises(ImageReadError, match=r"could not decode the video"):
        open_frames(junk)


def test_natural_key():
    names = ["frame_10.png", "frame_2.png", "Frame_1.png", "frame_2b.png"]
    assert sorted(names, key=natural_key) == ["Frame_1.png", "frame_2.png", "frame_2b.png", "frame_10.png"]


def test_streaming_keeps_one_frame(tmp_path: Path):
    """Frames are produced lazily: the source holds no list of decoded frames."""
    p = write_dicom_frames(tmp_path / "lazy.dcm", _frames(), FrameTime=10.0)
    with open_frames(p) as src:
        it = iter(src)
        first = next(it)
        assert first.index == 0
        assert not any(isinstance(v, list) and v and isinstance(v[0], np.ndarray) for v in vars(src).values())
