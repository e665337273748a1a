"""Fit the quality's logistic weights to the gross errors on the real labelled images.

Usage::

    .venv/bin/python scripts/calibrate_quality.py [--warn 0.75]

Measures every image of ``../shared/data/us-labelled`` and ``us-masks`` with the default
parameters, marks each result that is a gross error (``benchmark_accuracy.gross``: angle more than
5 deg off, wrong direction, or thickness more than 15 % off), and fits ``quality = 1 / (1 +
exp(-(b0 + sum b_i f_i)))`` to "not a gross error" over the features of
``pennaview.measurement.stages.QUALITY_FEATURES`` (logistic regression, a small ridge penalty).
It prints the weights and the features' medians over the good results, in the form of
``MeasureParams.quality_weights`` and ``quality_typical``, and how many gross errors and good
results a warning below ``--warn`` reaches: in-sample, with the current parameters, and
cross-validated leaving out one group at a time (the three us-labelled sets and three us-masks
groups: a group's warnings come from weights fitted without it).
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from benchmark_accuracy import gross, run, run_masks
from realdata import LABELLED_DIR, LABELLED_SETS, MASKS_DIR
from scipy.optimize import minimize

from pennaview.measurement import MeasureParams
from pennaview.measurement.stages import QUALITY_FEATURES


def fit(x: np.ndarray, y: np.ndarray, ridge: float = 1.0) -> np.ndarray:
    """Logistic regression weights ``(b0, b_1..b_n)`` of ``y`` (1 = good) on ``x``."""
    def nll(w):
        z = x @ w[1:] + w[0]
        return float(np.sum(np.logaddexp(0.0, z) - y * z) + ridge * np.sum(w[1:] ** 2))

    return minimize(nll, np.zeros(x.shape[1] + 1), method="L-BFGS-B").x


def predict(w: np.ndarray, x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-(x @ w[1:] + w[0])))


def _share(warned: np.ndarray, sel: np.ndarray) -> str:
    return f"{100 * warned[sel].mean():.0f} % ({int(warned[sel].sum())}/{int(sel.sum())})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warn", type=float, default=MeasureParams().warn_quality, help="warning threshold")
    args = ap.parse_args(argv)
    rows = run(LABELLED_DIR, LABELLED_SETS) + run_masks(MASKS_DIR)
    judged = [(r, g) for r in rows if r.features and (g := gross(r)) is not None]
    x = np.array([[r.features[k] for k in QUALITY_FEATURES] for r, _ in judged])
    good = np.array([not g for _, g in judged])
    groups = np.array([r.set for r, _ in judged])
    w = fit(x, good.astype(float))
    cv = np.zeros(len(good))
    for g in sorted(set(groups)):
        m = groups == g
        cv[m] = predict(fit(x[~m], good[~m].astype(float)), x[m])
    now = np.array([r.quality for r, _ in judged])
    print(f"{len(judged)} judged results, {int((~good).sum())} gross errors")
    print("quality_weights = (" + ", ".join(f"{v:.3g}" for v in w) + ")")
    print("quality_typical = (" + ", ".join(f"{v:.3g}" for v in np.median(x[good], axis=0)) + ")")
    print("  features:", ", ".join(QUALITY_FEATURES))
    for name, q in (("current parameters", now), ("refitted, in-sample", predict(w, x)),
                    ("refitted, leave one group out", cv)):
        warned = q < args.warn
        print(f"{name:<30} warned below {args.warn:g}: gross errors {_share(warned, ~good)}, "
              f"good results {_share(warned, good)}")
    warned = now < args.warn
    for g in sorted(set(groups)):
        m = groups == g
        print(f"  {g:<12} (current) gross warned {int(warned[m & ~good].sum())}/{int((m & ~good).sum())}, "
              f"good warned {int(warned[m & good].sum())}/{int((m & good).sum())}")
    return 0 if all(math.isfinite(v) for v in w) else 1


if __name__ == "__main__":
    raise SystemExit(main())
