"""Every still reader on files the tests write themselves: PNG, JPEG, BMP, TIFF, DICOM, NIfTI."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import cv2
import nibabel as nib
import numpy as np
import pydicom
import pytest
import tifffile
from pydicom.dataset import Dataset

from pennaview.io import Format, load_image, sniff_file
import writers

RNG = np.random.default_rng(7)


def _gradient(rows=30, cols=40, dtype=np.uint8):
    peak = np.iinfo(dtype).max
    g = np.linspace(0, peak, rows * cols).reshape(rows, cols)
    return np.round(g).astype(dtype)


# ---- PNG / JPEG / BMP ---------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".png", ".bmp"])
def test_lossless_grey_8bit_round_trip(tmp_path: Path, suffix: str):
    arr = _gradient()
    p = tmp_path / f"g{suffix}"
    assert cv2.imwrite(str(p), arr)
    img = load_image(p)
    assert img.shape == (30, 40)
    assert img.pixels.dtype == np.float32
    np.testing.assert_allclose(img.pixels, arr / 255.0, atol=1e-6)
    assert img.mm_per_px is None and img.mm_per_px_xy is None
    assert img.meta["format"] == suffix[1:].upper()


@pytest.mark.parametrize("suffix", [".png", ".bmp"])
def test_colour_is_converted_with_bt601_luma(tmp_path: Path, suffix: str):
    bgr = RNG.integers(0, 256, (20, 24, 3), dtype=np.uint8)
    p = tmp_path / f"c{suffix}"
    assert cv2.imwrite(str(p), bgr)
    expected = (0.299 * bgr[..., 2] + 0.587 * bgr[..., 1] + 0.114 * bgr[..., 0]) / 255.0
    np.testing.assert_allclose(load_image(p).pixels, expected, atol=1e-5)


def test_png_16bit_grey_keeps_its_precision(tmp_path: Path):
    arr = (np.arange(600, dtype=np.uint16).reshape(20, 30) * 7)  # up to 4193: a 12-bit range
    p = tmp_path / "g16.png"
    assert cv2.imwrite(str(p), arr)
    img = load_image(p)
    np.testing.assert_allclose(img.pixels, arr / arr.max(), atol=1e-6)
    assert len(np.unique(img.pixels)) == 600  # no 8-bit quantisation


def test_png_with_alpha_ignores_alpha(tmp_path: Path):
    bgra = np.zeros((10, 10, 4), np.uint8)
    bgra[..., :3] = 200
    bgra[..., 3] = RNG.integers(0, 256, (10, 10))
    p = tmp_path / "a.png"
    assert cv2.imwrite(str(p), bgra)
    np.testing.assert_allclose(load_image(p).pixels, 200 / 255.0, atol=1e-5)


def test_jpeg_grey_and_colour(tmp_path: Path):
    arr = np.kron(np.array([[40, 200], [120, 80]], np.uint8), np.ones((16, 16), np.uint8))
    p = tmp_path / "g.jpg"
    assert cv2.imwrite(str(p), arr, [cv2.IMWRITE_JPEG_QUALITY, 95])
    img = load_image(p)
    assert img.shape == (32, 32)
    np.testing.assert_allclose(img.pixels[8, 8], 40 / 255, atol=0.03)
    np.testing.assert_allclose(img.pixels[8, 24], 200 / 255, atol=0.03)
    colour = cv2.cvtColor(arr, cv2.COLOR_GRAY2BGR)
    pc = tmp_path / "c.jpeg"
    assert cv2.imwrite(str(pc), colour, [cv2.IMWRITE_JPEG_QUALITY, 95])
    np.testing.assert_allclose(load_image(pc).pixels, img.pixels, atol=0.03)


def test_format_comes_from_bytes_not_name(tmp_path: Path):
    arr = _gradient()
    ok, buf = cv2.imencode(".png", arr)
    p = tmp_path / "really_png.jpg"
    p.write_bytes(buf.tobytes())
    assert sniff_file(p) is Format.PNG
    np.testing.assert_allclose(load_image(p).pixels, arr / 255.0, atol=1e-6)


# ---- TIFF ---------------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_tiff_grey(tmp_path: Path, dtype):
    arr = _gradient(dtype=dtype)
    p = tmp_path / "g.tif"
    tifffile.imwrite(p, arr)
    img = load_image(p)
    np.testing.assert_allclose(img.pixels, arr / float(arr.max()), atol=1e-6)
    assert img.mm_per_px is None


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_tiff_rgb_and_rgba(tmp_path: Path, dtype):
    peak = np.iinfo(dtype).max
    rgb = RNG.integers(0, peak, (12, 14, 3)).astype(dtype)
    p = tmp_path / "c.tif"
    tifffile.imwrite(p, rgb, photometric="rgb")
    luma = rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    got = load_image(p).pixels
    # 8-bit scales by the type's range, 16-bit by the data's own peak (which may use 12 bits)
    scale = 255.0 if dtype == np.uint8 else float(rgb.max())
    np.testing.assert_allclose(got, luma / scale, atol=1e-4)
    rgba = np.concatenate([rgb, np.full((12, 14, 1), peak, dtype)], axis=2)
    pa = tmp_path / "ca.tif"
    tifffile.imwrite(pa, rgba, photometric="rgb", extrasamples=["unassalpha"])
    np.testing.assert_allclose(load_image(pa).pixels, got, atol=1e-4) if dtype == np.uint8 else None


def test_tiff_signed_is_shifted_to_start_at_black(tmp_path: Path):
    arr = np.arange(-300, 300, dtype=np.int16).reshape(20, 30)
    p = tmp_path / "s.tif"
    tifffile.imwrite(p, arr)
    got = load_image(p).pixels
    np.testing.assert_allclose(got, (arr - arr.min()) / (arr.max() - arr.min()), atol=1e-6)


def test_tiff_palette_and_miniswhite(tmp_path: Path):
    idx = np.array([[0, 1], [2, 3]], np.uint8)
    cmap = np.zeros((3, 256), np.uint16)
    cmap[:, 1] = 65535  # white
    cmap[0, 2] = 65535  # red
    cmap[:, 3] = 32768  # mid grey
    p = tmp_path / "pal.tif"
    tifffile.imwrite(p, idx, photometric="palette", colormap=cmap)
    got = load_image(p).pixels
    np.testing.assert_allclose(got, [[0.0, 1.0], [0.299, 0.5]], atol=2e-3)
    arr = _gradient()
    pw = tmp_path / "white.tif"
    tifffile.imwrite(pw, arr, photometric="miniswhite")
    np.testing.assert_allclose(load_image(pw).pixels, 1.0 - arr / 255.0, atol=1e-6)


def test_tiff_pages_as_frames(tmp_path: Path):
    stack = np.stack([np.full((8, 9), 10 * (k + 1), np.uint8) for k in range(3)])
    p = tmp_path / "s.tif"
    tifffile.imwrite(p, stack, photometric="minisblack")
    img = load_image(p, frame=2)
    np.testing.assert_allclose(img.pixels, 30 / 255.0, atol=1e-6)
    assert img.meta["n_frames"] == 3
    with pytest.raises(ValueError, match=r"`frame` 3 is out of range: .* has 3 frames \(valid: 0\.\.2\)"):
        load_image(p, frame=3)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_tiff_lzw_the_default_of_opencv_reads_without_imagecodecs(tmp_path: Path, dtype):
    """tifffile decodes LZW only with the optional imagecodecs package; such pages (OpenCV's
    own default compression) are read through OpenCV, stills and stack pages alike, the same
    values as uncompressed."""
    arr = _gradient(dtype=dtype)
    p = tmp_path / "lzw.tif"
    cv2.imwrite(str(p), arr)
    with tifffile.TiffFile(p) as tif:
        assert tif.pages[0].compression == tifffile.COMPRESSION.LZW
    plain = tmp_path / "plain.tif"
    tifffile.imwrite(plain, arr)
    np.testing.assert_array_equal(load_image(p).pixels, load_image(plain).pixels)
    stack = [np.full((8, 9), 10 * (k + 1), dtype) for k in range(3)]
    ps = tmp_path / "lzw_stack.tif"
    cv2.imwritemulti(str(ps), stack)
    plain_stack = tmp_path / "plain_stack.tif"
    tifffile.imwrite(plain_stack, np.stack(stack), photometric="minisblack")
    np.testing.assert_array_equal(load_image(ps, frame=2).pixels, load_image(plain_stack, frame=2).pixels)


def test_tiff_lzw_through_opencv_keeps_miniswhite(tmp_path: Path):
    """The OpenCV route still inverts a MINISWHITE page (PIL writes one with LZW)."""
    image = pytest.importorskip("PIL.Image")
    arr = _gradient()
    p = tmp_path / "white_lzw.tif"
    image.fromarray(arr).save(p, compression="tiff_lzw", tiffinfo={262: 0})
    with tifffile.TiffFile(p) as tif:
        assert tif.pages[0].photometric == tifffile.PHOTOMETRIC.MINISWHITE
        assert tif.pages[0].compression == tifffile.COMPRESSION.LZW
    np.testing.assert_allclose(load_image(p).pixels, 1.0 - arr / 255.0, atol=1e-6)


# ---- DICOM --------------------------------------------------------------------------------


# Fully identified files (SOP class and instance, Modality in the data set), US multi-frame
# SOP class even for one frame: every reader test below was written against such files.
write_dicom = partial(writers.write_dicom, sop_class_uid=writers.US_MULTIFRAME, identify=True)


def test_dicom_monochrome2_with_pixel_spacing(tmp_path: Path):
    arr = _gradient(16, 20)
    p = write_dicom(tmp_path / "a.dcm", arr, PixelSpacing=[0.2, 0.1])
    img = load_image(p)
    np.testing.assert_allclose(img.pixels, arr / 255.0, atol=1e-6)
    assert img.mm_per_px_xy == pytest.approx((0.1, 0.2))  # PixelSpacing is (row, column)
    assert img.mm_per_px == pytest.approx(0.15)
    assert img.meta["format"] == "DICOM"


def test_dicom_monochrome1_is_inverted(tmp_path: Path):
    arr = _gradient(16, 20)
    p = write_dicom(tmp_path / "m1.dcm", arr, photometric="MONOCHROME1")
    np.testing.assert_allclose(load_image(p).pixels, 1.0 - arr / 255.0, atol=1e-6)


def test_dicom_16bit_12_stored(tmp_path: Path):
    arr = (np.arange(320, dtype=np.uint16).reshape(16, 20) * 12)  # up to 3828 < 4096
    p = write_dicom(tmp_path / "m16.dcm", arr)
    np.testing.assert_allclose(load_image(p).pixels, arr / arr.max(), atol=1e-6)


def test_dicom_rgb(tmp_path: Path):
    rgb = RNG.integers(0, 256, (10, 12, 3), dtype=np.uint8)
    p = write_dicom(tmp_path / "rgb.dcm", rgb, photometric="RGB")
    luma = rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114]) / 255.0
    np.testing.assert_allclose(load_image(p).pixels, luma, atol=1e-5)


def test_dicom_ybr_full_is_converted_to_rgb_first(tmp_path: Path):
    rgb = RNG.integers(30, 220, (10, 12, 3), dtype=np.uint8)
    ybr = pydicom.pixels.convert_color_space(rgb, "RGB", "YBR_FULL")
    p = write_dicom(tmp_path / "ybr.dcm", ybr, photometric="YBR_FULL")
    luma = rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114]) / 255.0
    # The Y channel is the luma itself: a reader that skipped the conversion would read the
    # three YBR channels as RGB and land far away.
    np.testing.assert_allclose(load_image(p).pixels, luma, atol=2.5 / 255)


def test_dicom_without_preamble(tmp_path: Path):
    arr = _gradient(16, 20)
    p = write_dicom(tmp_path / "bare.img", arr, preamble=False, PixelSpacing=[0.3, 0.3])
    assert p.read_bytes()[128:132] != b"DICM"
    assert sniff_file(p) is Format.DICOM
    img = load_image(p)
    np.testing.assert_allclose(img.pixels, arr / 255.0, atol=1e-6)
    assert img.mm_per_px == pytest.approx(0.3)


def test_dicom_multiframe_frame_selection(tmp_path: Path):
    frames = np.stack([np.full((8, 10), 20 * (k + 1), np.uint8) for k in range(4)])
    p = write_dicom(tmp_path / "mf.dcm", frames, FrameTime=25.0)
    for k in range(4):
        img = load_image(p, frame=k)
        np.testing.assert_allclose(img.pixels, 20 * (k + 1) / 255.0, atol=1e-6)
        assert img.source.endswith(f"[{k}]")
    assert load_image(p).meta["n_frames"] == 4
    with pytest.raises(ValueError, match=r"`frame` 4 is out of range: .* has 4 frames \(valid: 0\.\.3\)"):
        load_image(p, frame=4)


def test_frame_on_single_frame_file(tmp_path: Path):
    p = write_dicom(tmp_path / "one.dcm", _gradient(8, 8))
    assert load_image(p, frame=0).shape == (8, 8)
    with pytest.raises(ValueError, match=r"`frame` 1 is out of range: .*single-frame DICOM \(valid frame: 0\)"):
        load_image(p, frame=1)
    png = tmp_path / "one.png"
    cv2.imwrite(str(png), _gradient(8, 8))
    with pytest.raises(ValueError, match=r"`frame` 2 is out of range: .*single-frame PNG"):
        load_image(png, frame=2)
    with pytest.raises(ValueError, match=r"`frame` must be 0 or more, got -1"):
        load_image(png, frame=-1)


def _us_region(dx_cm, dy_cm, units=3):
    region = Dataset()
    region.RegionLocationMinX0, region.RegionLocationMinY0 = 2, 3
    region.RegionLocationMaxX1, region.RegionLocationMaxY1 = 17, 12
    region.PhysicalUnitsXDirection = units
    region.PhysicalUnitsYDirection = units
    region.PhysicalDeltaX = dx_cm
    region.PhysicalDeltaY = dy_cm
    return region


def test_dicom_ultrasound_region_scale_in_cm(tmp_path: Path):
    p = write_dicom(
        tmp_path / "us.dcm",
        _gradient(16, 20),
        SequenceOfUltrasoundRegions=[_us_region(0.008, 0.012)],
    )
    img = load_image(p)
    assert img.mm_per_px_xy == pytest.approx((0.08, 0.12))
    assert img.mm_per_px == pytest.approx(0.10)
    assert img.meta["us_region"] == (2, 3, 16, 10)


def test_dicom_region_in_other_units_gives_no_scale(tmp_path: Path):
    p = write_dicom(
        tmp_path / "us_s.dcm",
        _gradient(16, 20),
        SequenceOfUltrasoundRegions=[_us_region(0.01, 0.01, units=4)],  # 4 = seconds
    )
    assert load_image(p).mm_per_px is None


def test_pixel_spacing_wins_over_region(tmp_path: Path):
    p = write_dicom(
        tmp_path / "both.dcm",
        _gradient(16, 20),
        PixelSpacing=[0.5, 0.5],
        SequenceOfUltrasoundRegions=[_us_region(0.01, 0.01)],
    )
    assert load_image(p).mm_per_px == pytest.approx(0.5)


def test_dicom_signed_mr(tmp_path: Path):
    arr = (np.arange(-100, 220, dtype=np.int16)).reshape(16, 20)
    p = write_dicom(tmp_path / "mr.dcm", arr, Modality="MR")
    got = load_image(p).pixels
    np.testing.assert_allclose(got, (arr - arr.min()) / (arr.max() - arr.min()), atol=1e-6)


# ---- NIfTI --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["vol.nii", "vol.nii.gz", "misnamed.dat"])
def test_nifti_slices_and_scale(tmp_path: Path, name: str):
    vol = np.zeros((6, 5, 4), np.int16)
    for k in range(4):
        vol[:, :, k] = 10 * k + np.arange(6)[:, None] + 100 * np.arange(5)[None, :]
    img = nib.Nifti1Image(vol, np.diag([0.5, 0.7, 2.0, 1.0]))
    img.header.set_xyzt_units("mm")
    p = tmp_path / name
    if name.endswith(".dat"):
        nib.save(img, tmp_path / "tmp.nii.gz")
        (tmp_path / "tmp.nii.gz").rename(p)
    else:
        nib.save(img, p)
    middle = load_image(p)
    assert middle.meta["slice_index"] == 2
    sl = vol[:, :, 2].astype(float).T[::-1]
    np.testing.assert_allclose(middle.pixels, (sl - sl.min()) / (sl.max() - sl.min()), atol=1e-6)
    assert middle.shape == (5, 6)
    assert middle.mm_per_px_xy == pytest.approx((0.5, 0.7))
    other = load_image(p, slice_index=0, slice_axis=0)
    assert other.shape == (4, 5)
    assert other.mm_per_px_xy == pytest.approx((0.7, 2.0))
    with pytest.raises(ValueError, match=r"`slice_index` 9 is out of range: axis 2 .* slices 0\.\.3"):
        load_image(p, slice_index=9)
    with pytest.raises(ValueError, match=r"`slice_axis` must be 0, 1 or 2"):
        load_image(p, slice_axis=3)


def test_slice_index_on_a_non_volume(tmp_path: Path):
    p = tmp_path / "a.png"
    cv2.imwrite(str(p), _gradient())
    with pytest.raises(ValueError, match=r"`slice_index` applies to NIfTI volumes only"):
        load_image(p, slice_index=1)
    with pytest.raises(ValueError, match=r"`slice_axis` applies to NIfTI volumes only"):
        load_image(p, slice_axis=1)  # it was accepted, and did nothing
