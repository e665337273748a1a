"""``write_cine_csv``: a loop into its CSV, finished atomically, the rows kept when a run stops."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pytest

from pennaview.cine import write_cine_csv
from pennaview.cine.table import COLUMNS, part_path
from pennaview.errors import ImageReadError, MeasurementError, RoiError
from pennaview.io.frames import Frame
from pennaview.measurement import measure
from pennaview.phantom import phantom_frames
from pennaview.types import Image, Roi

ANGLES = [18.0 + 0.5 * k for k in range(8)]
SHAPE = (240, 280)


class _Loop:
    """An open frame source of phantom frames; it can fail to read a frame, or break off."""

    kind = "phantom"
    frame_rate_hz = 25.0
    mm_per_px = 0.1

    def __init__(self, pixels, *, unreadable=(), fail_after=None, exc: Exception | None = None):
        self.pixels, self.unreadable, self.fail_after = pixels, set(unreadable), fail_after
        self.exc = exc if exc is not None else RuntimeError("disk gone")
        self.n_frames = len(pixels)

    def __iter__(self):
        for k, px in enumerate(self.pixels):
            if k == self.fail_after:
                raise self.exc
            if k in self.unreadable:
                yield Frame(k, k / 25.0, None, f"frame_{k}.png: truncated file")
            else:
                yield Frame(k, k / 25.0, Image(px, mm_per_px=0.1))


@pytest.fixture(scope="module")
def pixels():
    return [p.pixels for p in phantom_frames(ANGLES, shape=SHAPE, thickness_px=120, seed=4)]


def _rows(path: Path) -> list[dict]:
    reader = csv.DictReader(io.StringIO(path.read_text(encoding="utf-8")))
    assert tuple(reader.fieldnames) == COLUMNS
    return list(reader)


def _col(rows, name) -> np.ndarray:
    return np.array([float(r[name]) if r[name] else np.nan for r in rows])


class _Recorder:
    """A CineProgress that notes every call and, at each, what ``out`` and ``out.part`` hold."""

    def __init__(self, out: Path, *, raise_at: int | None = None, exc: BaseException | None = None):
        self.out, self.raise_at, self.exc = out, raise_at, exc
        self.calls: list[tuple] = []

    def _seen(self) -> tuple[str | None, int | None]:
        part = part_path(self.out)
        old = self.out.read_text() if self.out.exists() else None
        return old, (part.read_text().count("\n") - 1 if part.exists() else None)

    def start(self, n_frames):
        self.calls.append(("start", n_frames, *self._seen()))

    def step(self, result):
        self.calls.append(("step", result.index, *self._seen()))
        if result.index == self.raise_at:
            raise self.exc

    def done(self):
        self.calls.append(("done", None, *self._seen()))


def _stops():
    seen = []
    return seen, lambda kept, rows, exc: seen.append((kept, rows, exc))


def test_every_frame_is_a_row_with_tracked_values(tmp_path, pixels):
    out = tmp_path / "res.csv"
    done = write_cine_csv(_Loop(pixels), out, workers=1)
    rows = _rows(out)
    assert done.path == out and done.rows == len(rows) == 8 and len(done.series) == 8
    assert [int(r["frame"]) for r in rows] == list(range(8))
    assert _col(rows, "time_s") == pytest.approx([k / 25 for k in range(8)])
    assert all(r["tracked"] == "1" and r["warning"] == "" for r in rows)
    assert done.warnings == () and done.frames_without_fascicle_angle == 0
    # the tracked values in the file are the returned ones, rounded as the CSV rounds them
    assert _col(rows, "fascicle_angle_deg") == pytest.approx(np.round(done.tracked.fascicle_angle_deg, 4), abs=1e-9)
    assert np.mean(np.abs(_col(rows, "fascicle_angle_deg") - ANGLES)) < 1.0
    assert _col(rows, "thickness_mm") == pytest.approx(_col(rows, "thickness_px") * 0.1, abs=2e-3)
    assert not part_path(out).exists()


def test_without_tracking_the_raw_values_stay(tmp_path, pixels):
    out = tmp_path / "res.csv"
    done = write_cine_csv(_Loop(pixels[:5]), out, workers=1, track=False)
    rows = _rows(out)
    assert done.tracked is None and len(rows) == 5
    assert all(r["tracked"] == "0" and r["fascicle_angle_deg"] == r["fascicle_angle_raw_deg"] != "" for r in rows)


def test_out_is_replaced_in_one_step_only_when_complete(tmp_path, pixels):
    out = tmp_path / "res.csv"
    out.write_text("an earlier result\n")
    rec = _Recorder(out)
    write_cine_csv(_Loop(pixels[:6]), out, workers=2, progress=rec)
    kinds = [c[0] for c in rec.calls]
    assert kinds == ["start"] + ["step"] * 6 + ["done"]
    assert rec.calls[0][1] == 6  # the frames the source announces
    # while the run goes, `out` keeps the earlier result and the rows stream to out.part
    assert all(old == "an earlier result\n" for _, _, old, _ in rec.calls)
    assert [n for kind, _, _, n in rec.calls if kind == "step"] == [1, 2, 3, 4, 5, 6]
    assert len(_rows(out)) == 6 and all(r["tracked"] == "1" for r in _rows(out))
    assert not part_path(out).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res.csv"]  # no temporary left


@pytest.mark.parametrize(
    "how", ["source raises", "interrupt in the loop", "interrupt, two processes"],
)
def test_a_run_that_stops_keeps_the_rows_done_so_far(tmp_path, pixels, how):
    out = tmp_path / "res.csv"
    out.write_text("an earlier result\n")
    stops, on_stop = _stops()
    if how == "source raises":
        src, rec, workers, kind = _Loop(pixels, fail_after=5), _Recorder(out), 1, RuntimeError
    else:
        src, workers, kind = _Loop(pixels), 1 if how == "interrupt in the loop" else 2, KeyboardInterrupt
        rec = _Recorder(out, raise_at=3, exc=KeyboardInterrupt())
    with pytest.raises(kind):
        write_cine_csv(src, out, workers=workers, progress=rec, on_stop=on_stop)
    n = 5 if how == "source raises" else 4
    rows = _rows(out)
    assert [int(r["frame"]) for r in rows] == list(range(n))
    # raw values in the angle fields, every one measured
    assert all(r["tracked"] == "0" and r["fascicle_angle_deg"] == r["fascicle_angle_raw_deg"] != "" for r in rows)
    assert not part_path(out).exists()
    assert len(stops) == 1 and stops[0][:2] == (out, n) and isinstance(stops[0][2], kind)
    assert [c[0] for c in rec.calls].count("done") == 1


def test_a_run_that_stops_before_its_first_frame_leaves_out_as_it_was(tmp_path, pixels):
    out = tmp_path / "res.csv"
    out.write_text("an earlier result\n")
    stops, on_stop = _stops()
    with pytest.raises(RoiError, match="outside"):
        write_cine_csv(_Loop(pixels[:3]), out, roi=Roi(100, 100, 400, 400), workers=1, on_stop=on_stop)
    assert out.read_text() == "an earlier result\n" and not part_path(out).exists()
    assert len(stops) == 1 and stops[0][:2] == (None, 0)


def test_an_input_that_cannot_be_opened_touches_nothing(tmp_path):
    out = tmp_path / "res.csv"
    stops, on_stop = _stops()
    with pytest.raises(ImageReadError):
        write_cine_csv(tmp_path / "missing.avi", out, on_stop=on_stop)
    assert list(tmp_path.iterdir()) == [] and stops == []


def measure_but_frame_2(pixels, *, roi, **kw):
    """The real measurement, except on the frame marked -2 at the region's corner: it fails."""
    if math.isclose(float(pixels[roi.y, roi.x]), -2.0):
        raise MeasurementError("no fascicles found")
    return measure(pixels, roi=roi, **kw)


def test_frames_that_fail_become_rows_with_a_warning(tmp_path, pixels):
    marked = [p.copy() for p in pixels[:7]]
    marked[2][10, 10] = -2.0  # the failing frame only, so the mark changes no measurement
    out = tmp_path / "res.csv"
    stops, on_stop = _stops()
    done = write_cine_csv(_Loop(marked, unreadable={5}), out, roi=Roi(10, 10, 260, 220), workers=2,
                          measure_fn=measure_but_frame_2, on_stop=on_stop)
    rows = _rows(out)
    assert len(rows) == 7 and stops == []
    assert "frame 2 could not be measured: no fascicles found" == rows[2]["warning"]
    assert "frame_5.png: truncated file" in rows[5]["warning"]
    for k in (2, 5):
        assert rows[k]["fascicle_angle_deg"] == rows[k]["fascicle_angle_raw_deg"] == "" and rows[k]["tracked"] == "0"
    others = [r for k, r in enumerate(rows) if k not in (2, 5)]
    assert all(r["fascicle_angle_deg"] and r["tracked"] == "1" for r in others)
    assert done.frames_without_fascicle_angle == 2


def test_a_source_that_breaks_off_ends_with_a_run_warning(tmp_path, pixels):
    out = tmp_path / "res.csv"
    done = write_cine_csv(_Loop(pixels, fail_after=6, exc=OSError("read error")), out, workers=1)
    rows = _rows(out)
    assert len(rows) == 6 and done.warnings == ("the input could not be read after frame 5: read error",)
    assert rows[-1]["warning"] == done.warnings[0] and all(r["warning"] == "" for r in rows[:-1])


def test_a_source_without_frames_gives_the_header_only(tmp_path):
    out = tmp_path / "res.csv"
    done = write_cine_csv(_Loop([]), out, workers=1)
    assert done.rows == 0 and done.tracked is None
    assert out.read_text() == ",".join(COLUMNS) + "\n"


def test_a_failure_while_tracking_keeps_the_rows_and_ends_the_progress_once(tmp_path, pixels, monkeypatch):
    import pennaview.cine.run as run_module

    def broken(series, **kw):
        raise FloatingPointError("tracking diverged")

    monkeypatch.setattr(run_module, "track_series", broken)
    out = tmp_path / "res.csv"
    rec, (stops, on_stop) = _Recorder(out), _stops()
    with pytest.raises(FloatingPointError):
        write_cine_csv(_Loop(pixels[:4]), out, workers=1, progress=rec, on_stop=on_stop)
    assert [c[0] for c in rec.calls] == ["start"] + ["step"] * 4 + ["done"]
    assert len(_rows(out)) == 4 and all(r["tracked"] == "0" for r in _rows(out))
    assert stops[0][:2] == (out, 4)
