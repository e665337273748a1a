"""Tracking against truth: a phantom loop with a known trajectory, and the real 9-frame series."""

from __future__ import annotations

import csv
import os
import re
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from pennaview.cine.series import CineSeries, track_series
from pennaview.cine.stream import analyse_cine
from pennaview.phantom import phantom_frames
from pennaview.types import Image


@dataclass(frozen=True)
class _Frame:
    index: int
    time_s: float
    image: Image
    error: str | None = None


class _Loop:
    kind, mm_per_px = "phantom", None

    def __init__(self, phantoms, fps):
        self.phantoms, self.frame_rate_hz, self.n_frames = phantoms, fps, len(phantoms)

    def __iter__(self):
        return (_Frame(k, k / self.frame_rate_hz, Image(p.pixels)) for k, p in enumerate(self.phantoms))


def _analyse(source, **kw):
    series = CineSeries()
    with analyse_cine(source, **kw) as run:
        for fr in run:
            series.append(fr)
    return series, track_series(series)


def test_phantom_loop_tracked_no_worse_than_raw():
    n, fps = 90, 30.0
    t = np.arange(n) / fps
    truth = 21.0 - 4.0 * np.cos(2 * np.pi * t / 1.5)  # a contraction and release, 17..25 deg
    phantoms = list(phantom_frames(list(truth), shape=(240, 280), thickness_px=120, noise=0.5, seed=11))
    series, tracked = _analyse(_Loop(phantoms, fps), workers=2)
    raw = np.degrees(series.values["fascicle_angle_rad"])
    assert np.isfinite(raw).all()
    raw_err = np.mean(np.abs(raw - truth))
    trk_err = np.mean(np.abs(tracked.fascicle_angle_deg - truth))
    assert raw_err <= 0.5  # the per-frame target
    assert trk_err <= raw_err
    # thickness is constant in this loop: tracking must not make it wander
    th = tracked.thickness_px
    assert np.ptp(th) <= np.ptp(series.values["thickness_px"])


def _vl_series(labelled_dir: Path):
    groups = defaultdict(list)
    with open(labelled_dir / "labels.csv", newline="") as f:
        for row in csv.DictReader(f):
            m = re.search(r"(S\d+)_([LR]20)_step_(\d+)\.png$", row["path"])
            if row["set"] == "vl-ge-logiq" and m:
                groups[(m.group(1), m.group(2))].append((int(m.group(3)), row))
    return {k: sorted(v, key=lambda x: x[0]) for k, v in sorted(groups.items())}


@pytest.mark.realdata
def test_real_series_sampled_a_second_apart_are_kept_as_measured(labelled_dir, tmp_path):
    """The 17 vl-ge-logiq series are every 50th step of a recording (frames far apart in time):
    they are not smoothed, each row says so, and they stay as close to the observers as the
    tracked values were before (0.98 deg MAE, the cine issue's figure)."""
    from pennaview.cine.run import write_cine_csv

    err = []
    for (subj, leg), items in _vl_series(labelled_dir).items():
        d = tmp_path / f"{subj}_{leg}"
        d.mkdir()
        for k, (_, row) in enumerate(items):
            os.symlink(labelled_dir / row["path"], d / f"frame_{k}.png")  # link, never copy
        done = write_cine_csv(d, tmp_path / f"{subj}_{leg}.csv", fps_hz=1.0, workers=1)
        assert done.tracked is None and any("too far apart to track" in w for w in done.warnings)
        with open(done.path, newline="") as f:
            rows = list(csv.DictReader(f))
        assert {r["tracked"] for r in rows} == {"0"}
        assert all(r["fascicle_angle_deg"] == r["fascicle_angle_raw_deg"] for r in rows)
        obs = np.array([float(r["alpha_mean"]) for _, r in items])
        err.extend(np.abs(np.array([float(r["fascicle_angle_deg"]) for r in rows]) - obs))
    assert len(err) >= 100
    assert np.mean(err) <= 0.98
