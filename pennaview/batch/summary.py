"""``DIR/summary.csv``: one row per finished input, rewritten atomically after each one."""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable
from pathlib import Path

from pennaview.batch.jobs import JobResult
from pennaview.batch.stats import STAT_COLUMNS
from pennaview.io.atomic import atomic_write

__all__ = ["SUMMARY_NAME", "SUMMARY_COLUMNS", "write_summary"]

SUMMARY_NAME = "summary.csv"
#: The contract columns (docs/design.md), the direction, the per-quantity mean and sd (angles,
#: thickness, fascicle length, both aponeurosis angles, quality), then the warnings.
SUMMARY_COLUMNS = (
    ("input", "status", "result", "frames", "unmeasured_frames", "seconds", "error", "fascicles_rise")
    + STAT_COLUMNS
    + ("warnings",)
)


def write_summary(out_dir: str | os.PathLike, results: Iterable[JobResult]) -> Path:
    """Write ``DIR/summary.csv`` atomically (a reader sees the old or the new file, whole).

    Parameters
    ----------
    out_dir : path-like
    results : iterable of JobResult
        In the order the rows should appear (the batch uses the input order).

    Returns
    -------
    Path
        The summary file.

    Examples
    --------
    >>> import tempfile, pathlib, csv
    >>> from pennaview.batch.kinds import Status
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> p = write_summary(d, [JobResult("x.png", "x", Status.ERROR, error="unreadable")])
    >>> row = next(csv.DictReader(p.open()))
    >>> row["status"], row["error"], row["quality_mean"]
    ('error', 'unreadable', '')
    """
    path = Path(out_dir) / SUMMARY_NAME
    with atomic_write(path, newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=SUMMARY_COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in results:
            w.writerow(r.to_row())
    return path
