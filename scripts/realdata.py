"""The real data sets of ``../shared/data`` and the image/region transforms the benchmarks share.

Not a script: ``benchmark_accuracy.py``, ``benchmark_robustness.py`` and
``benchmark_invariance.py`` import it (run them as ``.venv/bin/python scripts/NAME.py``, which puts
this folder on the import path).

- ``us-labelled/``: three observers' labels per image (``load_labels``; its ``roi`` may be empty,
  meaning the whole image);
- ``us-masks/``: labels computed from hand-drawn masks, in three groups named by image size, the
  first component of ``path`` (``load_masks``; empty numbers are missing labels);
- ``us-single/``: unlabelled images (``single_images``).

The transforms return the changed image and the region carried along with it, clipped to the new
image, so that a measurement of the result can be compared with the original's.
"""

from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np

from pennaview.io.convert import to_grey
from pennaview.types import Roi

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "data"
LABELLED_DIR = SHARED / "us-labelled"
MASKS_DIR = SHARED / "us-masks"
SINGLE_DIR = SHARED / "us-single"
LABELLED_SETS = ("vl-ge-logiq", "gm-telemed", "gm-philips")
MASK_GROUPS = ("512x512", "660x556", "800x652")


def opt_float(v: str | None) -> float | None:
    """A ``labels.csv`` number, ``None`` where the cell is empty."""
    return float(v) if v is not None and v.strip() else None


def load_labels(data: Path, sets: tuple[str, ...] | None = None) -> list[dict]:
    """The rows of ``us-labelled/labels.csv`` whose ``set`` is one of ``sets`` (default: all)."""
    with open(data / "labels.csv", newline="") as fh:
        return [r for r in csv.DictReader(fh) if sets is None or r["set"] in sets]


def mask_group(path: str) -> str:
    """The group of a ``us-masks`` image: the first component of its ``path``."""
    return path.replace("\\", "/").split("/", 1)[0]


def load_masks(data: Path, groups: tuple[str, ...] = MASK_GROUPS) -> list[dict]:
    """The rows of ``us-masks/labels.csv`` in ``groups``, each with its ``group`` added."""
    with open(data / "labels.csv", newline="") as fh:
        rows = [dict(r, group=mask_group(r["path"])) for r in csv.DictReader(fh)]
    return [r for r in rows if r["group"] in groups]


def single_images(data: Path) -> list[Path]:
    """The images of ``us-single/`` (no labels), sorted by name."""
    return sorted(p for p in data.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg", ".tif", ".tiff"))


def read_grey(path: Path) -> np.ndarray:
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise OSError(f"cannot read {path}")
    return to_grey(raw, channel_order="bgr", source=str(path))


def labelled_roi(lab: dict, shape: tuple[int, ...]) -> Roi:
    """A label row's region; the whole image where ``roi`` is empty."""
    text = lab.get("roi") or ""
    return Roi.parse(text) if text.strip() else Roi.full(shape)


def scaled(pixels: np.ndarray, roi: Roi, f: float) -> tuple[np.ndarray, Roi]:
    """The image resized by ``f`` both ways (``INTER_AREA`` below 1, else ``INTER_LINEAR``), the
    region with it."""
    interp = cv2.INTER_AREA if f < 1 else cv2.INTER_LINEAR
    out = cv2.resize(pixels, None, fx=f, fy=f, interpolation=interp)
    rows, cols = out.shape
    x, y = int(roi.x * f), int(roi.y * f)
    return out, Roi(x, y, min(int(roi.w * f), cols - x), min(int(roi.h * f), rows - y))


def moved(roi: Roi, shape: tuple[int, int], d: np.ndarray) -> Roi:
    """The region with its left, top, right and bottom sides moved inwards by ``d[0..3]`` pixels
    (negative: outwards), clipped to an image of ``shape``."""
    rows, cols = shape
    x0, y0 = max(0, roi.x + int(d[0])), max(0, roi.y + int(d[1]))
    x1, y1 = min(cols, roi.x + roi.w - int(d[2])), min(rows, roi.y + roi.h - int(d[3]))
    return Roi(x0, y0, x1 - x0, y1 - y0)


def grown(roi: Roi, field: Roi, *, up: bool = False, down_frac: float = 0.0) -> Roi:
    """The region grown vertically inside ``field`` (the image's ultrasound field), its columns
    kept: ``up`` to the field's top (the skin and fat above the muscle), and down by ``down_frac``
    of its height (the aponeurosis beneath and some of the tissue below)."""
    top = min(field.y, roi.y) if up else roi.y
    bottom = max(roi.y + roi.h, min(field.y + field.h, roi.y + roi.h + int(down_frac * roi.h)))
    return Roi(roi.x, top, roi.w, bottom - top)


def mirrored(pixels: np.ndarray, roi: Roi) -> tuple[np.ndarray, Roi]:
    """The image flipped left-right, the region with it (``x' = W - x - w``): fascicles rising to
    the right now rise to the left, at the same angle."""
    cols = pixels.shape[1]
    return np.ascontiguousarray(pixels[:, ::-1]), Roi(cols - roi.x - roi.w, roi.y, roi.w, roi.h)


def stretched(pixels: np.ndarray, roi: Roi, s: float) -> tuple[np.ndarray, Roi]:
    """The image stretched vertically by ``s`` (``INTER_LINEAR``), the region's ``y`` and ``h``
    with it (rounded, clipped): a line at angle ``a`` turns to ``atan(s tan a)``."""
    rows, cols = pixels.shape
    new_rows = int(round(rows * s))
    out = cv2.resize(pixels, (cols, new_rows), interpolation=cv2.INTER_LINEAR)
    y = min(int(round(roi.y * s)), new_rows - 1)
    return out, Roi(roi.x, y, roi.w, min(int(round(roi.h * s)), new_rows - y))
