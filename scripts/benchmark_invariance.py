"""Label-free invariance checks of ``pennaview.measurement.measure`` on every real image of ``../shared/data``.

Usage::

    .venv/bin/python scripts/benchmark_invariance.py [--shared DIR] [--sample N] [--workers 2]
        [--csv PER_IMAGE.csv]

Every image is measured once as it is (the base: us-labelled and us-masks in their labelled
region, us-single in the field ``find_ultrasound_field`` finds), then again after a change whose
effect on the answer is known, the region carried along with the image:

- ``mirror``: flipped left-right (region ``x' = W - x - w``): the same fascicle angle, within
  0.3 deg, and the opposite direction;
- ``stretch 1.5`` / ``stretch 2.0``: stretched vertically by s (``INTER_LINEAR``; region ``y``, ``h``
  times s): the angle ``atan(s tan(base))``, the same direction;
- ``rescale 0.5`` / ``rescale 1.6``: resized both ways (``INTER_AREA`` / ``INTER_LINEAR``): the
  base's angle and direction;
- ``moved``: each side of the region moved by an integer in [-12, 12] px (4 draws per image from
  ``numpy.random.default_rng(0)``, drawn for the full image list, so an image keeps its moves
  under ``--sample``), clipped to the image: the base's angle and direction.

It prints one table: a row per check and figure (share passing, MAE, bias, direction changes,
how many pairs were compared and how many results went unmeasured), a column per data set
(us-labelled, us-masks, us-single) and for all, with the target beside; ``!`` marks a figure that
misses its target. Angles are compared only where both results have one; the mirror check counts
an unmeasured mirror image as failing. ``--sample N`` uses every k-th image of each data set
(one k for all) so that about N are used; ``--csv`` writes a row per image and variant.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from multiprocessing import Pool
from pathlib import Path

import cv2
import numpy as np
from realdata import (
    LABELLED_DIR,
    MASKS_DIR,
    SHARED,
    SINGLE_DIR,
    labelled_roi,
    load_labels,
    load_masks,
    mirrored,
    moved,
    read_grey,
    scaled,
    single_images,
    stretched,
)

from pennaview.detection.field import find_ultrasound_field
from pennaview.measurement import measure
from pennaview.types import Roi

DATASETS = ("us-labelled", "us-masks", "us-single")
STRETCHES = (1.5, 2.0)
RESCALES = (0.5, 1.6)
MOVES = 4
MOVE_PX = 12
MIRROR_TOL_DEG = 0.3
# targets: mirror share, stretch MAE, rescale/move MAE
MIRROR_TARGET = 0.99
STRETCH_MAE_DEG = 1.5
SAME_MAE_DEG = 0.5


def collect(shared: Path) -> list[dict]:
    """Every image of the three data sets, in order, each with its region (``None``: find the
    field) and its region moves."""
    items = []
    labelled, masks, single = shared / LABELLED_DIR.name, shared / MASKS_DIR.name, shared / SINGLE_DIR.name
    for name, folder, load, set_key in (("us-labelled", labelled, load_labels, "set"),
                                        ("us-masks", masks, load_masks, "group")):
        if not (folder / "labels.csv").is_file():
            print(f"no labels.csv in {folder}; {name} left out", file=sys.stderr)
            continue
        for lab in load(folder):
            items.append(dict(dataset=name, set=lab[set_key], path=str(folder / lab["path"]),
                              rel=lab["path"], roi=lab["roi"]))
    if single.is_dir():
        for p in single_images(single):
            items.append(dict(dataset="us-single", set="us-single", path=str(p), rel=p.name, roi=None))
    else:
        print(f"no folder {single}; us-single left out", file=sys.stderr)
    rng = np.random.default_rng(0)
    draws = rng.integers(-MOVE_PX, MOVE_PX + 1, size=(len(items), MOVES, 4))
    for it, d in zip(items, draws):
        it["moves"] = d.tolist()
    return items


def sample(items: list[dict], n: int | None) -> list[dict]:
    """Every k-th image of each data set, one k for all, so that about ``n`` are used."""
    if not n or n >= len(items):
        return items
    k = max(1, round(len(items) / n))
    out = []
    for ds in DATASETS:
        out += [it for it in items if it["dataset"] == ds][::k]
    return out


def _one(pixels: np.ndarray, roi: Roi) -> dict:
    try:
        m = measure(pixels, roi=roi, segments=False)
    except Exception as exc:  # counted as unmeasured and reported, never fatal
        return dict(roi=roi.as_text(), angle=None, rise=None, thickness=None, quality=None, warnings=[],
                    error=f"{type(exc).__name__}: {exc}")
    return dict(roi=roi.as_text(),
                angle=None if m.fascicle_angle_rad is None else math.degrees(m.fascicle_angle_rad),
                rise=m.fascicles_rise.value, thickness=m.thickness_px, quality=m.quality,
                warnings=list(m.warnings), error="")


def check_image(item: dict) -> dict:
    """Measure one image's base and every variant; ``{variant: result}``."""
    t0 = time.perf_counter()
    pixels = read_grey(Path(item["path"]))
    roi = find_ultrasound_field(pixels) if item["roi"] is None else labelled_roi(item, pixels.shape)
    res = {"base": _one(pixels, roi), "mirror": _one(*mirrored(pixels, roi))}
    for s in STRETCHES:
        res[f"stretch {s}"] = _one(*stretched(pixels, roi, s))
    for f in RESCALES:
        res[f"rescale {f}"] = _one(*scaled(pixels, roi, f))
    for i, d in enumerate(item["moves"]):
        res[f"moved {i}"] = _one(pixels, moved(roi, pixels.shape, np.asarray(d)))
    return dict(item=item, results=res, seconds=time.perf_counter() - t0)


def _init_worker() -> None:
    cv2.setNumThreads(1)  # one core per worker process


def run(items: list[dict], workers: int) -> list[dict]:
    if workers <= 1:
        _init_worker()
        return [check_image(it) for it in items]
    with Pool(workers, initializer=_init_worker) as pool:
        return list(pool.imap(check_image, items, chunksize=2))


def expected(variant: str, base: float) -> float:
    """The angle a variant should give, from the base's."""
    if variant.startswith("stretch"):
        s = float(variant.split()[1])
        return math.degrees(math.atan(s * math.tan(math.radians(base))))
    return base


def _pairs(out: list[dict], prefix: str) -> list[tuple[dict, dict, dict]]:
    """(item, base, variant result) for every variant whose name starts with ``prefix``."""
    return [(o["item"], o["results"]["base"], r) for o in out
            for v, r in o["results"].items() if v == prefix or v.startswith(prefix + " ")]


def summarise(out: list[dict]) -> dict[str, dict[str, float | int | str]]:
    """Per data set and for all: the table's figures."""
    cols: dict[str, list[dict]] = {ds: [o for o in out if o["item"]["dataset"] == ds] for ds in DATASETS}
    cols["all"] = out
    table: dict[str, dict] = {}
    for col, os_ in cols.items():
        if not os_:
            continue
        t = table.setdefault(col, {})
        t["images"] = len(os_)
        t["base unmeasured"] = sum(o["results"]["base"]["angle"] is None for o in os_)
        t["errors"] = sum(bool(r["error"]) for o in os_ for r in o["results"].values())
        # mirror
        mir = [(b, r) for _, b, r in _pairs(os_, "mirror") if b["angle"] is not None]
        ok = [r["angle"] is not None and abs(r["angle"] - b["angle"]) <= MIRROR_TOL_DEG and r["rise"] != b["rise"]
              for b, r in mir]
        diffs = [abs(r["angle"] - b["angle"]) for b, r in mir if r["angle"] is not None]
        t["mirror pass"] = (sum(ok), len(ok))
        t["mirror max"] = max(diffs) if diffs else math.nan
        t["mirror same dir"] = sum(r["rise"] == b["rise"] for b, r in mir if r["angle"] is not None)
        t["mirror unmeasured"] = sum(r["angle"] is None for _, _, r in _pairs(os_, "mirror"))
        for name in [f"stretch {s}" for s in STRETCHES] + [f"rescale {f}" for f in RESCALES] + ["moved"]:
            ps = _pairs(os_, name)
            both = [(b, r) for _, b, r in ps if b["angle"] is not None and r["angle"] is not None]
            e = np.array([r["angle"] - expected(name, b["angle"]) for b, r in both])
            t[f"{name} mae"] = float(np.abs(e).mean()) if e.size else math.nan
            t[f"{name} bias"] = float(e.mean()) if e.size else math.nan
            t[f"{name} flips"] = sum(r["rise"] != b["rise"] for b, r in both)
            t[f"{name} n"] = (len(both), sum(r["angle"] is None for _, _, r in ps))
    return table


def report(table: dict[str, dict]) -> str:
    cols = list(table)
    w = 18

    def num(v: float, nd: int = 2, sign: bool = False) -> str:
        return "n/a" if not math.isfinite(v) else f"{v:+.{nd}f}" if sign else f"{v:.{nd}f}"

    rows: list[tuple[str, str, list[str]]] = []

    def add(label: str, target: str, cells: list[str]) -> None:
        rows.append((label, target, cells))

    add("images (base unmeasured)", "", [f"{table[c]['images']} ({table[c]['base unmeasured']})" for c in cols])
    cells = []
    for c in cols:
        k, n = table[c]["mirror pass"]
        share = k / n if n else math.nan
        mark = "!" if n and share < MIRROR_TARGET else ""
        cells.append(f"{100 * share:.1f}% ({k}/{n}){mark}" if n else "n/a")
    add(f"mirror: within {MIRROR_TOL_DEG} deg, opposite dir", f">= {100 * MIRROR_TARGET:g} %", cells)
    add("mirror: max |angle diff| deg", "", [num(table[c]["mirror max"]) for c in cols])
    add("mirror: same direction", "0",
        [f"{table[c]['mirror same dir']}{'!' if table[c]['mirror same dir'] else ''}" for c in cols])
    add("mirror: unmeasured", "", [str(table[c]["mirror unmeasured"]) for c in cols])
    for name, limit in ([(f"stretch {s}", STRETCH_MAE_DEG) for s in STRETCHES]
                        + [(f"rescale {f}", SAME_MAE_DEG) for f in RESCALES] + [("moved", SAME_MAE_DEG)]):
        label = name if name != "moved" else f"moved ({MOVES}/image, +-{MOVE_PX} px)"
        add(f"{label}: MAE deg", f"<= {limit:g}",
            [num(table[c][f"{name} mae"]) + ("!" if table[c][f"{name} mae"] > limit else "") for c in cols])
        add(f"{label}: bias deg", "", [num(table[c][f"{name} bias"], sign=True) for c in cols])
        add(f"{label}: direction changes", "0",
            [f"{table[c][f'{name} flips']}{'!' if table[c][f'{name} flips'] else ''}" for c in cols])
        add(f"{label}: compared (unmeasured)", "",
            [f"{table[c][f'{name} n'][0]} ({table[c][f'{name} n'][1]})" for c in cols])
    lw = max(len(r[0]) for r in rows)
    tw = max(8, max(len(r[1]) for r in rows))
    head = f"{'check':<{lw}}  {'target':<{tw}}" + "".join(f"{c:>{w}}" for c in cols)
    lines = [head, "-" * len(head)]
    lines += [f"{label:<{lw}}  {target:<{tw}}" + "".join(f"{x:>{w}}" for x in cells) for label, target, cells in rows]
    errors = {c: table[c]["errors"] for c in cols}
    lines.append("angles in degrees against the base measurement (stretch: against atan(s tan(base))); "
                 "! = misses the target; compared = pairs where both have an angle")
    if errors.get("all"):
        lines.append(f"measure() raised (counted as unmeasured; see --csv): {errors}")
    return "\n".join(lines)


def write_csv(out: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["dataset", "set", "path", "variant", "roi", "angle_deg", "expected_deg", "error_deg", "rise",
                    "base_rise", "thickness_px", "quality", "warnings", "error"])
        for o in out:
            it, base = o["item"], o["results"]["base"]
            for v, r in o["results"].items():
                exp = None if v == "base" or base["angle"] is None else expected(v, base["angle"])
                err = None if exp is None or r["angle"] is None else r["angle"] - exp
                w.writerow([it["dataset"], it["set"], it["rel"], v, r["roi"], r["angle"], exp, err, r["rise"],
                            base["rise"], r["thickness"], None if r["quality"] is None else round(r["quality"], 3),
                            "; ".join(r["warnings"]), r["error"]])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=SHARED,
                    help="the folder holding us-labelled, us-masks and us-single")
    ap.add_argument("--sample", type=int, help="use every k-th image so that about N are used (default: all)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--csv", type=Path, help="write a row per image and variant")
    args = ap.parse_args(argv)
    items = sample(collect(args.shared), args.sample)
    if not items:
        print(f"no images under {args.shared}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    out = run(items, args.workers)
    print(report(summarise(out)))
    print(f"{len(out)} images, {sum(len(o['results']) for o in out)} measurements, "
          f"{time.perf_counter() - t0:.0f} s with {max(1, args.workers)} worker(s)")
    if args.csv:
        write_csv(out, args.csv)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
