"""How the accuracy on the real labelled images holds when the region or the image scale changes.

Usage::

    .venv/bin/python scripts/benchmark_robustness.py [--data DIR] [--masks DIR] [--moves 4] [--no-psf-compensation]

For every set of ``../shared/data/us-labelled``, with the one default parameter set, it prints
the fascicle-angle MAE and bias against the observers' mean and the number of wrong directions
under each condition:

- ``labelled``: the region from ``labels.csv`` (as ``benchmark_accuracy.py``);
- ``automatic``: the field found by ``find_ultrasound_field`` (what a user without ``--roi`` gets);
- ``moved``: the labelled region with each side moved by up to 12 px (``--moves`` draws per image);
- ``half width``: the central half of the labelled region's width;
- ``scale 0.5`` / ``scale 1.6``: the image resized by that factor (the region with it).

For ``../shared/data/us-masks`` (per group, labels from hand-drawn masks), regions a user might
draw around the same muscle, with the fascicle-angle MAE, wrong directions and the thickness MAE
(``aponeuroses`` rows; the region's columns, and so its centre, are kept):

- ``labelled``: the region from ``labels.csv``;
- ``skin, fat``: grown up to the top of the ultrasound field (skin, fat and fascia above);
- ``below +30%``: grown down by 30 % of its height within the field (the aponeurosis beneath and
  some of the next muscle);
- ``automatic``: the whole field. Its lower part often holds a deeper muscle larger than the
  labelled one, which then fills the region: the label no longer names the region's muscle.

``--no-psf-compensation`` measures with ``MeasureParams(fas_compensate_psf=False)`` instead.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from benchmark_accuracy import DEFAULT_DATA, DEFAULT_MASKS, SETS, load_labels, read_grey
from realdata import MASK_GROUPS, grown, load_masks, moved, scaled

from pennaview.detection.field import find_ultrasound_field
from pennaview.measurement import MeasureParams, measure
from pennaview.types import Roi

CONDITIONS = ("labelled", "automatic", "moved", "half width", "scale 0.5", "scale 1.6")


def run(data: Path, params: MeasureParams, moves: int) -> dict[tuple[str, str], list[tuple[float, bool]]]:
    """(set, condition) -> [(signed fascicle-angle error in degrees, wrong direction), ...]."""
    rng = np.random.default_rng(0)
    out: dict[tuple[str, str], list[tuple[float, bool]]] = {}
    for lab in load_labels(data, SETS):
        pixels = read_grey(data / lab["path"])
        roi = Roi.parse(lab["roi"]) if lab["roi"].strip() else Roi.full(pixels.shape)
        half = Roi(roi.x + roi.w // 4, roi.y, roi.w // 2, roi.h)
        cases = [("labelled", pixels, roi), ("automatic", pixels, find_ultrasound_field(pixels)),
                 ("half width", pixels, half)]
        cases += [("moved", pixels, moved(roi, pixels.shape, d)) for d in rng.integers(-12, 13, size=(moves, 4))]
        cases += [(f"scale {f}", *scaled(pixels, roi, f)) for f in (0.5, 1.6)]
        for name, px, region in cases:
            m = measure(px, roi=region, params=params)
            err = math.degrees(m.fascicle_angle_rad) - float(lab["alpha_mean"]) if m.fascicle_angle_rad else math.nan
            out.setdefault((lab["set"], name), []).append((err, m.fascicles_rise.value != lab["fascicles_rise"]))
    return out


MASK_CONDITIONS = ("labelled", "skin, fat", "below +30%", "automatic")


def run_masks(masks: Path, params: MeasureParams) -> dict[tuple[str, str], list[tuple[float, bool, float]]]:
    """(group, condition) -> [(signed angle error deg, wrong direction, signed thickness error px)]
    over us-masks, NaN where a quantity is unlabelled or unmeasured."""
    out: dict[tuple[str, str], list[tuple[float, bool, float]]] = {}
    for lab in load_masks(masks):
        pixels = read_grey(masks / lab["path"])
        roi, field = Roi.parse(lab["roi"]), find_ultrasound_field(pixels)
        regions = (roi, grown(roi, field, up=True), grown(roi, field, down_frac=0.3), field)
        for name, region in zip(MASK_CONDITIONS, regions):
            m = measure(pixels, roi=region, params=params, segments=False)
            a, t = lab["fascicle_angle_deg"].strip(), lab["thickness_px"].strip()
            err = math.degrees(m.fascicle_angle_rad) - float(a) if a and m.fascicle_angle_rad else math.nan
            wrong = bool(a) and m.fascicles_rise.value != lab["fascicles_rise"]
            thick = (m.thickness_px - float(t) if t and lab["roi_kind"] == "aponeuroses" and m.thickness_px
                     else math.nan)
            out.setdefault((lab["group"], name), []).append((err, wrong, thick))
    return out


def _mean_abs(v) -> float:
    v = np.asarray(v, dtype=float)
    return float(np.abs(v[np.isfinite(v)]).mean())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--masks", type=Path, default=DEFAULT_MASKS)
    ap.add_argument("--moves", type=int, default=4, help="moved regions per image")
    ap.add_argument("--no-psf-compensation", action="store_true")
    args = ap.parse_args(argv)
    if not (args.data / "labels.csv").is_file():
        print(f"no labels.csv in {args.data}", file=sys.stderr)
        return 2
    params = MeasureParams(fas_compensate_psf=not args.no_psf_compensation)
    res = run(args.data, params, args.moves)
    print(f"{'set':<13}{'condition':<12}{'n':>5}{'MAE deg':>9}{'bias':>7}{'unmeasured':>11}{'wrong dir':>10}")
    for s in SETS:
        for c in CONDITIONS:
            v = res.get((s, c))
            if not v:
                continue
            e = np.array([x[0] for x in v])
            ok = np.isfinite(e)
            print(f"{s:<13}{c:<12}{len(v):>5}{np.abs(e[ok]).mean():>9.2f}{e[ok].mean():>+7.2f}"
                  f"{int((~ok).sum()):>11}{sum(x[1] for x in v):>10}")
    print(f"fascicle angle against the observers' mean; psf compensation {'off' if args.no_psf_compensation else 'on'}")
    if not (args.masks / "labels.csv").is_file():
        return 0
    res = run_masks(args.masks, params)
    print(f"\n{'us-masks':<10}{'region':<12}{'n':>5}{'angle MAE':>10}{'wrong dir':>10}{'thick MAE px':>13}")
    for g in (*MASK_GROUPS, "all"):
        for c in MASK_CONDITIONS:
            v = [x for grp in MASK_GROUPS if g in (grp, "all") for x in res.get((grp, c), [])]
            print(f"{g:<10}{c:<12}{len(v):>5}{_mean_abs([x[0] for x in v]):>10.2f}{sum(x[1] for x in v):>10}"
                  f"{_mean_abs([x[2] for x in v]):>13.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
