"""Automatic ultrasound-field detection against the labelled regions of ``../shared``.

Prints, per set, the intersection-over-union of :func:`find_ultrasound_field` with the region
in ``labels.csv`` (the whole image where it is empty), minimum and mean, and the time per call.

Usage: ``.venv/bin/python scripts/benchmark_field.py [--verbose]``
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from pennaview.detection.field import find_ultrasound_field
from pennaview.io import load_image
from pennaview.types import Roi

LABELLED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "us-labelled"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=LABELLED)
    ap.add_argument("--verbose", action="store_true", help="list every image below IoU 0.9")
    args = ap.parse_args()
    ious: dict[str, list[float]] = {}
    times_ms = []
    with open(args.data / "labels.csv", newline="") as f:
        for row in csv.DictReader(f):
            img = load_image(args.data / row["path"])
            t0 = time.perf_counter()
            found = find_ultrasound_field(img.pixels)
            times_ms.append((time.perf_counter() - t0) * 1e3)
            truth = Roi.parse(row["roi"]) if row["roi"] else Roi.full(img.shape)
            iou = found.iou(truth)
            ious.setdefault(row["set"], []).append(iou)
            if args.verbose and iou < 0.9:
                print(f"  {row['path']}: found {found.as_text()} labelled {truth.as_text()} IoU {iou:.3f}")
    print(f"{'set':<14}{'n':>4}{'min IoU':>9}{'mean IoU':>10}{'>=0.9':>7}")
    for name, v in ious.items():
        v = np.asarray(v)
        print(f"{name:<14}{len(v):>4}{v.min():>9.3f}{v.mean():>10.3f}{int((v >= 0.9).sum()):>4}/{len(v)}")
    print(f"time per call: median {np.median(times_ms):.1f} ms, max {np.max(times_ms):.1f} ms")


if __name__ == "__main__":
    main()
