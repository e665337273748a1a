"""How many shared screenshots get their scale from the depth ruler, and which scales.

Usage: ``python scripts/benchmark_ruler.py``. For each group of ``../shared/data`` it prints the
images read, the distinct mm/px found (with how many images each) and the reasons for the
others; the hand-counted scales they are checked against are in ``tests/test_ruler.py``.
"""

from __future__ import annotations

import collections
import time

from realdata import LABELLED_DIR, MASKS_DIR, SINGLE_DIR

from pennaview.detection.ruler import read_ruler
from pennaview.io import load_image

GROUPS = {
    "us-single (Telemed, GE LOGIQ E9)": sorted(SINGLE_DIR.glob("*.png")),
    "us-labelled/gm-telemed (Telemed)": sorted((LABELLED_DIR / "gm-telemed").glob("*.png")),
    "us-masks/660x556 (Telemed)": sorted((MASKS_DIR / "660x556").glob("*.png")),
    "us-labelled/gm-philips (Philips)": sorted((LABELLED_DIR / "gm-philips").glob("*.bmp")),
    "us-masks/800x652 (GE)": sorted((MASKS_DIR / "800x652").glob("*.png")),
    "us-labelled/vl-ge-logiq (crops)": sorted((LABELLED_DIR / "vl-ge-logiq").glob("*/*.png")),
    "us-masks/512x512 (crops)": sorted((MASKS_DIR / "512x512").glob("*.png")),
}


def main() -> None:
    for name, files in GROUPS.items():
        scales, reasons, seconds = collections.Counter(), collections.Counter(), 0.0
        for f in files:
            pixels = load_image(f).pixels
            t0 = time.perf_counter()
            r = read_ruler(pixels)
            seconds += time.perf_counter() - t0
            if r.mm_per_px is None:
                reasons[r.reason] += 1
            else:
                scales[(round(r.mm_per_px, 4), r.tick_mm)] += 1
        read = sum(scales.values())
        print(f"{name}: {read}/{len(files)} read, {1e3 * seconds / max(1, len(files)):.0f} ms per image")
        for (mm, tick), n in sorted(scales.items()):
            print(f"    {mm:.4f} mm/px (ticks every {tick:g} mm): {n}")
        for why, n in reasons.most_common():
            print(f"    none: {why}: {n}")


if __name__ == "__main__":
    main()
