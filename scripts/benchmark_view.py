"""Benchmark ``pennaview view``: start-up on a 600-frame loop, and how fast the region updates.

Prints, on the 600-frame 480x560 MJPG phantom loop of ``benchmark_cine.py`` (30 fps):

1. start-up: from launching ``python -m pennaview view LOOP --no-browser`` (a subprocess) to the
   URL on its stdout, and to the page's first answer ``/api/info``, which carries the first
   frame's measurement and overlay (measured before the page is served), and to the first
   frame's image;
2. region updates: ``/api/measure`` round trips for a still (the loop's first frame written as a
   PNG) with a region dragged in 20 steps, while nothing else runs (median, max);
3. the same on the loop while its frames are measured in the background (two workers);
4. with ``--long``: a 10,000-frame loop (the 600-frame cycle repeated) measured to the end with the
   page's requests going on (``/api/series`` every 0.3 s as the page polls, a region update now
   and then): peak memory of the process tree (sum of PSS), the slowest region update and series
   poll, and how long the whole loop took.

Usage: ``.venv/bin/python scripts/benchmark_view.py [--work-dir DIR] [--runs N] [--long]``. Wall-clock
figures: as good as the machine is idle (the load average is printed beside them).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchmark_cine import _tree_pss_kb, write_loop  # noqa: E402

PY = sys.executable


def start(path: Path):
    t0 = time.perf_counter()
    proc = subprocess.Popen([PY, "-m", "pennaview", "view", str(path), "--no-browser"], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    line = proc.stdout.readline()
    t_url = time.perf_counter() - t0
    url = line.split(": ", 1)[1].strip()
    base, token = url.split("/?token=")
    with urllib.request.urlopen(f"{base}/api/info?token={token}") as r:
        info = json.load(r)
    t_info = time.perf_counter() - t0
    with urllib.request.urlopen(f"{base}/api/frame?k=0&token={token}") as r:
        r.read()
    t_frame = time.perf_counter() - t0
    return proc, base, token, info, (t_url, t_info, t_frame)


def stop(proc) -> None:
    proc.send_signal(signal.SIGINT)
    proc.wait(20)


def drag(base: str, token: str, info: dict, steps: int = 20) -> list[float]:
    x, y, w, h = info["first"]["roi"]
    times = []
    for k in range(steps):
        roi = [x + 2 * k, y + k, w - 6 * k, h - 4 * k]
        body = json.dumps({"frame": 0, "roi": roi, "rise": "auto"}).encode()
        req = urllib.request.Request(f"{base}/api/measure?token={token}", data=body, method="POST",
                                     headers={"content-type": "application/json"})
        t0 = time.perf_counter()
        with urllib.request.urlopen(req) as r:
            out = json.load(r)
        times.append(time.perf_counter() - t0)
        assert out["roi"] == roi, (out["roi"], roi)
    return times


def long_loop(work: Path) -> None:
    loop = work / "loop10000.avi"
    if not loop.exists():
        write_loop(loop, 10_000, cycle=600)
    proc, base, token, info, (t_url, t_info, _) = start(loop)
    t0 = time.perf_counter()
    peak = [0, 0]
    polls, updates, since = [], [], 0
    try:
        while True:
            pss, rss = _tree_pss_kb(proc.pid)
            peak = [max(peak[0], pss), max(peak[1], rss)]
            t = time.perf_counter()
            with urllib.request.urlopen(f"{base}/api/series?since={since}&token={token}") as r:
                d = json.load(r)
            with urllib.request.urlopen(f"{base}/api/tracked?token={token}") as r:
                r.read()
            polls.append(time.perf_counter() - t)
            since += len(d["frames"])
            if len(polls) % 20 == 0:
                updates += drag(base, token, info, steps=2)
            if d["done"]:
                break
            time.sleep(0.3)
    finally:
        stop(proc)
    print(f"10,000-frame loop: started in {t_info:.2f} s, all frames in {time.perf_counter() - t0:.0f} s "
          f"({since} frames); peak memory of the process tree {peak[0] / 1024:.0f} MB PSS (largest RSS "
          f"{peak[1] / 1024:.0f} MB); series + tracked poll median {statistics.median(polls):.3f} s, max "
          f"{max(polls):.3f} s; region updates median {statistics.median(updates):.3f} s, max {max(updates):.3f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work-dir", type=Path)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--long", action="store_true", help="also the 10,000-frame loop (minutes)")
    args = ap.parse_args()
    work = args.work_dir or Path(tempfile.mkdtemp(prefix="pennaview-bench-view-"))
    work.mkdir(parents=True, exist_ok=True)
    loop = work / "loop600.avi"
    if not loop.exists():
        write_loop(loop, 600)
    still = work / "still.png"
    if not still.exists():
        cap = cv2.VideoCapture(str(loop))
        ok, bgr = cap.read()
        cap.release()
        cv2.imwrite(str(still), cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores shared)")

    print("start-up on the 600-frame 480x560 loop (s): URL printed / first measurement served / first frame image")
    for _ in range(args.runs):
        proc, base, token, info, (t_url, t_info, t_frame) = start(loop)
        assert info["n_frames"] == 600 and info["first"]["geometry"]["deep"], "first overlay missing"
        print(f"  {t_url:.2f} / {t_info:.2f} / {t_frame:.2f}   (fascicle angle {info['first']['fascicle_angle_deg']} deg)")
        last = proc
        loop_drag = drag(base, token, info)
        stop(last)
    print(f"region update on a loop frame, frames measured in the background (s): median "
          f"{statistics.median(loop_drag):.3f}, max {max(loop_drag):.3f}")

    proc, base, token, info, _ = start(still)
    try:
        t = drag(base, token, info)
    finally:
        stop(proc)
    print(f"region update on the still, 20 drag steps (s): median {statistics.median(t):.3f}, max {max(t):.3f}")
    if args.long:
        long_loop(work)
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
