"""`run_batch` on real (synthetic) inputs: local pool, Dask cluster, resume, bad and hostile inputs."""

from __future__ import annotations

import csv
import json
import logging
import os
import shutil
import signal
import sys
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import tifffile

from pennaview.batch import SUMMARY_COLUMNS, Engine, Params, Status, run_batch
from pennaview.batch.stats import QUANTITIES
from pennaview.cine.table import COLUMNS as CINE_COLUMNS
from pennaview.measurement.result import CONTRACT_KEYS
from pennaview.phantom import make_phantom, phantom_frames
import writers
from writers import to_u8

SHAPE = (160, 200)
PARAMS = Params(fps_hz=25.0, mm_per_px=0.2)
# Provenance fields that say when, where and how fast, not what.
VOLATILE = ("seconds", "finished_utc", "host")


def write_avi(path: Path, angles, seed: int) -> Path:
    frames = phantom_frames(angles, shape=SHAPE, thickness_px=80.0, seed=seed)
    return writers.write_avi(path, [to_u8(ph.pixels) for ph in frames], 25.0, grey=True)


def write_png(path: Path, angle: float, seed: int) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    ph = make_phantom(shape=SHAPE, fascicle_angle_deg=angle, thickness_px=80.0, seed=seed)
    ok, buf = cv2.imencode(".png", to_u8(ph.pixels))
    path.write_bytes(buf.tobytes())  # cv2.imwrite cannot take every unicode name
    return path


def make_inputs(root: Path) -> dict[str, Path]:
    """Good loops and stills with colliding and hostile names, and two bad inputs."""
    p = {
        "loop1": write_avi(root / "one" / "loop.avi", [18, 19, 20, 21], seed=1),
        "loop2": write_avi(root / "two" / "loop.avi", [24, 23, 22], seed=2),
        "unicode": write_png(root / "müscle 1.png", 20.0, seed=3),
        "newline": write_png(root / "we\nird -x.png", 25.0, seed=4),
        "dash": write_png(root / "-rf.png", 15.0, seed=5),
    }
    stack = np.stack([to_u8(f.pixels) for f in phantom_frames([20, 21, 22], shape=SHAPE, thickness_px=80.0, seed=6)])
    p["tiff"] = root / "a b" / "stack.tif"
    p["tiff"].parent.mkdir()
    tifffile.imwrite(p["tiff"], stack, photometric="minisblack")
    p["text"] = root / "bad.png"
    p["text"].write_text("not an image")
    p["empty"] = root / "empty.avi"
    p["empty"].write_bytes(b"")
    return p


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> tuple[Path, dict[str, Path]]:
    root = tmp_path_factory.mktemp("batch-in")
    return root, make_inputs(root)


@pytest.fixture(scope="module")
def local_run(inputs, tmp_path_factory):
    root, _ = inputs
    out = tmp_path_factory.mktemp("batch-local") / "out"
    seen = []
    report = run_batch([root], out, params=PARAMS, workers=2, on_progress=seen.append)
    return out, report, seen


def read_summary(out: Path) -> list[dict]:
    with open(out / "summary.csv", newline="", encoding="utf-8") as f:
        r = csv.DictReader(f)
        assert tuple(r.fieldnames) == SUMMARY_COLUMNS
        return list(r)


def by_input(rows: list[dict]) -> dict[str, dict]:
    return {Path(r["input"]).resolve(): r for r in rows}


def comparable(out: Path) -> dict[str, object]:
    """Every output file's content, minus timing and host."""
    got: dict[str, object] = {}
    for f in sorted(out.iterdir()):
        if f.name == "summary.csv":
            got[f.name] = [{k: v for k, v in r.items() if k != "seconds"} for r in read_summary(out)]
        elif f.suffix == ".json":
            obj = json.loads(f.read_text(encoding="utf-8"))
            rec = obj.get("provenance", obj)
            for k in VOLATILE:
                rec.pop(k)
            got[f.name] = obj
        else:
            got[f.name] = f.read_bytes()
    return got


def test_local_batch_writes_one_result_per_input_and_a_summary(inputs, local_run):
    root, p = inputs
    out, report, seen = local_run
    assert report.engine is Engine.LOCAL and report.workers == 2
    rows = by_input(read_summary(out))
    assert set(rows) == {q.resolve() for q in p.values()}
    status = {k: rows[q.resolve()]["status"] for k, q in p.items()}
    assert status == {**{k: "ok" for k in p}, "text": "error", "empty": "error"}
    # one bad input never stops the others: each error is one line naming the problem
    assert "text data" in rows[p["text"].resolve()]["error"]
    assert "empty" in rows[p["empty"].resolve()]["error"]
    for k in ("text", "empty"):
        assert "\n" not in rows[p[k].resolve()]["error"] and rows[p[k].resolve()]["result"] == ""

    results = {k: rows[q.resolve()]["result"] for k, q in p.items() if status[k] == "ok"}
    # every result directly inside DIR, all distinct; collisions resolved, hostile names tamed
    files = {out / r for r in results.values()}
    assert len(files) == len(results) and all(f.parent == out and f.is_file() for f in files)
    assert results["loop1"] != results["loop2"]
    assert results["loop1"].startswith("loop-") and results["loop1"].endswith(".csv")
    assert results["unicode"] == "müscle_1.json"
    assert results["newline"] == "we_ird_-x.json" and results["dash"] == "rf.json"
    assert results["tiff"] == "stack.csv"  # a multi-page TIFF is a loop
    assert sorted(f.name for f in out.iterdir() if f.name.startswith(".")) == []

    # a still: the `angle` JSON object plus its provenance
    still = json.loads((out / results["unicode"]).read_text(encoding="utf-8"))
    assert tuple(still)[: len(CONTRACT_KEYS)] == CONTRACT_KEYS
    prov = still["provenance"]
    assert prov["params"] == PARAMS.to_dict() and prov["kind"] == "still"
    assert len(prov["input_sha256"]) == 64

    # a loop: the `cine` CSV, and the summary row agrees with it
    with open(out / results["loop1"], newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == CINE_COLUMNS
        frames = list(reader)
    row = rows[p["loop1"].resolve()]
    assert int(row["frames"]) == len(frames) == 4
    for q in QUANTITIES:
        vals = [float(r[q]) for r in frames if r[q] != ""]
        if len(vals) >= 2:
            assert float(row[f"{q}_mean"]) == pytest.approx(np.mean(vals), abs=1e-3)
            assert float(row[f"{q}_sd"]) == pytest.approx(np.std(vals, ddof=1), abs=1e-3)
    assert float(row["thickness_mm_mean"]) == pytest.approx(0.2 * float(row["thickness_px_mean"]), rel=1e-3)

    # progress after every input, ending complete
    assert [s.done for s in seen] == list(range(1, len(p) + 1))
    last = seen[-1]
    assert (last.ok, last.errors, last.skipped, last.eta_s) == (len(p) - 2, 2, 0, 0.0)
    assert last.frames == sum(int(r["frames"]) for r in rows.values() if r["status"] == "ok")


def test_rerun_skips_what_is_up_to_date_and_redoes_what_changed(inputs, local_run, tmp_path):
    root, p = inputs
    src, _, _ = local_run
    out = tmp_path / "out"
    shutil.copytree(src, out)
    stamps = {f.name: f.stat().st_mtime_ns for f in out.iterdir() if f.name != "summary.csv"}
    before = {r["input"]: r for r in read_summary(out)}

    report = run_batch([root], out, params=PARAMS, workers=2)
    after = {r["input"]: r for r in read_summary(out)}
    assert {r["status"] for k, r in after.items() if before[k]["status"] == "ok"} == {"skipped"}
    assert {r["status"] for k, r in after.items() if before[k]["status"] == "error"} == {"error"}
    for k, r in after.items():  # a skipped row keeps everything but its status
        if r["status"] == "skipped":
            assert {c: v for c, v in r.items() if c != "status"} == {
                c: v for c, v in before[k].items() if c != "status"
            }
    assert {f.name: f.stat().st_mtime_ns for f in out.iterdir() if f.name != "summary.csv"} == stamps
    assert report.frames == 0

    # other parameters: everything is redone, the records say so
    run_batch([root], out, params=Params(fps_hz=25.0, mm_per_px=0.25), workers=2)
    again = {r["input"]: r for r in read_summary(out)}
    assert {k: r["status"] for k, r in again.items()} == {k: r["status"] for k, r in before.items()}
    for k, r in again.items():
        if r["status"] == "ok":
            assert float(r["thickness_mm_mean"]) == pytest.approx(
                0.25 * float(r["thickness_px_mean"]), rel=1e-3
            )
    assert all(stamps[n] != (out / n).stat().st_mtime_ns for n in stamps)


def test_changed_input_bytes_or_force_recompute(inputs, local_run, tmp_path):
    root, p = inputs
    src, _, _ = local_run
    work = tmp_path / "in"
    shutil.copytree(root, work)
    out = tmp_path / "out"
    run_batch([work], out, params=PARAMS, workers=2)
    write_png(work / "müscle 1.png", 30.0, seed=9)
    run_batch([work], out, params=PARAMS, workers=2)
    rows = {str(Path(r["input"]).relative_to(work)): r["status"] for r in read_summary(out)}
    assert rows.pop("müscle 1.png") == "ok"
    assert (rows.pop("bad.png"), rows.pop("empty.avi")) == ("error", "error")
    assert set(rows.values()) == {"skipped"} and len(rows) == 5
    run_batch([work], out, params=PARAMS, workers=2, force=True)
    assert {r["status"] for r in read_summary(out)} == {"ok", "error"}


# -- Dask ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("distributed")
    logging.getLogger("distributed").setLevel(logging.ERROR)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        yield cluster


def test_dask_cluster_gives_the_same_results_as_the_local_pool(inputs, local_run, dask_cluster, tmp_path):
    root, _ = inputs
    local_out, _, _ = local_run
    out = tmp_path / "dask"
    report = run_batch([root], out, params=PARAMS, scheduler=dask_cluster.scheduler_address)
    assert report.engine is Engine.DASK
    assert report.count(Status.OK) == len(report.results) - 2
    assert comparable(out) == comparable(local_out)


def test_one_worker_runs_loops_that_start_their_own_processes_one_after_another(inputs, local_run, tmp_path):
    """A worker that already ran OpenCV still forks a cine analysis's processes safely."""
    from pennaview.batch import plan_jobs, run_jobs

    root, p = inputs
    src, _, _ = local_run
    jobs = plan_jobs([root], tmp_path, params=PARAMS, cine_workers=2)
    picked = [j for j in jobs if Path(j.path).suffix in (".avi", ".tif") and Path(j.path).stat().st_size]
    assert len(picked) == 3
    results = run_jobs(picked, engine=Engine.LOCAL, workers=1)
    assert [r.status for r in results] == [Status.OK] * 3
    for r in results:
        assert (tmp_path / r.result).read_bytes() == (src / r.result).read_bytes()


# -- a worker that dies ----------------------------------------------------------------------


def _children(pid: int) -> list[int]:
    kids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(entry))
    return kids


def _pool_workers() -> list[int]:
    """This process's pool workers: the children of its multiprocessing fork server."""
    servers = [
        k for k in _children(os.getpid())
        if b"forkserver" in Path(f"/proc/{k}/cmdline").read_bytes()
    ]
    return [w for s in servers for w in _children(s)]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds workers through /proc")
def test_a_worker_that_dies_costs_only_its_own_input(tmp_path):
    goods = [write_png(tmp_path / f"in/g{k}.png", 20.0, seed=k) for k in range(3)]
    stall = tmp_path / "in" / "stall.png"
    os.mkfifo(stall)  # its job blocks until its worker is killed
    out = tmp_path / "out"
    got: dict = {}
    runner = threading.Thread(
        target=lambda: got.setdefault("report", run_batch([goods[0], stall, *goods[1:]], out, workers=2)),
        daemon=True,
    )
    runner.start()
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if (out / "summary.csv").exists() and len(read_summary(out)) == 3:
                break
            time.sleep(0.05)
        assert len(read_summary(out)) == 3  # every good input done; the stalled one in flight
        workers = _pool_workers()
        assert workers
        for pid in workers:
            os.kill(pid, signal.SIGKILL)
        runner.join(30)
        assert not runner.is_alive()
    finally:
        if runner.is_alive():  # unblock the job so the thread can end
            with open(stall, "wb") as f:
                f.write(b"junk")
            runner.join(30)
    rows = {Path(r["input"]).name: r for r in read_summary(out)}
    assert {k: r["status"] for k, r in rows.items()} == {
        "g0.png": "ok", "stall.png": "error", "g1.png": "ok", "g2.png": "ok"
    }
    assert "worker process died" in rows["stall.png"]["error"]
    assert [r.status for r in got["report"].results] == [
        Status.OK, Status.ERROR, Status.OK, Status.OK
    ]
