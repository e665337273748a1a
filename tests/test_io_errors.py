"""Bad input gives one clear project error, never a library traceback."""

from __future__ import annotations

import gzip
import os
import re
import struct
from pathlib import Path

import cv2
import nibabel as nib
import numpy as np
import pytest
import tifffile
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pennaview.errors import ImageReadError, UnsupportedFormatError
from pennaview.io import load_image
from pennaview.io.convert import MAX_PIXELS
from writers import write_dicom


def _png_bytes(rows=40, cols=50) -> bytes:
    rng = np.random.default_rng(3)
    ok, buf = cv2.imencode(".png", rng.integers(0, 256, (rows, cols), dtype=np.uint8))
    return buf.tobytes()


def _jpeg_bytes() -> bytes:
    rng = np.random.default_rng(4)
    ok, buf = cv2.imencode(".jpg", rng.integers(0, 256, (64, 64, 3), dtype=np.uint8))
    return buf.tobytes()


def test_missing_file(tmp_path: Path):
    with pytest.raises(ImageReadError, match=r"^no such file: .*nope\.png$"):
        load_image(tmp_path / "nope.png")


def test_folder(tmp_path: Path):
    with pytest.raises(ImageReadError, match=r"is a folder, not an image file$"):
        load_image(tmp_path)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="named pipes are POSIX only")
def test_named_pipe_is_not_a_regular_file(tmp_path: Path):
    p = tmp_path / "pipe.png"
    os.mkfifo(p)  # stat() on a pipe does not block; opening it would
    with pytest.raises(ImageReadError, match=r"pipe\.png is not a regular file$"):
        load_image(p)


def test_empty_file(tmp_path: Path):
    p = tmp_path / "empty.png"
    p.write_bytes(b"")
    with pytest.raises(ImageReadError, match=r"empty\.png is empty \(0 bytes\)"):
        load_image(p)


@pytest.mark.parametrize("name,data", [("t.png", _png_bytes()), ("t.jpg", _jpeg_bytes())])
def test_truncated_raster(tmp_path: Path, name: str, data: bytes):
    p = tmp_path / name
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(ImageReadError, match=r"could not decode .*\(truncated or corrupt\?\)"):
        load_image(p)


def test_corrupt_jpeg_body_is_an_error_not_decoder_noise(tmp_path: Path, capfd):
    data = bytearray(_jpeg_bytes())
    data[2000:4000] = bytes(2000)  # zeros inside the entropy-coded scan; EOI still there
    p = tmp_path / "c.jpg"
    p.write_bytes(bytes(data))
    capfd.readouterr()
    with pytest.raises(ImageReadError, match=r"could not decode the JPEG data \(Corrupt JPEG data: .*\) \(truncated or corrupt\?\)"):
        load_image(p)
    out, err = capfd.readouterr()
    assert "Corrupt JPEG" not in err  # libjpeg's own line did not reach the terminal


def test_truncated_bmp(tmp_path: Path):
    ok, buf = cv2.imencode(".bmp", np.zeros((30, 30, 3), np.uint8))
    p = tmp_path / "t.bmp"
    p.write_bytes(buf.tobytes()[:1000])
    with pytest.raises(ImageReadError, match=r"could not decode the BMP data.*truncated or corrupt"):
        load_image(p)


def test_corrupt_png_body(tmp_path: Path):
    data = bytearray(_png_bytes())
    data[60:200] = b"\x00" * 140  # inside the IDAT stream; IEND still present
    p = tmp_path / "c.png"
    p.write_bytes(bytes(data))
    with pytest.raises(ImageReadError, match=r"PNG data: chunk 'IDAT' is damaged \(CRC mismatch\) \(truncated or corrupt\?\)"):
        load_image(p)


def test_truncated_tiff(tmp_path: Path):
    p = tmp_path / "t.tif"
    tifffile.imwrite(p, np.zeros((200, 200), np.uint16))
    data = p.read_bytes()
    p.write_bytes(data[:200])
    with pytest.raises(ImageReadError, match=r"TIFF.*truncated or corrupt"):
        load_image(p)


def test_truncated_dicom(tmp_path: Path):
    p = write_dicom(tmp_path / "t.dcm", np.zeros((64, 64), np.uint8))
    data = p.read_bytes()
    p.write_bytes(data[: len(data) - 2000])
    with pytest.raises(ImageReadError, match=r"could not decode the DICOM pixel data.*truncated or corrupt"):
        load_image(p)


def test_dicom_without_image(tmp_path: Path):
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian

    ds = Dataset()
    ds.file_meta = FileMetaDataset()
    ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds.file_meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.88.11"  # basic text SR
    ds.file_meta.MediaStorageSOPInstanceUID = "1.2.3.4"
    ds.PatientName = "Nobody"
    p = tmp_path / "report.dcm"
    ds.save_as(p, enforce_file_format=True)
    with pytest.raises(ImageReadError, match=r"holds no image"):
        load_image(p)


def test_truncated_nifti(tmp_path: Path):
    p = tmp_path / "v.nii"
    nib.save(nib.Nifti1Image(np.ones((20, 20, 20), np.float32), np.eye(4)), p)
    data = p.read_bytes()
    p.write_bytes(data[:1000])
    with pytest.raises(ImageReadError, match=r"NIfTI.*truncated or corrupt"):
        load_image(p)


@pytest.mark.parametrize("name", ["notes.png", "notes.dcm", "notes.tif"])
def test_text_named_as_image(tmp_path: Path, name: str):
    p = tmp_path / name
    p.write_text("pennation angle 17 deg\nthickness 20 mm\n")
    with pytest.raises(
        UnsupportedFormatError, match=r"holds text data, not an image format .*supported formats: PNG, JPEG, BMP, TIFF, DICOM"
    ):
        load_image(p)


def test_other_formats_are_named(tmp_path: Path):
    p = tmp_path / "anim.png"
    p.write_bytes(b"GIF89a" + bytes(100))
    with pytest.raises(UnsupportedFormatError, match=r"holds GIF data"):
        load_image(p)
    v = tmp_path / "clip.png"
    v.write_bytes(b"RIFF\x00\x00\x00\x00AVI LIST" + bytes(100))
    with pytest.raises(UnsupportedFormatError, match=r"is a video, not a still image; .*pennaview cine"):
        load_image(v)


@pytest.mark.parametrize(
    "head,name",
    [
        (b"%PDF-1.7\n", "PDF"),
        (b"PK\x03\x04", "ZIP archive"),
        (b"\x00\x00\x00\x0cjP  \r\n\x87\n", "JPEG 2000"),
        (b"\x00\x00\x00\x18ftypheic", "HEIF/AVIF image"),
        (b"RIFF\x00\x00\x00\x00WEBPVP8 ", "WebP"),
    ],
)
def test_recognised_unsupported_formats(tmp_path: Path, head: bytes, name: str):
    p = tmp_path / "x.png"
    p.write_bytes(head + bytes(64))
    with pytest.raises(UnsupportedFormatError, match=rf"holds {re.escape(name)} data, not an image format"):
        load_image(p)


def test_gzip_that_is_not_nifti(tmp_path: Path):
    p = tmp_path / "x.nii.gz"
    p.write_bytes(gzip.compress(b"just some text, not a volume" * 20))
    with pytest.raises(UnsupportedFormatError, match=r"holds gzip archive data"):
        load_image(p)


def test_gzip_magic_with_a_broken_stream(tmp_path: Path):
    p = tmp_path / "x.nii.gz"
    p.write_bytes(b"\x1f\x8b\x00" + bytes(64))  # compression method 0 does not exist
    with pytest.raises(UnsupportedFormatError, match=r"holds gzip archive data"):
        load_image(p)


def test_random_binary(tmp_path: Path):
    p = tmp_path / "noise.bin"
    p.write_bytes(np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    with pytest.raises(UnsupportedFormatError, match=r"unrecognised data .*supported formats"):
        load_image(p)


def test_png_decompression_bomb_refused_before_decoding(tmp_path: Path):
    data = bytearray(_png_bytes())
    side = int(np.sqrt(MAX_PIXELS)) + 10
    struct.pack_into(">II", data, 16, side, side)  # IHDR width, height (CRC now wrong too)
    p = tmp_path / "bomb.png"
    p.write_bytes(bytes(data))
    with pytest.raises(ImageReadError, match=r"above the limit of 100 megapixels.*decompression bomb"):
        load_image(p)


def test_bmp_and_jpeg_bombs(tmp_path: Path):
    ok, buf = cv2.imencode(".bmp", np.zeros((4, 4, 3), np.uint8))
    data = bytearray(buf.tobytes())
    struct.pack_into("<ii", data, 18, 20000, 20000)
    p = tmp_path / "bomb.bmp"
    p.write_bytes(bytes(data))
    with pytest.raises(ImageReadError, match=r"20000x20000 image.*above the limit"):
        load_image(p)
    jp = bytearray(_jpeg_bytes())
    i = jp.find(b"\xff\xc0")
    struct.pack_into(">HH", jp, i + 5, 60000, 60000)
    pj = tmp_path / "bomb.jpg"
    pj.write_bytes(bytes(jp))
    with pytest.raises(ImageReadError, match=r"60000x60000 image.*above the limit"):
        load_image(pj)


def test_dicom_bomb(tmp_path: Path):
    p = write_dicom(tmp_path / "b.dcm", np.zeros((4, 4), np.uint8), Rows=40000, Columns=40000)
    with pytest.raises(ImageReadError, match=r"40000x40000 image.*above the limit"):
        load_image(p)


def test_tiff_bomb(tmp_path: Path):
    p = tmp_path / "b.tif"
    tifffile.imwrite(p, np.zeros((4, 4), np.uint8))
    data = bytearray(p.read_bytes())
    # Rewrite ImageWidth (256) and ImageLength (257) in the first IFD.
    (ifd,) = struct.unpack_from("<I", data, 4)
    (n,) = struct.unpack_from("<H", data, ifd)
    for k in range(n):
        tag, typ = struct.unpack_from("<HH", data, ifd + 2 + 12 * k)
        if tag in (256, 257):
            fmt = "<H" if typ == 3 else "<I"
            struct.pack_into(fmt, data, ifd + 2 + 12 * k + 8, 60000)
    p.write_bytes(bytes(data))
    with pytest.raises(ImageReadError, match=r"above the limit|could not decode"):
        load_image(p)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    data=st.one_of(
        st.binary(min_size=0, max_size=600),
        # Real headers followed by garbage reach the decoders, not just the sniffer.
        st.tuples(
            st.sampled_from([
                b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff", b"BM", b"II*\x00", b"MM\x00*",
                bytes(128) + b"DICM", b"\x08\x00\x05\x00CS", b"\x1f\x8b", b"RIFF\x00\x00\x00\x00AVI ",
            ]),
            st.binary(max_size=600),
        ).map(lambda t: t[0] + t[1]),
        st.builds(lambda cut: _png_bytes()[:cut], st.integers(0, len(_png_bytes()))),
    ),
    suffix=st.sampled_from([".png", ".dcm", ".tif"]),
)
def test_random_bytes_only_ever_give_clean_errors(tmp_path: Path, data: bytes, suffix: str):
    p = tmp_path / f"fuzz{suffix}"
    p.write_bytes(data)
    try:
        img = load_image(p)
    except (ImageReadError, UnsupportedFormatError):
        return
    # Rarely a prefix is a complete image; then it must be a proper one.
    assert img.pixels.ndim == 2 and img.pixels.dtype == np.float32
    assert np.isfinite(img.pixels).all()


def test_atomic_write_gives_ordinary_permissions_and_leaves_nothing_on_failure(tmp_path: Path):
    import os
    import stat

    from pennaview.io.atomic import atomic_write

    out = tmp_path / "result.csv"
    with atomic_write(out) as f:
        f.write("a,b\n")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~mask
    with pytest.raises(RuntimeError):
        with atomic_write(out) as f:
            f.write("half")
            raise RuntimeError("boom")
    assert out.read_text() == "a,b\n"
    assert [p.name for p in tmp_path.iterdir()] == ["result.csv"]


def test_an_atomic_write_that_cannot_start_names_the_file_asked_for():
    """A folder where no file can be made (/proc): the error names the path the user gave, not
    the hidden temporary file beside it."""
    from pennaview.io.atomic import atomic_write

    with pytest.raises(OSError) as info:
        with atomic_write("/proc/o.png", "wb") as f:
            f.write(b"x")
    assert info.value.filename == "/proc/o.png" and ".part" not in str(info.value)


def test_unknown_binary_data_is_named_once(tmp_path: Path):
    """A file of no known kind is said to be unrecognised, as a still and as a loop, in words that
    read ("holds unrecognised binary data data" did not)."""
    from pennaview.io import open_frames

    p = tmp_path / "loop.npy"
    p.write_bytes(b"\x93NUMPY\x01\x00" + bytes(120))
    for call in (lambda: load_image(p), lambda: open_frames(p)):
        with pytest.raises(Exception) as info:
            call()
        assert "unrecognised" in str(info.value) and "data data" not in str(info.value)
