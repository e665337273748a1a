"""Benchmark ``pennaview batch``: single-process throughput against the local pool.

Writes ``--loops`` phantom cine loops as AVI files (MJPG), then analyses them all three ways,
each into its own output folder and with nothing skipped:

1. in this process, one job after another (``run_job`` in a loop);
2. the local engine with one worker process (``run_jobs(..., workers=1)``);
3. the local engine as ``pennaview batch`` runs it with ``--workers N`` (default 2).

Every cine analysis uses one process (``cine_workers=1``) in all three, which is what the batch
chooses once its workers fill the cores. Prints frames per second and the speed-up of (3) over
(1) and over (2), and checks that the three give byte-identical CSVs. Target on a 2-core
machine: >= 1.7x.

Usage::

    .venv/bin/python scripts/benchmark_batch.py [--loops 20] [--frames 30] [--workers 2] [--repeat 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from pennaview.batch import Engine, Status, available_cores, plan_jobs, run_batch, run_job, run_jobs
from pennaview.phantom import phantom_frames


def write_loops(folder: Path, n_loops: int, n_frames: int, shape: tuple[int, int]) -> list[Path]:
    """``n_loops`` AVI loops of ``n_frames`` phantom frames each, angles sweeping by loop."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    rows, cols = shape
    for k in range(n_loops):
        start = 14.0 + (k % 7)
        angles = start + 4.0 * np.sin(np.linspace(0.0, np.pi, n_frames))
        path = folder / f"loop_{k:02d}.avi"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (cols, rows), False)
        try:
            for ph in phantom_frames(angles, shape=shape, thickness_px=0.5 * rows, seed=k):
                writer.write(np.clip(ph.pixels * 255.0 + 0.5, 0, 255).astype(np.uint8))
        finally:
            writer.release()
        paths.append(path)
    return paths


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--loops", type=int, default=20)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--rows", type=int, default=360)
    ap.add_argument("--cols", type=int, default=420)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=2, help="interleaved repeats; the best of each counts")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory(prefix="pennaview-bench-batch-") as tmp:
        root = Path(tmp)
        t = time.perf_counter()
        loops = write_loops(root / "in", args.loops, args.frames, (args.rows, args.cols))
        print(
            f"{args.loops} loops x {args.frames} frames of {args.cols}x{args.rows} px written in "
            f"{time.perf_counter() - t:.1f} s; {available_cores()} cores"
        )
        frames = args.loops * args.frames
        load = os.getloadavg()

        jobs = plan_jobs(loops, root / "serial", force=True, cine_workers=1)
        jobs1 = [dataclasses.replace(j, out_dir=str(root / "one")) for j in jobs]
        times: dict[str, list[float]] = {"serial": [], "one": [], "pool": []}
        # Interleaved repeats, best of each: other work on the machine only ever slows a run.
        for _ in range(args.repeat):
            # 1. in this process
            shutil.rmtree(root / "serial", ignore_errors=True)
            (root / "serial").mkdir()
            t = time.perf_counter()
            serial = [run_job(j) for j in jobs]
            times["serial"].append(time.perf_counter() - t)

            # 2. one worker process
            shutil.rmtree(root / "one", ignore_errors=True)
            (root / "one").mkdir()
            t = time.perf_counter()
            one = run_jobs(jobs1, engine=Engine.LOCAL, workers=1)
            times["one"].append(time.perf_counter() - t)

            # 3. the batch as the CLI runs it
            t = time.perf_counter()
            report = run_batch(loops, root / "pool", workers=args.workers, force=True)
            times["pool"].append(time.perf_counter() - t)
        t_serial, t_one, t_pool = (min(times[k]) for k in ("serial", "one", "pool"))

        for label, rs in (("serial", serial), ("one", one), ("pool", report.results)):
            bad = [r for r in rs if r.status is not Status.OK]
            if bad:
                raise SystemExit(f"{label}: {len(bad)} inputs failed, first: {bad[0].error}")
        same = all(
            (root / "serial" / r.result).read_bytes() == (root / d / r.result).read_bytes()
            for r in serial
            for d in ("one", "pool")
        )

        def line(label: str, seconds: float) -> str:
            return (
                f"{label:<44} {seconds:7.2f} s  {frames / seconds:7.2f} frames/s  "
                f"{args.loops / seconds:6.2f} loops/s"
            )

        print(f"best of {args.repeat}; load average before: {load[0]:.2f}, after: {os.getloadavg()[0]:.2f}")
        print(line("single process (in this process)", t_serial))
        print(line("local engine, 1 worker process", t_one))
        print(line(f"local engine, {args.workers} workers (pennaview batch)", t_pool))
        print(f"speed-up of {args.workers} workers over the single process:  {t_serial / t_pool:.2f}x")
        print(f"speed-up of {args.workers} workers over 1 worker process:    {t_one / t_pool:.2f}x")
        best_single = min(t_serial, t_one)
        print(
            f"speed-up over the faster single-process run: {best_single / t_pool:.2f}x "
            "(target >= 1.7x on 2 cores)"
        )
        print(f"identical CSVs across the three runs: {same}")
        # Other work on the machine takes cores too: the processor time the analyses got,
        # per second of wall time, says how many cores each run really had.
        for label, rs, wall in (
            ("single process", serial, times["serial"][-1]),
            ("1 worker process", one, times["one"][-1]),
            (f"{args.workers} workers", report.results, times["pool"][-1]),
        ):
            cpu = sum(r.cpu_seconds for r in rs)
            print(f"last round, {label:<17}: {cpu:6.2f} s of analysis CPU in {wall:6.2f} s = {cpu / wall:4.2f} cores")


if __name__ == "__main__":
    main()
