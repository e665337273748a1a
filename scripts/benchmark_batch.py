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

    .venv/bin/python scripts/benchmark_batch.py [--loops 20] [--frames 12] [--workers 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from pennaview.batch import Engine, Status, plan_jobs, run_batch, run_job, run_jobs
from pennaview.batch.engine import available_cores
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
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--rows", type=int, default=360)
    ap.add_argument("--cols", type=int, default=420)
    ap.add_argument("--workers", type=int, default=2)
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

        # 1. in this process
        jobs = plan_jobs(loops, root / "serial", force=True, cine_workers=1)
        (root / "serial").mkdir()
        t = time.perf_counter()
        serial = [run_job(j) for j in jobs]
        t_serial = time.perf_counter() - t

        # 2. one worker process
        jobs1 = [dataclasses.replace(j, out_dir=str(root / "one")) for j in jobs]
        (root / "one").mkdir()
        t = time.perf_counter()
        one = run_jobs(jobs1, engine=Engine.LOCAL, workers=1)
        t_one = time.perf_counter() - t

        # 3. the batch as the CLI runs it
        t = time.perf_counter()
        report = run_batch(loops, root / "pool", workers=args.workers, force=True)
        t_pool = time.perf_counter() - t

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
            return f"{label:<34} {seconds:7.2f} s  {frames / seconds:7.2f} frames/s  {args.loops / seconds:6.2f} loops/s"

        print(line("single process (in this process)", t_serial))
        print(line("local engine, 1 worker process", t_one))
        print(line(f"local engine, {args.workers} workers (pennaview batch)", t_pool))
        print(f"speed-up of {args.workers} workers over the single process: {t_serial / t_pool:.2f}x")
        print(f"speed-up of {args.workers} workers over 1 worker process:   {t_one / t_pool:.2f}x")
        print(f"identical CSVs across the three runs: {same}")


if __name__ == "__main__":
    main()
