"""The per-frame CSV: columns, tracked merge, atomic finish, and no frame lost on interruption."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from pennaview.cine.series import CineSeries, track_series
from pennaview.cine.stream import FrameResult
from pennaview.cine.table import COLUMNS, RAW_COLUMNS, TRACKED_COLUMNS, CineCsvWriter, frame_row, part_path
from pennaview.measurement.result import CONTRACT_KEYS, LineFit, Measurement, Rise
from pennaview.types import Roi


def _m(angle_deg, *, deep_deg=-2.0, thick=200.0, q=0.9, warnings=()):
    deep = LineFit(100.0, 300.0, 0.0, math.radians(deep_deg))
    sup = LineFit(100.0, 100.0, 0.0, math.radians(0.5))
    return Measurement(Roi(5, 6, 200, 300), Rise.LEFT, math.radians(angle_deg), sup, deep, thick,
                       thick / math.sin(math.radians(angle_deg)), q, mm_per_px=0.1, warnings=warnings)


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_columns_follow_the_contract():
    assert COLUMNS[:2] == ("frame", "time_s") and COLUMNS[-1] == "warning"
    contract = [k for k in CONTRACT_KEYS if k not in ("roi", "warnings")]
    assert [c for c in COLUMNS if c in contract] == contract
    assert ("roi_x", "roi_y", "roi_w", "roi_h") == COLUMNS[COLUMNS.index("roi_x"):COLUMNS.index("roi_x") + 4]
    assert "fascicle_angle_raw_deg" in RAW_COLUMNS and len(RAW_COLUMNS) == len(TRACKED_COLUMNS)
    assert len(set(COLUMNS)) == len(COLUMNS)


def test_frame_row_units_and_warnings():
    row = dict(zip(COLUMNS, frame_row(FrameResult(7, 0.28, _m(21.5, warnings=("low quality",)),
                                                  ("extra note",)))))
    assert row["frame"] == "7" and float(row["time_s"]) == 0.28
    assert float(row["fascicle_angle_deg"]) == pytest.approx(21.5)
    assert float(row["pennation_angle_deg"]) == pytest.approx(23.5)
    assert float(row["thickness_mm"]) == pytest.approx(20.0)
    assert row["fascicle_angle_raw_deg"] == row["fascicle_angle_deg"]
    assert (row["roi_x"], row["roi_y"], row["roi_w"], row["roi_h"]) == ("5", "6", "200", "300")
    assert row["fascicles_rise"] == "left" and row["tracked"] == "0"
    assert row["warning"] == "low quality; extra note"
    empty = dict(zip(COLUMNS, frame_row(FrameResult(8, 0.32, None, ("frame 8: unreadable",)))))
    assert all(empty[c] == "" for c in TRACKED_COLUMNS + RAW_COLUMNS + ("quality", "roi_x"))


def _run(n, *, bad=()):
    results, series = [], CineSeries()
    rng = np.random.default_rng(0)
    for k in range(n):
        r = FrameResult(k, k / 30.0, None, ("frame unreadable",)) if k in bad else \
            FrameResult(k, k / 30.0, _m(20.0 + 0.05 * k + rng.normal(0, 0.8)))
        results.append(r)
        series.append(r)
    return results, series


def test_finish_merges_tracked_values_and_replaces_atomically(tmp_path):
    out = tmp_path / "res.csv"
    out.write_text("old contents\n")
    results, series = _run(40, bad={5})
    with CineCsvWriter(out) as w:
        for r in results:
            w.write(r)
        assert out.read_text() == "old contents\n"  # the old file stays until the new one is whole
        w.finish(track_series(series), run_warnings=["the input ended early"])
    assert not part_path(out).exists()
    rows = _rows(out)
    assert len(rows) == 40 and [int(r["frame"]) for r in rows] == list(range(40))
    assert rows[5]["tracked"] == "0" and rows[5]["fascicle_angle_deg"] == ""
    good = [r for r in rows if r["tracked"] == "1"]
    assert len(good) == 39
    truth = np.array([20.0 + 0.05 * int(r["frame"]) for r in good])
    raw = np.array([float(r["fascicle_angle_raw_deg"]) for r in good])
    trk = np.array([float(r["fascicle_angle_deg"]) for r in good])
    assert np.mean(np.abs(trk - truth)) < np.mean(np.abs(raw - truth))
    # pennation stays fascicle - deep in the tracked values
    pen = np.array([float(r["pennation_angle_deg"]) for r in good])
    deep = np.array([float(r["deep_aponeurosis_angle_deg"]) for r in good])
    assert np.allclose(pen, trk - deep, atol=2e-4)
    assert all(float(r["fascicle_angle_sd_deg"]) > 0 for r in good)
    assert rows[-1]["warning"].endswith("the input ended early")


def test_an_exception_keeps_every_finished_frame(tmp_path):
    out = tmp_path / "res.csv"
    results, _ = _run(30)
    with pytest.raises(RuntimeError):
        with CineCsvWriter(out) as w:
            for r in results[:12]:
                w.write(r)
            raise RuntimeError("crash in the middle")
    assert not part_path(out).exists()
    rows = _rows(out)
    assert [int(r["frame"]) for r in rows] == list(range(12))
    assert all(r["tracked"] == "0" and r["fascicle_angle_deg"] == r["fascicle_angle_raw_deg"] for r in rows)


def test_nothing_written_leaves_no_file_when_asked(tmp_path):
    out = tmp_path / "res.csv"
    w = CineCsvWriter(out)
    assert w.abandon(keep_empty=False) is None
    assert not out.exists() and not part_path(out).exists()


def test_a_hard_kill_leaves_the_rows_in_the_part_file(tmp_path):
    out = tmp_path / "res.csv"
    script = textwrap.dedent(f"""
        import math, os, signal
        from pennaview.cine.stream import FrameResult
        from pennaview.cine.table import CineCsvWriter
        w = CineCsvWriter({str(out)!r})
        for k in range(9):
            w.write(FrameResult(k, k / 10, None, ("frame unreadable",)))
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True)
    assert proc.returncode == -9
    assert not out.exists()
    rows = _rows(part_path(out))
    assert [int(r["frame"]) for r in rows] == list(range(9))


def test_mismatched_tracked_length_is_refused(tmp_path):
    results, series = _run(5)
    with CineCsvWriter(tmp_path / "r.csv") as w:
        for r in results[:4]:
            w.write(r)
        with pytest.raises(ValueError, match="rows"):
            w.finish(track_series(series))
