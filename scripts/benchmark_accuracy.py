"""Accuracy of ``pennaview.measurement.measure`` on the real labelled images, against the observers.

Usage::

    .venv/bin/python scripts/benchmark_accuracy.py [--data DIR] [--sets vl-ge-logiq,gm-telemed]
        [--plot BLAND_ALTMAN.png] [--csv PER_IMAGE.csv] [--auto-roi]

For every set of ``../shared/data/us-labelled`` (one default parameter set for all; a set passes
only its region from ``labels.csv``) it prints n, unmeasured images, the mean absolute error and
the bias (pennaview minus the observers' mean) of the fascicle angle, the pennation angle
(``alpha - gamma``, where gamma is labelled) and the thickness, beside the observers' own floor
(each observer against the mean of the other two, from the data's README), and how many images
got the wrong fascicle direction.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from pennaview.detection.field import find_ultrasound_field
from pennaview.io.convert import to_grey
from pennaview.measurement import MeasureParams, measure
from pennaview.types import Roi

REPO = Path(__file__).resolve().parents[1]
DEFAULT_DATA = REPO.parent / "shared" / "data" / "us-labelled"
SETS = ("vl-ge-logiq", "gm-telemed", "gm-philips")
# observer floor from the data README: fascicle angle, pennation angle (deg), thickness (px)
FLOOR = {
    "vl-ge-logiq": (1.69, None, 4.7),
    "gm-telemed": (0.76, 1.00, 5.4),
    "gm-philips": (0.90, 1.03, 2.0),
}
TIMTRACK = {"vl-ge-logiq": (1.29, 12.2), "gm-telemed": (0.67, 4.6), "gm-philips": (0.73, 5.0)}


@dataclass
class Row:
    set: str
    path: str
    rise_true: str
    alpha_true: float
    gamma_true: float | None
    height_true: float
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


def _f(v: str) -> float | None:
    return float(v) if v.strip() else None


def load_labels(data: Path, sets: tuple[str, ...]) -> list[dict]:
    with open(data / "labels.csv", newline="") as fh:
        return [r for r in csv.DictReader(fh) if r["set"] in sets]


def read_grey(path: Path) -> np.ndarray:
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise OSError(f"cannot read {path}")
    return to_grey(raw, channel_order="bgr", source=str(path))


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
            roi = Roi.parse(lab["roi"]) if lab["roi"].strip() else Roi.full(pixels.shape)
        t0 = time.perf_counter()
        m = measure(pixels, roi=roi, params=params)
        ms = (time.perf_counter() - t0) * 1e3
        row = Row(lab["set"], lab["path"], lab["fascicles_rise"], float(lab["alpha_mean"]),
                  _f(lab["gamma_mean"]), float(lab["height_mean"]), beta_true=_f(lab["beta_mean"]))
        row.beta = None if m.superficial is None else math.degrees(m.superficial.angle_rad)
        row.alpha = None if m.fascicle_angle_rad is None else math.degrees(m.fascicle_angle_rad)
        row.gamma = None if m.deep_angle_rad is None else math.degrees(m.deep_angle_rad)
        row.height = m.thickness_px
        row.height_edge = thickness_where_labelled(m)
        row.rise = m.fascicles_rise.value
        row.quality = m.quality
        row.ms = ms
        row.warnings = list(m.warnings)
        out.append(row)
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
    lines.append("thick = thickness_px as DESIGN.md defines it (at the region's horizontal centre); @lab-x = the"
                 " same two lines' distance at the region's left end in the analysis frame, where the labels were"
                 " taken")
    return "\n".join(lines)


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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--sets", default=",".join(SETS))
    ap.add_argument("--plot", type=Path, help="write a Bland-Altman figure")
    ap.add_argument("--csv", type=Path, help="write the per-image results")
    ap.add_argument("--auto-roi", action="store_true",
                    help="analyse the automatically found field instead of the labelled region")
    args = ap.parse_args(argv)
    if not (args.data / "labels.csv").is_file():
        print(f"no labels.csv in {args.data}", file=sys.stderr)
        return 2
    sets = tuple(s.strip() for s in args.sets.split(",") if s.strip())
    rows = run(args.data, sets, auto_roi=args.auto_roi)
    print(report(summarise(rows)))
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["set", "path", "rise_true", "rise", "alpha_true", "alpha", "gamma_true", "gamma",
                        "height_true", "height", "height_at_label_x", "quality", "ms", "warnings"])
            for r in rows:
                w.writerow([r.set, r.path, r.rise_true, r.rise, r.alpha_true, r.alpha, r.gamma_true, r.gamma,
                            r.height_true, r.height, r.height_edge, round(r.quality, 3), round(r.ms, 2),
                            "; ".join(r.warnings)])
    if args.plot:
        bland_altman(rows, args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
