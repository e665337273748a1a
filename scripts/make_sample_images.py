"""Write the bundled synthetic sample images and their truth to ``sample_images/``.

Usage: ``python scripts/make_sample_images.py [OUT_DIR]``. Deterministic (fixed seeds), so
rerunning reproduces the committed files byte for byte.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import fields
from pathlib import Path

import cv2
import numpy as np

from pennaview.measurement.result import Rise
from pennaview.phantom import make_phantom

SAMPLES = [
    # name, fascicle angle (deg, analysis frame), rise, superficial, deep aponeurosis angles (deg)
    ("phantom_right_20deg", 20.0, Rise.RIGHT, 0.0, 0.0),
    ("phantom_left_15deg", 15.0, Rise.LEFT, -1.0, -4.0),
    ("phantom_right_35deg_tilted", 35.0, Rise.RIGHT, 2.0, -3.0),
]


def main(out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    truth = {}
    for seed, (name, fascicle, rise, sup, deep) in enumerate(SAMPLES):
        ph = make_phantom(
            fascicle_angle_deg=fascicle, rise=rise, superficial_angle_deg=sup,
            deep_angle_deg=deep, seed=seed,
        )
        grey = np.clip(ph.pixels * 255.0 + 0.5, 0, 255).astype(np.uint8)
        cv2.imwrite(str(out_dir / f"{name}.png"), grey)
        truth[f"{name}.png"] = _plain(ph.truth)
    (out_dir / "truth.json").write_text(json.dumps(truth, indent=2, sort_keys=True) + "\n")
    print(f"wrote {len(SAMPLES)} images and truth.json to {out_dir}")


def _plain(truth) -> dict:
    """Truth as JSON-ready values: radians become degrees (``*_rad`` -> ``*_deg``)."""
    out = {}
    for f in fields(truth):
        v = getattr(truth, f.name)
        if f.name.endswith("_rad") and v is not None:
            out[f.name[:-4] + "_deg"] = round(math.degrees(v), 6)
        elif isinstance(v, float):
            out[f.name] = round(v, 6)
        elif hasattr(v, "value"):
            out[f.name] = v.value
        elif hasattr(v, "as_list"):
            out[f.name] = v.as_list()
        else:
            out[f.name] = v
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", nargs="?", type=Path, default=Path(__file__).resolve().parents[1] / "sample_images",
                    help="folder to write (default: the repository's sample_images/)")
    main(ap.parse_args().out_dir)
