"""Streaming analysis: order kept on two workers, bounded read-ahead, failures as rows, priors."""

from __future__ import annotations

import math
import os
import random
import time
from dataclasses import dataclass

import numpy as np
import pytest

from pennaview.cine.stream import Parallel, analyse_cine
from pennaview.errors import MeasurementError, RoiError
from pennaview.measurement.result import Measurement, Rise
from pennaview.types import Image, Roi


@dataclass(frozen=True)
class _Frame:
    index: int
    time_s: float | None
    image: Image | None
    error: str | None = None


class _Source:
    """A fake frame source: frame k's pixels all equal k / 1000, so results reveal their frame."""

    kind = "fake"
    frame_rate_hz = 25.0
    mm_per_px = 0.2

    def __init__(self, n, *, broken=(), shape=(40, 50), n_frames="same"):
        self.n, self.broken, self.shape = n, set(broken), shape
        self.n_frames = n if n_frames == "same" else n_frames
        self.pulled = 0
        self.closed = False

    def __iter__(self):
        for k in range(self.n):
            self.pulled += 1
            if k in self.broken:
                yield _Frame(k, k / 25.0, None, f"frame_{k}.png: truncated file")
            else:
                px = np.full(self.shape, k / 1000.0, np.float32)
                yield _Frame(k, k / 25.0, Image(px, mm_per_px=0.2))

    def __exit__(self, *exc):
        self.closed = True


def _frame_of(pixels, roi):
    return int(round(float(pixels[roi.y, roi.x]) * 1000))


def fake_measure(pixels, *, roi=None, mm_per_px=None, prior=None, params=None, rise=None, rise_source="given"):
    """Angle = frame number (deg); the prior's angle is reported in a warning; random delays."""
    k = _frame_of(pixels, roi)
    time.sleep(random.random() * 0.004)  # scramble completion order across workers
    if k % 7 == 3:
        raise MeasurementError(f"no fascicles in frame {k}")
    if k % 11 == 5:
        raise IndexError("a bug in the measurement")
    note = "prior=none" if prior is None else f"prior={math.degrees(prior.fascicle_angle_rad):.0f}"
    return Measurement(roi, Rise.RIGHT, math.radians(k), None, None, None, None, 0.9,
                       mm_per_px=mm_per_px, warnings=(note,))


def unmeasurable_until_4(pixels, *, roi=None, mm_per_px=None, prior=None, params=None, rise=None, rise_source="given"):
    k = _frame_of(pixels, roi)
    angle = None if k < 4 else math.radians(10 + k)
    return Measurement(roi, Rise.RIGHT, angle, None, None, None, None, 0.0 if angle is None else 0.8,
                       warnings=("prior=none" if prior is None else f"prior={k}:{prior.roi.as_text()}",))


@pytest.mark.parametrize("parallel", [Parallel.PROCESSES, Parallel.THREADS])
def test_order_kept_and_failures_become_rows(parallel):
    src = _Source(60, broken={0, 17, 18, 40})
    with analyse_cine(src, roi=Roi(2, 3, 30, 30), workers=2, parallel=parallel, chunk_frames=3,
                      measure_fn=fake_measure) as run:
        results = list(run)
    assert [r.index for r in results] == list(range(60))
    assert [r.time_s for r in results] == pytest.approx([k / 25.0 for k in range(60)])
    for r in results:
        k = r.index
        if k in {0, 17, 18, 40}:
            assert r.measurement is None and "truncated file" in r.warnings[0]
        elif k % 7 == 3:
            assert r.measurement is None and "no fascicles" in r.warnings[0]
        elif k % 11 == 5:
            assert r.measurement is None and "IndexError" in r.warnings[0]
        else:
            assert math.degrees(r.measurement.fascicle_angle_rad) == pytest.approx(k)
            assert r.measurement.roi == Roi(2, 3, 30, 30)
            assert r.measurement.mm_per_px == 0.2
    # frame 0 is unreadable, so frame 1 is the reference: measured alone, then the prior of all
    assert results[1].measurement.warnings == ("prior=none",)
    assert all(r.measurement.warnings == ("prior=1",) for r in results[2:] if r.measurement)


def test_read_ahead_is_bounded():
    src = _Source(200)

    class Counting:
        kind, frame_rate_hz, mm_per_px, n_frames = "fake", 25.0, None, 200

        def __iter__(self):
            return iter(src)

    ahead = []
    with analyse_cine(Counting(), roi=Roi(0, 0, 20, 20), workers=2, chunk_frames=4, max_in_flight=3,
                      measure_fn=fake_measure) as run:
        for done, _ in enumerate(run, start=1):
            ahead.append(src.pulled - done)
    assert done == 200
    # at most max_in_flight chunks queued plus the chunk being filled
    assert max(ahead) <= 3 * 4 + 4


def test_stopping_early_releases_the_pool_and_the_source():
    src = _Source(100)
    run = analyse_cine(src, roi=Roi(0, 0, 20, 20), workers=2, measure_fn=fake_measure)
    first = [next(run) for _ in range(5)]
    run.close()
    assert [r.index for r in first] == [0, 1, 2, 3, 4]
    assert run._executor is None
    assert src.pulled < 100
    assert not src.closed  # a source given open is the caller's to close


def test_reference_is_the_first_measurable_frame():
    with analyse_cine(_Source(12), roi=Roi(1, 1, 20, 20), workers=1, measure_fn=unmeasurable_until_4) as run:
        results = list(run)
    notes = [r.measurement.warnings[0] for r in results]
    assert notes[:5] == ["prior=none"] * 5  # frames 0..3 unusable, frame 4 is the reference
    assert notes[5:] == [f"prior={k}:1,1,20,20" for k in range(5, 12)]


def test_field_found_on_the_first_frame_and_kept():
    from pennaview.phantom import phantom_frames

    frames = [f.pixels for f in phantom_frames([20.0, 21.0, 22.0], shape=(240, 280), thickness_px=120, seed=2)]
    # black margins and a bright UI strip around the image, as a scanner screen has
    screen = []
    for px in frames:
        s = np.zeros((300, 360), np.float32)
        s[30:270, 40:320] = px
        s[5:15, 5:120] = 1.0
        screen.append(s)

    class Src:
        kind, frame_rate_hz, mm_per_px, n_frames = "fake", 10.0, None, 3

        def __iter__(self):
            return (_Frame(k, k / 10.0, Image(p)) for k, p in enumerate(screen))

    with analyse_cine(Src(), workers=1) as run:
        results = list(run)
    rois = {r.measurement.roi for r in results}
    assert len(rois) == 1 and run.roi in rois
    r = run.roi
    assert r.x >= 35 and r.y >= 25 and r.x + r.w <= 325 and r.y + r.h <= 275
    for res, truth in zip(results, (20.0, 21.0, 22.0)):
        assert math.degrees(res.measurement.fascicle_angle_rad) == pytest.approx(truth, abs=1.5)


def test_the_default_measurement_skips_the_overlay_segments_and_nothing_else():
    from pennaview.measurement import measure
    from pennaview.phantom import phantom_frames

    frames = [f.pixels for f in phantom_frames([20.0, 22.0], shape=(240, 280), thickness_px=120, seed=4)]

    class Src:
        kind, frame_rate_hz, mm_per_px, n_frames = "fake", 10.0, 0.1, 2

        def __iter__(self):
            return (_Frame(k, k / 10.0, Image(p)) for k, p in enumerate(frames))

    with analyse_cine(Src(), roi=Roi(0, 0, 280, 240), workers=1) as run:
        results = list(run)
    full = measure(frames[0], roi=Roi(0, 0, 280, 240), mm_per_px=0.1, scale_source="file")  # the source's
    assert len(full.segments_px) > 0  # a full measurement of this frame finds segments
    ref = results[0].measurement
    assert ref.segments_px.shape == (0, 4) and results[1].measurement.segments_px.shape == (0, 4)
    # every value the same without them; the reference frame's direction is the loop's
    assert ref.rise_source == "loop" and full.rise_source == "detected"
    assert dict(ref.to_dict(), rise_source="detected") == full.to_dict()


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="workers"):
        analyse_cine(_Source(2), workers=0)
    with pytest.raises(ValueError, match="fps_hz"):
        analyse_cine(_Source(2), fps_hz=-1)
    run = analyse_cine(_Source(2), roi=Roi(30, 30, 40, 40), workers=1, measure_fn=fake_measure)
    with pytest.raises(RoiError, match="outside"):
        next(run)
    run.close()


def test_a_read_error_ending_the_source_is_a_run_warning():
    class Failing:
        kind, frame_rate_hz, mm_per_px, n_frames = "fake", 25.0, None, 10

        def __iter__(self):
            yield from iter(_Source(4))
            raise OSError("device unplugged")

    with analyse_cine(Failing(), roi=Roi(0, 0, 20, 20), workers=2, measure_fn=fake_measure) as run:
        results = list(run)
    assert [r.index for r in results] == [0, 1, 2, 3]
    assert any("device unplugged" in w and "after frame 3" in w for w in run.warnings)


_PARENT = os.getpid()


def dies_in_a_worker(pixels, *, roi=None, mm_per_px=None, prior=None, params=None, rise=None, rise_source="given"):
    k = _frame_of(pixels, roi)
    if k == 10 and os.getpid() != _PARENT:
        os._exit(3)  # a crash in native code, or the kernel's OOM killer
    return Measurement(roi, Rise.RIGHT, math.radians(k), None, None, None, None, 0.9)


def test_a_dead_worker_costs_only_its_frames():
    with analyse_cine(_Source(40), roi=Roi(0, 0, 20, 20), workers=2, chunk_frames=2,
                      measure_fn=dies_in_a_worker) as run:
        results = list(run)
    assert [r.index for r in results] == list(range(40))
    lost = [r.index for r in results if r.measurement is None]
    assert 10 in lost and len(lost) <= 2 * 2 * 3  # the chunks in flight at most
    assert all(math.degrees(r.measurement.fascicle_angle_rad) == pytest.approx(r.index)
               for r in results if r.measurement is not None)
    assert any("worker process stopped" in w for w in run.warnings)


@pytest.mark.skipif(not os.path.isdir("/dev/shm"), reason="needs /dev/shm to look at")
def test_shared_memory_is_released():
    with analyse_cine(_Source(30), roi=Roi(0, 0, 20, 20), workers=2, measure_fn=fake_measure) as run:
        results = [next(run) for _ in range(10)]
        name = run._slots.shm.name.lstrip("/")
        assert os.path.exists(f"/dev/shm/{name}")  # frames travel through it
        results += list(run)
    assert len(results) == 30
    assert not os.path.exists(f"/dev/shm/{name}")


def test_a_region_reaching_beyond_the_field_is_warned_once_for_the_loop():
    """As `pennaview angle` warns of a still: a region drawn over the scanner's screen is told
    once, from the loop's first frame; one inside the field is not."""
    rng = np.random.default_rng(5)
    screen = np.full((300, 400), 0.15, np.float32)
    screen[40:280, 60:360] = np.clip(rng.rayleigh(0.25, (240, 300)), 0, 1)
    stack = np.stack([screen] * 3)
    for roi, warned in ((Roi(0, 0, 300, 250), True), (Roi(80, 60, 250, 200), False)):
        with analyse_cine(stack, fps_hz=10.0, roi=roi, workers=1, parallel="threads") as run:
            list(run)
        told = [w for w in run.warnings if w.startswith("the region reaches beyond the ultrasound image")]
        assert len(told) == (1 if warned else 0), run.warnings
