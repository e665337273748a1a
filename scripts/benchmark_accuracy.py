"""Accuracy of ``pennaview.measurement.measure`` on the real labelled images, against the observers.

Usage::

    .venv/bin/python scripts/benchmark_accuracy.py [--data DIR] [--masks DIR]
        [--sets vl-ge-logiq,gm-telemed,us-masks] [--plot BLAND_ALTMAN.png] [--csv PER_IMAGE.csv]
        [--auto-roi]

For every set of ``../shared/data/us-labelled`` (one default parameter set for all; a set passes
only its region from ``labels.csv``) it prints n, unmeasured images, the mean absolute error and
the bias (pennaview minus the observers' mean) of the fascicle angle, the pennation angle
(``alpha - gamma``, where gamma is labelled) and the thickness, beside the observers' own floor
(each observer against the mean of the other two, from the data's README), and how many images
got the wrong fascicle direction.

For ``../shared/data/us-masks`` (labels from hand-drawn masks; one person, no observer floor),
per group (``512x512``, ``660x556``, ``800x652``: the first component of ``path``) and for all
of it: n, unmeasured images, the fascicle angle's MAE, median absolute error, bias (mean signed
error) and median signed error where it is labelled, wrong directions where the direction is
labelled, the thickness's MAE, median absolute error and bias over the ``aponeuroses`` rows with
a ``thickness_px`` label (both at the region's centre), and the share of results with a warning.

Over the labelled images of both data sets it then prints the fascicle angle's MAE and bias by
the labelled angle's range, and the gross errors (angle more than 5 deg off, wrong direction, or
thickness more than 15 % off, each where labelled; us-labelled's thickness at the place its
labels were taken) with the share of them, and of the other results, that carry a warning.

``--sets`` takes us-labelled sets, ``us-labelled`` (all three), ``us-masks`` or its groups
(default: everything). ``--csv`` writes one row per image of both data sets (``kind`` says which).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from realdata import (
    LABELLED_DIR,
    LABELLED_SETS,
    MASK_GROUPS,
    MASKS_DIR,
    labelled_roi,
    load_labels,
    load_masks,
    opt_float,
    read_grey,
)

from pennaview.detection.field import find_ultrasound_field
from pennaview.measurement import MeasureParams, measure

DEFAULT_DATA = LABELLED_DIR
DEFAULT_MASKS = MASKS_DIR
SETS = LABELLED_SETS
MASKS = "us-masks"
# observer floor from the data README: fascicle angle, pennation angle (deg), thickness (px)
FLOOR = {
    "vl-ge-logiq": (1.69, None, 4.7),
    "gm-telemed": (0.76, 1.00, 5.4),
    "gm-philips": (0.90, 1.03, 2.0),
}
TIMTRACK = {"vl-ge-logiq": (1.29, 12.2), "gm-telemed": (0.67, 4.6), "gm-philips": (0.73, 5.0)}


@dataclass
class Row:
    """One image's labels and result. ``set`` is the us-labelled set or the us-masks group;
    ``kind`` the data set; label fields are None (``rise_true`` empty) where not labelled."""

    set: str
    path: str
    rise_true: str
    alpha_true: float | None
    gamma_true: float | None
    height_true: float | None
    beta_true: float | None = None
    beta: float | None = None
    alpha: float | None = None
    gamma: float | None = None
    height: float | None = None
    height_edge: float | None = None
    rise: str | None = None
    quality: float = 0.0
    ms: float = 0.0
    warnings: list[str] = field(default_factory=list)
    kind: str = "us-labelled"
    roi_kind: str = ""
    features: dict = field(default_factory=dict)


def thickness_where_labelled(m) -> float | None:
    """Vertical distance between the measured lines at the region's left end in the analysis
    frame (the screen's right end when fascicles rise left): where the labels' heights were
    taken, as the data show (they match there on every set, not at the centre)."""
    if m.superficial is None or m.deep is None:
        return None
    r = m.roi
    x = r.x if m.fascicles_rise.value == "right" else r.x + r.w - 1
    return float(m.deep.y_at(x) - m.superficial.y_at(x))


def run(data: Path, sets: tuple[str, ...], params: MeasureParams = MeasureParams(), *,
        auto_roi: bool = False) -> list[Row]:
    """Measure every labelled image of ``sets``; one :class:`Row` each.

    The region is the labelled one, or with ``auto_roi`` the automatically found field."""
    out = []
    for lab in load_labels(data, sets):
        pixels = read_grey(data / lab["path"])
        if auto_roi:
            roi = find_ultrasound_field(pixels)
        else:
            roi = labelled_roi(lab, pixels.shape)
        t0 = time.perf_counter()
        m = measure(pixels, roi=roi, params=params)
        ms = (time.perf_counter() - t0) * 1e3
        row = Row(lab["set"], lab["path"], lab["fascicles_rise"], float(lab["alpha_mean"]),
                  opt_float(lab["gamma_mean"]), float(lab["height_mean"]),
                  beta_true=opt_float(lab["beta_mean"]))
        out.append(_fill(row, m, ms))
    return out


def _fill(row: Row, m, ms: float) -> Row:
    """Copy a Measurement's results into ``row``."""
    row.beta = None if m.superficial is None else math.degrees(m.superficial.angle_rad)
    row.alpha = None if m.fascicle_angle_rad is None else math.degrees(m.fascicle_angle_rad)
    row.gamma = None if m.deep_angle_rad is None else math.degrees(m.deep_angle_rad)
    row.height = m.thickness_px
    row.height_edge = thickness_where_labelled(m)
    row.rise = m.fascicles_rise.value
    row.quality = m.quality
    row.ms = ms
    row.warnings = list(m.warnings)
    row.features = dict(m.quality_features)
    return row


def run_masks(data: Path, groups: tuple[str, ...] = MASK_GROUPS, params: MeasureParams = MeasureParams(), *,
              auto_roi: bool = False) -> list[Row]:
    """Measure every image of the us-masks ``groups``; one :class:`Row` each (``set`` = group).

    The aponeurosis labels are screen-frame angles: ``beta_true``/``gamma_true`` carry them into
    the analysis frame (negated where fascicles rise left: the labelled direction where there is
    one, else the measured one). ``height_true`` is ``thickness_px``, at the region's centre."""
    out = []
    for lab in load_masks(data, groups):
        pixels = read_grey(data / lab["path"])
        roi = find_ultrasound_field(pixels) if auto_roi else labelled_roi(lab, pixels.shape)
        t0 = time.perf_counter()
        m = measure(pixels, roi=roi, params=params, segments=False)
        ms = (time.perf_counter() - t0) * 1e3
        rise_true = lab["fascicles_rise"].strip()
        sign = -1.0 if (rise_true or m.fascicles_rise.value) == "left" else 1.0
        beta, gamma = opt_float(lab["superficial_screen_deg"]), opt_float(lab["deep_screen_deg"])
        row = Row(lab["group"], lab["path"], rise_true, opt_float(lab["fascicle_angle_deg"]),
                  None if gamma is None else sign * gamma, opt_float(lab["thickness_px"]),
                  beta_true=None if beta is None else sign * beta, kind=MASKS, roi_kind=lab["roi_kind"])
        out.append(_fill(row, m, ms))
    return out


def _stats(err: list[float]) -> tuple[float, float]:
    e = np.asarray(err, float)
    return (float(np.mean(np.abs(e))), float(np.mean(e))) if e.size else (math.nan, math.nan)


def summarise(rows: list[Row]) -> dict[str, dict]:
    """Per set: n, unmeasured, wrong direction, (MAE, bias) per quantity, median ms."""
    res = {}
    for s in SETS:
        rs = [r for r in rows if r.set == s]
        if not rs:
            continue
        unmeasured = sum(r.alpha is None or r.height is None for r in rs)
        wrong = sum(r.rise != r.rise_true for r in rs)
        a = _stats([r.alpha - r.alpha_true for r in rs if r.alpha is not None])
        pen = [(r.alpha - r.gamma) - (r.alpha_true - r.gamma_true) for r in rs
               if r.alpha is not None and r.gamma is not None and r.gamma_true is not None]
        p = _stats(pen) if pen else (math.nan, math.nan)
        h = _stats([r.height - r.height_true for r in rs if r.height is not None])
        he = _stats([r.height_edge - r.height_true for r in rs if r.height_edge is not None])
        beta = _stats([r.beta - r.beta_true for r in rs if r.beta is not None and r.beta_true is not None])
        gamma = _stats([r.gamma - r.gamma_true for r in rs if r.gamma is not None and r.gamma_true is not None])
        res[s] = dict(n=len(rs), unmeasured=unmeasured, wrong_direction=wrong, alpha=a, pennation=p,
                      superficial=beta, deep=gamma,
                      thickness=h, thickness_edge=he, ms=float(np.median([r.ms for r in rs])),
                      quality=float(np.median([r.quality for r in rs])))
    return res


def _fmt(v: float | None, nd: int = 2) -> str:
    return "   n/a" if v is None or not math.isfinite(v) else f"{v:6.{nd}f}"


def report(summary: dict[str, dict]) -> str:
    head = (f"{'set':<12} {'n':>4} {'unmeas':>6} {'wrongdir':>8} | {'alpha MAE':>9} {'bias':>6} {'floor':>6} {'TimTr':>6}"
            f" | {'penn MAE':>8} {'bias':>6} {'floor':>6} | {'thick MAE':>9} {'bias':>6} {'@lab-x':>6} {'bias':>6} {'floor':>6} {'TimTr':>6}"
            f" | {'ms':>5} {'qual':>5}")
    lines = [head, "-" * len(head)]
    for s, v in summary.items():
        fa, fp, fh = FLOOR[s]
        ta, th = TIMTRACK[s]
        lines.append(
            f"{s:<12} {v['n']:>4} {v['unmeasured']:>6} {v['wrong_direction']:>8} | "
            f"{_fmt(v['alpha'][0]):>9} {_fmt(v['alpha'][1])} {_fmt(fa)} {_fmt(ta)} | "
            f"{_fmt(v['pennation'][0]):>8} {_fmt(v['pennation'][1])} {_fmt(fp)} | "
            f"{_fmt(v['thickness'][0], 1):>9} {_fmt(v['thickness'][1], 1)} "
            f"{_fmt(v['thickness_edge'][0], 1)} {_fmt(v['thickness_edge'][1], 1)} {_fmt(fh, 1)} {_fmt(th, 1)} | "
            f"{v['ms']:5.1f} {v['quality']:5.2f}"
        )
    lines.append("aponeurosis angles, MAE (bias) in degrees: "
                 + "; ".join(f"{s} superficial {_fmt(v['superficial'][0]).strip()} ({_fmt(v['superficial'][1]).strip()})"
                             f" deep {_fmt(v['deep'][0]).strip()} ({_fmt(v['deep'][1]).strip()})"
                             for s, v in summary.items()))
    lines.append("MAE and bias (pennaview - observers' mean) in degrees and pixels; floor = observer vs other two;"
                 " TimTr = TimTrack (per-set parameters); ms = median per image incl. first-call costs")
    lines.append("thick = thickness_px as docs/design.md defines it (at the region's horizontal centre); @lab-x = the"
                 " same two lines' distance at the region's left end in the analysis frame, where the labels were"
                 " taken")
    return "\n".join(lines)


ANGLE_BINS = ((None, 10.0), (10.0, 15.0), (15.0, 20.0), (20.0, 25.0), (25.0, 35.0), (35.0, None))
GROSS_ANGLE_DEG = 5.0
GROSS_THICKNESS = 0.15


def _robust(err: list[float]) -> dict[str, float]:
    """n, MAE, median absolute error, bias (mean signed), median signed error."""
    e = np.asarray(err, float)
    if not e.size:
        return dict(n=0, mae=math.nan, medae=math.nan, bias=math.nan, med=math.nan)
    return dict(n=int(e.size), mae=float(np.mean(np.abs(e))), medae=float(np.median(np.abs(e))),
                bias=float(np.mean(e)), med=float(np.median(e)))


def summarise_masks(rows: list[Row]) -> dict[str, dict]:
    """Per us-masks group, and for all of it: n, unmeasured (no angle or no thickness), the
    fascicle angle's errors where labelled, wrong directions where labelled, the thickness's
    errors over the ``aponeuroses`` rows with a label, and the share of results with a warning."""
    masks = [r for r in rows if r.kind == MASKS]
    res = {}
    for g in (*MASK_GROUPS, "all us-masks"):
        rs = masks if g == "all us-masks" else [r for r in masks if r.set == g]
        if not rs or (g == "all us-masks" and len({r.set for r in masks}) < 2):
            continue
        with_rise = [r for r in rs if r.rise_true]
        thick = [r for r in rs if r.roi_kind == "aponeuroses" and r.height_true is not None]
        res[g] = dict(
            n=len(rs),
            unmeasured=sum(r.alpha is None or r.height is None for r in rs),
            no_angle=sum(r.alpha is None for r in rs),
            alpha_labelled=sum(r.alpha_true is not None for r in rs),
            alpha=_robust([r.alpha - r.alpha_true for r in rs if r.alpha is not None and r.alpha_true is not None]),
            rise_labelled=len(with_rise),
            wrong_direction=sum(r.rise != r.rise_true for r in with_rise),
            thickness_labelled=len(thick),
            thickness=_robust([r.height - r.height_true for r in thick if r.height is not None]),
            warned=float(np.mean([bool(r.warnings) for r in rs])),
        )
    return res


def report_masks(summary: dict[str, dict]) -> str:
    head = (f"{'us-masks':<12} {'n':>4} {'unmeas':>6} | {'angle n':>7} {'MAE':>6} {'medAE':>6} {'bias':>6} {'median':>6}"
            f" {'wrongdir':>8} | {'thick n':>7} {'MAE':>6} {'medAE':>6} {'bias':>6} | {'warned':>6}")
    lines = [head, "-" * len(head)]
    for g, v in summary.items():
        a, t = v["alpha"], v["thickness"]
        lines.append(
            f"{g:<12} {v['n']:>4} {v['unmeasured']:>6} | {a['n']:>3}/{v['alpha_labelled']:<3} {_fmt(a['mae'])}"
            f" {_fmt(a['medae'])} {_fmt(a['bias'])} {_fmt(a['med'])} {v['wrong_direction']:>4}/{v['rise_labelled']:<3} | "
            f"{t['n']:>3}/{v['thickness_labelled']:<3} {_fmt(t['mae'], 1)} {_fmt(t['medae'], 1)} {_fmt(t['bias'], 1)} | "
            f"{100 * v['warned']:5.1f}%"
        )
    lines.append("labels from hand-drawn masks (one person, no observer floor). angle: degrees, pennaview minus label,"
                 " over the images with a fascicle label (measured/labelled); median = median signed error;"
                 " wrongdir over the images with a labelled direction")
    lines.append("thick: pixels at the region's centre (thickness_px on both sides), over the `aponeuroses` rows with"
                 " thickness_px; unmeas = no angle or no thickness; warned = results with at least one warning")
    return "\n".join(lines)


def _bin_name(lo: float | None, hi: float | None) -> str:
    return f"<{hi:g}" if lo is None else f">={lo:g}" if hi is None else f"{lo:g}-{hi:g}"


def report_angle_bins(rows: list[Row]) -> str:
    """The fascicle angle's MAE and bias by the labelled angle's range, over both data sets."""
    head = f"{'label deg':<10} {'n':>4} {'(lab':>5} {'masks)':>6} {'unmeas':>6} {'MAE':>6} {'bias':>6}"
    lines = ["fascicle-angle error by labelled angle (us-labelled alpha_mean, us-masks fascicle_angle_deg)",
             head, "-" * len(head)]
    for lo, hi in ANGLE_BINS:
        rs = [r for r in rows if r.alpha_true is not None
              and (lo is None or r.alpha_true >= lo) and (hi is None or r.alpha_true < hi)]
        ok = [r for r in rs if r.alpha is not None]
        e = _robust([r.alpha - r.alpha_true for r in ok])
        n_lab = sum(r.kind != MASKS for r in ok)
        lines.append(f"{_bin_name(lo, hi):<10} {len(ok):>4} {n_lab:>5} {len(ok) - n_lab:>6} "
                     f"{len(rs) - len(ok):>6} {_fmt(e['mae'])} {_fmt(e['bias'])}")
    return "\n".join(lines)


def gross(r: Row) -> bool | None:
    """True when a labelled quantity is grossly off: the angle by more than 5 deg, the direction,
    or the thickness by more than 15 % (us-labelled: where its labels were taken; us-masks: at
    the centre, as labelled); None when none is but a labelled quantity went unmeasured."""
    missing = False
    if r.alpha_true is not None:
        if r.alpha is None:
            missing = True
        elif abs(r.alpha - r.alpha_true) > GROSS_ANGLE_DEG:
            return True
    if r.rise_true and r.rise != r.rise_true:
        return True
    if r.height_true is not None and (r.kind != MASKS or r.roi_kind == "aponeuroses"):
        h = r.height if r.kind == MASKS else r.height_edge
        if h is None:
            missing = True
        elif abs(h - r.height_true) > GROSS_THICKNESS * abs(r.height_true):
            return True
    return None if missing else False


def report_gross(rows: list[Row]) -> str:
    verdicts = [(gross(r), bool(r.warnings)) for r in rows]
    bad = [w for g, w in verdicts if g is True]
    good = [w for g, w in verdicts if g is False]
    unmeasured = [w for g, w in verdicts if g is None]
    kinds = " + ".join(sorted({r.kind for r in rows}))

    def share(ws: list[bool]) -> str:
        return f"{100 * np.mean(ws):.1f}% ({sum(ws)}/{len(ws)})" if ws else "n/a"

    line = (f"gross errors ({kinds}; angle > {GROSS_ANGLE_DEG:g} deg off, wrong direction, or thickness"
            f" > {100 * GROSS_THICKNESS:g} % off): {len(bad)} of {len(rows)};"
            f" warned: {share(bad)} of the gross errors, {share(good)} of the good results")
    if unmeasured:
        line += f"; {len(unmeasured)} not judged (a labelled quantity unmeasured), warned {share(unmeasured)}"
    return line


def bland_altman(rows: list[Row], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    colours = {"vl-ge-logiq": "tab:blue", "gm-telemed": "tab:orange", "gm-philips": "tab:green"}
    quantities = [
        ("fascicle angle (deg)", lambda r: (r.alpha, r.alpha_true)),
        ("pennation angle (deg)", lambda r: (None if r.alpha is None or r.gamma is None or r.gamma_true is None
                                             else r.alpha - r.gamma, None if r.gamma_true is None
                                             else r.alpha_true - r.gamma_true)),
        ("thickness (px)", lambda r: (r.height, r.height_true)),
    ]
    for ax, (name, get) in zip(axes, quantities):
        allv = []
        for s, c in colours.items():
            pts = [get(r) for r in rows if r.set == s]
            pts = [(a, b) for a, b in pts if a is not None and b is not None]
            if not pts:
                continue
            a, b = np.array(pts).T
            ax.scatter((a + b) / 2, a - b, s=12, color=c, label=s, alpha=0.8)
            allv.extend(a - b)
        if allv:
            d = np.asarray(allv)
            mu, sd = d.mean(), d.std(ddof=1) if d.size > 1 else 0.0
            for y, ls in ((mu, "-"), (mu + 1.96 * sd, "--"), (mu - 1.96 * sd, "--")):
                ax.axhline(y, color="k", ls=ls, lw=0.8)
        ax.set_xlabel(f"mean of pennaview and observers, {name}")
        ax.set_ylabel("pennaview - observers")
        ax.set_title(name)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _parse_sets(text: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``--sets`` -> (us-labelled sets, us-masks groups), in their usual order."""
    names = {s.strip() for s in text.split(",") if s.strip()}
    unknown = names - set(SETS) - set(MASK_GROUPS) - {"us-labelled", MASKS}
    if unknown:
        raise ValueError(f"unknown set(s) {', '.join(sorted(unknown))}; choose from "
                         f"{', '.join((*SETS, 'us-labelled', MASKS, *MASK_GROUPS))}")
    sets = tuple(s for s in SETS if s in names or "us-labelled" in names)
    groups = tuple(g for g in MASK_GROUPS if g in names or MASKS in names)
    return sets, groups


def write_csv(rows: list[Row], path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["kind", "set", "path", "roi_kind", "rise_true", "rise", "alpha_true", "alpha", "gamma_true",
                    "gamma", "height_true", "height", "height_at_label_x", "quality", "ms", "gross", "warnings"])
        for r in rows:
            g = gross(r)
            w.writerow([r.kind, r.set, r.path, r.roi_kind, r.rise_true, r.rise, r.alpha_true, r.alpha, r.gamma_true,
                        r.gamma, r.height_true, r.height, r.height_edge, round(r.quality, 3), round(r.ms, 2),
                        "" if g is None else int(g), "; ".join(r.warnings)])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the us-labelled folder")
    ap.add_argument("--masks", type=Path, default=DEFAULT_MASKS, help="the us-masks folder")
    ap.add_argument("--sets", default=",".join((*SETS, MASKS)),
                    help="us-labelled sets, us-labelled, us-masks or its groups (comma-separated)")
    ap.add_argument("--plot", type=Path, help="write a Bland-Altman figure (us-labelled)")
    ap.add_argument("--csv", type=Path, help="write the per-image results")
    ap.add_argument("--auto-roi", action="store_true",
                    help="analyse the automatically found field instead of the labelled region")
    args = ap.parse_args(argv)
    try:
        sets, groups = _parse_sets(args.sets)
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    for wanted, folder in ((sets, args.data), (groups, args.masks)):
        if wanted and not (folder / "labels.csv").is_file():
            print(f"no labels.csv in {folder}", file=sys.stderr)
            return 2
    rows = run(args.data, sets, auto_roi=args.auto_roi) if sets else []
    if sets:
        print(report(summarise(rows)))
    if groups:
        rows += run_masks(args.masks, groups, auto_roi=args.auto_roi)
        if sets:
            print()
        print(report_masks(summarise_masks(rows)))
    print()
    print(report_angle_bins(rows))
    print()
    print(report_gross(rows))
    if args.csv:
        write_csv(rows, args.csv)
    if args.plot:
        bland_altman(rows, args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
