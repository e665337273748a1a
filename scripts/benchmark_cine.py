"""Benchmark ``pennaview cine``: speed, memory, and accuracy on phantom and real loops.

Prints:

1. end-to-end frames per second (start-up included: ``python -m pennaview cine ...`` in a
   subprocess, timed by the wall clock) on a 600-frame 480x560 phantom loop written as an MJPG
   AVI, for processes and threads and 1 or 2 workers;
2. peak memory of the whole process tree (sum of PSS of the CLI and its workers, sampled from
   /proc, plus the largest single RSS) for a 10,000-frame loop;
3. on the phantom loop (known angle trajectory): mean per-frame fascicle-angle error, raw
   (single-frame) against tracked;
4. on the real ``vl-ge-logiq`` series (each subject and leg, frames ``step_025`` .. ``step_425``,
   labels in ``../shared/data/us-labelled/labels.csv``): mean absolute difference from the
   observers' mean, raw against tracked.

5. end to end on an mp4 of a real recording's size (1148x624 at 61 Hz, a 718x568 region);
6. phantom contractions 12 -> 50 -> 12 deg at 30, 60 and 150 Hz, both directions, fast (20 deg
   in 0.3 s on average) and slow: direction changes, tracked error, lag at the peak;
7. loops made from every real labelled image of ``../shared/data``, steepened frame by frame (a
   line at alpha turns to atan(s tan alpha), s 1 -> 2.2): direction changes, wrong directions,
   second passes, and how closely the tracked angle follows atan(s tan a0).

Usage: ``.venv/bin/python scripts/benchmark_cine.py [--skip-long] [--skip-real] [--skip-sweeps]
[--stretch-step N] [--work-dir DIR]``
(``--work-dir`` keeps the generated loops for the next run; the speed figures are only as good
as the machine is idle: the load average is printed beside them.)
"""

from __future__ import annotations

import argparse
import csv
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np

from pennaview.phantom import phantom_frames

REPO = Path(__file__).resolve().parents[1]
LABELLED = REPO.parent / "shared" / "data" / "us-labelled"
PY = sys.executable


def trajectory(n: int, fps: float) -> np.ndarray:
    """A contraction-like fascicle-angle trajectory: 16 -> 26 deg and back, twice, with a hold."""
    t = np.arange(n) / fps
    period = n / fps / 2.0
    return 21.0 - 5.0 * np.cos(2 * np.pi * t / period)


def write_loop(path: Path, n: int, *, fps: float = 30.0, shape=(480, 560), cycle: int | None = None) -> np.ndarray:
    """Write an MJPG AVI of ``n`` phantom frames; with ``cycle``, repeat the first ``cycle`` frames."""
    angles = trajectory(cycle or n, fps)
    h, w = shape
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (w, h))
    frames = []
    for ph in phantom_frames(list(angles), shape=shape, seed=7):
        f = cv2.cvtColor(np.clip(ph.pixels * 255 + 0.5, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
        if cycle:
            frames.append(f)
        vw.write(f)
    for k in range(len(angles), n):
        vw.write(frames[k % cycle])
    vw.release()
    return np.resize(angles, n)


def _tree_pss_kb(pid: int) -> tuple[int, int]:
    """Sum of PSS over ``pid`` and its descendants, and the largest RSS, in kB."""
    pids, stack = [], [pid]
    while stack:
        p = stack.pop()
        pids.append(p)
        try:
            for task in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{task}/children") as f:
                    stack.extend(int(c) for c in f.read().split())
        except OSError:
            continue
    pss = rss = 0
    for p in pids:
        try:
            with open(f"/proc/{p}/smaps_rollup") as f:
                for line in f:
                    if line.startswith("Pss:"):
                        pss += int(line.split()[1])
                    elif line.startswith("Rss:"):
                        rss = max(rss, int(line.split()[1]))
        except OSError:
            pass
    return pss, rss


def run_cli(args: list[str], *, sample_memory: bool = False) -> tuple[float, int, int, float]:
    """Run the CLI; return wall seconds, peak tree PSS (kB), peak single RSS (kB), CPU seconds.

    The CPU seconds are those of the CLI and its workers (all waited-for descendants).
    """
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.Popen([PY, "-m", "pennaview", "cine", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    peak = [0, 0]

    def sample():
        while proc.poll() is None:
            pss, rss = _tree_pss_kb(proc.pid)
            peak[0], peak[1] = max(peak[0], pss), max(peak[1], rss)
            time.sleep(0.2)

    th = threading.Thread(target=sample, daemon=True) if sample_memory else None
    if th:
        th.start()
    _, err = proc.communicate()
    el = time.perf_counter() - t0
    if th:
        th.join()
    if proc.returncode != 0:
        raise SystemExit(f"pennaview cine failed ({proc.returncode}): {err.decode()[-2000:]}")
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)
    return el, peak[0], peak[1], cpu


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def col(rows, name) -> np.ndarray:
    return np.array([float(r[name]) if r[name] else np.nan for r in rows])


def speed(tmp: Path, n: int) -> tuple[Path, np.ndarray]:
    avi = tmp / f"loop{n}.avi"
    t = time.perf_counter()
    if avi.is_file():  # kept from an earlier run with --work-dir (the trajectory is fixed)
        truth = trajectory(n, 30.0)
        print(f"[setup] reusing {avi}")
    else:
        truth = write_loop(avi, n)
        print(f"[setup] wrote {n}-frame 480x560 MJPG AVI in {time.perf_counter() - t:.1f} s")
    print(f"\n== speed: {n} frames 480x560, end to end (python -m pennaview cine, start-up included)")
    print(f"   cores: {os.cpu_count()}, load average before: {os.getloadavg()[0]:.2f}")
    for parallel, workers in (("processes", 2), ("threads", 2), ("processes", 1)):
        out = tmp / f"res_{parallel}_{workers}.csv"
        load = os.getloadavg()[0]
        el, _, _, cpu = run_cli([str(avi), "--out", str(out), "--quiet", "--workers", str(workers),
                                 "--parallel", parallel])
        rows = read_csv(out)
        assert len(rows) == n
        # With other jobs on the machine the wall clock under-states the speed; the CPU time
        # used, spread over `workers` cores, bounds what the same run gets on idle cores.
        print(f"   {parallel:9s} workers={workers}: {el:6.2f} s  {n / el:6.1f} frames/s wall clock; "
              f"CPU {cpu:5.2f} s = {cpu / n * 1e3:4.1f} ms/frame -> at most "
              f"{n / (cpu / max(workers, 1)):5.1f} frames/s on {workers} free core(s) "
              f"(load before {load:.1f})")
    t = time.perf_counter()
    subprocess.run([PY, "-c", "import pennaview.cli"], check=True)
    print(f"   (start-up alone: python -c 'import pennaview.cli' takes {time.perf_counter() - t:.2f} s)")
    return tmp / "res_processes_2.csv", truth


def phantom_accuracy(res: Path, truth: np.ndarray) -> None:
    rows = read_csv(res)
    raw, trk = col(rows, "fascicle_angle_raw_deg"), col(rows, "fascicle_angle_deg")
    ok = np.isfinite(raw)
    print("\n== phantom loop, known trajectory 16..26 deg (600 frames, MJPG)")
    print(f"   frames measured: {ok.sum()}/{len(rows)}")
    print(f"   mean |error| raw     : {np.mean(np.abs(raw[ok] - truth[ok])):.3f} deg "
          f"(max {np.max(np.abs(raw[ok] - truth[ok])):.2f})")
    print(f"   mean |error| tracked : {np.mean(np.abs(trk[ok] - truth[ok])):.3f} deg "
          f"(max {np.max(np.abs(trk[ok] - truth[ok])):.2f})")


def memory(tmp: Path, n: int) -> None:
    avi = tmp / f"long{n}.avi"
    t = time.perf_counter()
    if not avi.is_file():
        write_loop(avi, n, cycle=300)
        print(f"\n[setup] wrote {n}-frame 480x560 AVI (300 distinct frames repeated) in "
              f"{time.perf_counter() - t:.1f} s")
    out = tmp / "res_long.csv"
    el, pss, rss, _ = run_cli([str(avi), "--out", str(out), "--quiet", "--workers", "2"], sample_memory=True)
    rows = read_csv(out)
    print(f"\n== memory: {n} frames: {len(rows)} rows in {el:.1f} s ({n / el:.1f} frames/s)")
    print(f"   peak memory of the process tree (sum of PSS): {pss / 1024:.0f} MB; "
          f"largest single process RSS: {rss / 1024:.0f} MB")


def real_series() -> None:
    from pennaview.cine.run import write_cine_csv

    labels = LABELLED / "labels.csv"
    if not labels.is_file():
        print("\n== real series: ../shared/data/us-labelled not found, skipped")
        return
    groups: dict[tuple[str, str], list[tuple[int, dict]]] = defaultdict(list)
    with open(labels, newline="") as f:
        for row in csv.DictReader(f):
            if row["set"] != "vl-ge-logiq":
                continue
            name = Path(row["path"]).stem  # S1_L20_step_025
            subj, leg, _, step = name.split("_")
            groups[(subj, leg)].append((int(step), row))
    raw_err, trk_err, per = [], [], []
    for (subj, leg), items in sorted(groups.items()):
        items.sort(key=lambda x: x[0])
        with tempfile.TemporaryDirectory() as d:
            for k, (step, row) in enumerate(items):
                os.symlink(LABELLED / row["path"], Path(d) / f"frame_{k:02d}.png")
            roi = items[0][1]["roi"] or None
            # sampled every 50 steps of the recording: evenly spaced in time
            done = write_cine_csv(d, Path(d) / "r.csv", fps_hz=1.0, roi=roi, workers=1)
            series, tracked = done.series, done.tracked
        raw = np.degrees(series.values["fascicle_angle_rad"])
        # frames 50 steps apart are too far apart in time to track: the CSV keeps them as measured
        trk = tracked.fascicle_angle_deg if tracked is not None else raw
        obs = np.array([float(r["alpha_mean"]) for _, r in items])
        ok = np.isfinite(raw)
        e_raw, e_trk = np.abs(raw[ok] - obs[ok]), np.abs(trk[ok] - obs[ok])
        raw_err.extend(e_raw)
        trk_err.extend(e_trk)
        per.append((f"{subj}_{leg}", len(items), int(ok.sum()), e_raw.mean(), e_trk.mean()))
    print("\n== real vl-ge-logiq series (9 frames each), fascicle angle vs the observers' mean")
    for name, n, m, a, b in per:
        print(f"   {name:8s} frames {m}/{n}  MAE raw {a:5.2f}  in the CSV {b:5.2f} deg")
    print(f"   all {len(raw_err)} frames of {len(per)} series: MAE raw {np.mean(raw_err):.2f} deg, "
          f"in the CSV {np.mean(trk_err):.2f} deg (observers among themselves: 1.69 deg)")


def _in_process(images, fps: float, **kw):
    """``write_cine_csv`` on frames held in a list (both passes, tracking): the rows, and the run."""
    from pennaview.cine.run import write_cine_csv
    from pennaview.io.frames import Frame
    from pennaview.types import Image

    loop = [Frame(k, k / fps, Image(np.asarray(p, np.float32))) for k, p in enumerate(images)]
    with tempfile.TemporaryDirectory() as d:
        done = write_cine_csv(loop, Path(d) / "r.csv", **kw)
        return read_csv(done.path), done


def sweeps() -> None:
    """Phantom contractions 12 -> 50 -> 12 deg at 30, 60 and 150 Hz, both directions, fast and slow."""
    from pennaview.measurement.result import Rise
    from pennaview.phantom import lag_frames, sweep_angles

    print("\n== phantom contractions 12 -> 50 -> 12 deg (240x280, noise 0.5): fast = 20 deg in 0.3 s "
          "on average (sweep 1.14 s), slow = sweep 4 s")
    print("   fps  sweep  rise   frames  direction changes  MAE raw  MAE tracked  max tracked  lag (frames)  peak error")
    for fps in (30.0, 60.0, 150.0):
        for sweep_s, speed_name in ((1.14, "fast"), (4.0, "slow")):
            for rise in (Rise.RIGHT, Rise.LEFT):
                truth = sweep_angles(fps, sweep_s)
                imgs = [p.pixels for p in phantom_frames(list(truth), shape=(240, 280), thickness_px=120,
                                                         noise=0.5, seed=3, rise=rise)]
                rows, _ = _in_process(imgs, fps, workers=2)
                raw, trk = col(rows, "fascicle_angle_raw_deg"), col(rows, "fascicle_angle_deg")
                changes = sum(1 for r in rows if r["fascicles_rise"] != rise.value)
                peak = int(np.argmax(truth))
                print(f"   {fps:4.0f}  {speed_name:5s} {rise.value:5s}  {len(rows):6d}  {changes:17d}  "
                      f"{np.nanmean(np.abs(raw - truth)):7.3f}  {np.nanmean(np.abs(trk - truth)):11.3f}  "
                      f"{np.nanmax(np.abs(trk - truth)):11.2f}  {lag_frames(trk, truth):+12.2f}  "
                      f"{trk[peak] - truth[peak]:+10.2f}")


def _stretched_one(item):
    from pennaview.phantom import stretched_loop

    name, path, roi_text, rise, n = item
    import realdata

    pixels = realdata.read_grey(path)
    roi = realdata.labelled_roi({"roi": roi_text}, pixels.shape)
    frames, region, s = stretched_loop(pixels, roi, n)
    rows, done = _in_process(frames, 30.0, roi=region, workers=1)
    raw, trk = np.radians(col(rows, "fascicle_angle_raw_deg")), col(rows, "fascicle_angle_deg")
    a0 = np.nanmedian(np.arctan(np.tan(raw) / s))
    err = np.nanmean(np.abs(trk - np.degrees(np.arctan(s * np.tan(a0))))) if np.isfinite(a0) else np.nan
    rises = {r["fascicles_rise"] for r in rows}
    return name, len(rises) > 1, bool(rise) and rises != {rise}, err, done.direction.revised


def stretched_real(step: int, n_frames: int = 24) -> None:
    """Loops made from every ``step``-th real labelled image, steepened frame by frame (s 1 -> 2.2)."""
    import multiprocessing

    import realdata

    items = []
    if realdata.LABELLED_DIR.is_dir():
        items += [(r["set"], realdata.LABELLED_DIR / r["path"], r["roi"], r["fascicles_rise"], n_frames)
                  for r in realdata.load_labels(realdata.LABELLED_DIR)]
    if realdata.MASKS_DIR.is_dir():
        items += [(r["group"], realdata.MASKS_DIR / r["path"], r["roi"], r["fascicles_rise"], n_frames)
                  for r in realdata.load_masks(realdata.MASKS_DIR) if r["fascicle_angle_deg"].strip()]
    items = items[::step]
    if not items:
        print("\n== steepened real loops: ../shared/data not found, skipped")
        return
    with multiprocessing.get_context("fork").Pool(2) as pool:
        res = pool.map(_stretched_one, items, chunksize=4)
    print(f"\n== real images steepened frame by frame ({n_frames} frames at 30 Hz, a line at alpha turns to "
          f"atan(s tan alpha), s 1 -> 2.2; every {step}th labelled image)")
    print("   set           loops  direction changes  wrong direction  second passes  "
          "tracked MAE vs atan(s tan a0)  loops within 1.5")
    by = defaultdict(list)
    for r in res:
        by[r[0]].append(r)
    for name in (*realdata.LABELLED_SETS, *realdata.MASK_GROUPS):
        rs = by.get(name, [])
        if not rs:
            continue
        err = np.array([r[3] for r in rs])
        print(f"   {name:12s}  {len(rs):5d}  {sum(r[1] for r in rs):17d}  {sum(r[2] for r in rs):15d}  "
              f"{sum(r[4] for r in rs):13d}  {np.nanmean(err):29.2f}  {np.mean(err <= 1.5):15.0%}")


def real_size_speed(tmp: Path, n: int = 300, runs: int = 3) -> None:
    """End to end on an mp4 the size of a Telemed recording (1148x624), with a 718x568 region."""
    mp4 = tmp / "telemed_size.mp4"
    if not mp4.is_file():
        vw = cv2.VideoWriter(str(mp4), cv2.VideoWriter_fourcc(*"mp4v"), 61.0, (1148, 624))
        angles = 21.0 - 5.0 * np.cos(2 * np.pi * np.arange(n) / 120.0)
        for ph in phantom_frames(list(angles), shape=(568, 718), thickness_px=330, seed=4):
            frame = np.zeros((624, 1148), np.uint8)
            frame[28:596, 215:933] = np.clip(ph.pixels * 255 + 0.5, 0, 255).astype(np.uint8)
            vw.write(cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
        vw.release()
    print(f"\n== speed at a real recording's size: {n} frames 1148x624 mp4 (61 Hz), region 718x568, end to end")
    rates = []
    for _ in range(runs):
        out = tmp / "res_telemed_size.csv"
        el, _, _, cpu = run_cli([str(mp4), "--roi", "215,28,718,568", "--out", str(out), "--quiet"])
        assert len(read_csv(out)) == n
        rates.append(n / el)
        print(f"   {el:6.2f} s  {n / el:6.1f} frames/s wall clock (CPU {cpu / n * 1e3:4.1f} ms/frame, "
              f"load before {os.getloadavg()[0]:.1f})")
    print(f"   median {np.median(rates):.1f} frames/s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--frames-long", type=int, default=10_000)
    ap.add_argument("--skip-long", action="store_true", help="skip the long-loop memory run")
    ap.add_argument("--skip-real", action="store_true")
    ap.add_argument("--work-dir", type=Path, help="keep the generated loops here and reuse them")
    ap.add_argument("--skip-sweeps", action="store_true", help="skip the phantom contractions")
    ap.add_argument("--stretch-step", type=int, default=1,
                    help="steepened real loops from every N-th labelled image (0: skip)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-cine-") as d:
        tmp = Path(d)
        if a.work_dir is not None:
            a.work_dir.mkdir(parents=True, exist_ok=True)
            tmp = a.work_dir
        res, truth = speed(tmp, a.frames)
        phantom_accuracy(res, truth)
        real_size_speed(tmp)
        if not a.skip_sweeps:
            sweeps()
        if not a.skip_real:
            real_series()
            if a.stretch_step:
                stretched_real(a.stretch_step)
        if not a.skip_long:
            memory(tmp, a.frames_long)


if __name__ == "__main__":
    main()
