"""Run a batch: expand the inputs, name the results, run :func:`run_job` on an engine.

Two engines, one job function: a local process pool (``concurrent.futures``, embedded, the
default) and a Dask distributed cluster (``distributed.Client(address)``, optional extra
``pennaview[dask]``, imported only when asked for). With Dask, the workers must see the
inputs and the output folder at the same paths (a shared file system), as is usual for a
cluster; they write the results, this process writes the summary.

One batch per output folder at a time: a run clears the temporary files an interrupted run
left there.
"""

from __future__ import annotations

import collections
import multiprocessing
import os
import sys
import time
import uuid
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

from pennaview.batch._analysis import PRELOAD
from pennaview.batch.inputs import expand_inputs
from pennaview.batch.jobs import Job, JobResult, Params, run_job
from pennaview.batch.kinds import Engine, Status
from pennaview.batch.naming import assign_names
from pennaview.batch.summary import write_summary
from pennaview.errors import PennaviewError

__all__ = [
    "Progress",
    "BatchReport",
    "DaskUnavailableError",
    "available_cores",
    "plan_jobs",
    "run_jobs",
    "run_batch",
]


class DaskUnavailableError(PennaviewError, ImportError):
    """``--scheduler`` was given but ``dask[distributed]`` is not installed."""


@dataclass(frozen=True)
class Progress:
    """The state of a running batch, given to ``on_progress`` after each finished input.

    ``frames`` counts the frames analysed by this run (skipped inputs are not analysed);
    ``eta_s`` is None until an input has been analysed.
    """

    total: int
    done: int
    ok: int
    skipped: int
    errors: int
    frames: int
    elapsed_s: float
    eta_s: float | None
    last: JobResult

    @property
    def frames_per_s(self) -> float:
        return self.frames / self.elapsed_s if self.elapsed_s > 0 else 0.0


@dataclass(frozen=True)
class BatchReport:
    """The outcome of :func:`run_batch`; ``results`` in input order."""

    out_dir: Path
    summary_path: Path
    results: tuple[JobResult, ...]
    engine: Engine
    workers: int
    elapsed_s: float

    def count(self, status: Status) -> int:
        return sum(r.status is status for r in self.results)

    @property
    def frames(self) -> int:
        """Frames analysed by this run."""
        return sum(r.frames for r in self.results if r.computed)


def available_cores() -> int:
    """Cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def plan_jobs(
    inputs: Iterable[str | os.PathLike],
    out_dir: str | os.PathLike,
    *,
    params: Params = Params(),
    force: bool = False,
    frame_folders: bool = False,
    cine_workers: int = 1,
) -> list[Job]:
    """Expand INPUTS (:func:`~pennaview.batch.inputs.expand_inputs`) into named jobs.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for sub in ("a", "b"):
    ...     (d / sub).mkdir()
    ...     _ = (d / sub / "x y.png").write_bytes(b"x")
    >>> [j.name[:4] for j in plan_jobs([d / "a", d / "b"], d / "out")]
    ['x_y-', 'x_y-']
    """
    out = Path(out_dir)
    paths = expand_inputs(inputs, frame_folders=frame_folders, exclude=[out])
    names = assign_names(paths)
    return [
        Job(
            input=os.fspath(p),
            path=os.path.abspath(p),
            name=n,
            out_dir=os.fspath(out),
            params=params,
            force=force,
            cine_workers=cine_workers,
        )
        for p, n in zip(paths, names)
    ]


def run_jobs(
    jobs: Sequence[Job],
    *,
    engine: Engine = Engine.LOCAL,
    workers: int | None = None,
    scheduler: str | None = None,
    on_result: Callable[[int, JobResult], None] | None = None,
) -> list[JobResult]:
    """Run :func:`run_job` on every job; results in job order.

    Parameters
    ----------
    jobs : sequence of Job
    engine : Engine
        ``LOCAL``: a pool of ``workers`` processes. ``DASK``: the cluster at ``scheduler``.
    workers : int, optional
        Local processes (default: the cores available). Ignored by Dask, whose cluster
        decides.
    scheduler : str, optional
        The Dask scheduler's address, such as ``tcp://host:8786`` (Dask only).
    on_result : callable(index, JobResult), optional
        Called in this process as each job finishes, in completion order.

    Returns
    -------
    list of JobResult

    Raises
    ------
    DaskUnavailableError
        Dask asked for but not installed.
    OSError
        The scheduler cannot be reached.
    """
    engine = Engine(engine)
    results: list[JobResult | None] = [None] * len(jobs)

    def emit(i: int, r: JobResult) -> None:
        results[i] = r
        if on_result is not None:
            on_result(i, r)

    if jobs:
        if engine is Engine.DASK:
            if not scheduler:
                raise ValueError("`scheduler` is needed with the Dask engine (tcp://host:8786)")
            _run_dask(jobs, scheduler, emit)
        else:
            n = _check_workers(workers)
            _run_local(jobs, min(n, len(jobs)), emit)
    return [r for r in results if r is not None]


def run_batch(
    inputs: Iterable[str | os.PathLike],
    out_dir: str | os.PathLike,
    *,
    params: Params = Params(),
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    frame_folders: bool = False,
    on_progress: Callable[[Progress], None] | None = None,
) -> BatchReport:
    """Analyse many inputs; one result file each in ``out_dir`` plus ``summary.csv``.

    Parameters
    ----------
    inputs : iterable of str or path-like
        Files, folders and glob patterns (:func:`~pennaview.batch.inputs.expand_inputs`).
    out_dir : path-like
        Created if missing. Results are named by :func:`~pennaview.batch.naming.assign_names`.
    params : Params
        ROI, frame rate and scale for every input.
    workers : int, optional
        Local processes (default: the cores available).
    scheduler : str, optional
        A Dask scheduler's address; runs the batch on that cluster instead.
    force : bool
        Recompute inputs whose result is up to date.
    frame_folders : bool
        Read each folder as one cine input (a folder of frames) instead of searching it.
    on_progress : callable(Progress), optional
        Called after each finished input (the summary is already rewritten then).

    Returns
    -------
    BatchReport

    Raises
    ------
    ValueError
        No input, a missing input or a pattern matching nothing, or a bad option.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "bad.png").write_text("not an image")
    >>> rep = run_batch([d / "bad.png"], d / "out", workers=1)
    >>> [r.status.value for r in rep.results], rep.summary_path.name
    (['error'], 'summary.csv')
    """
    out = Path(out_dir)
    engine = Engine.DASK if scheduler else Engine.LOCAL
    n_workers = _check_workers(workers) if engine is Engine.LOCAL else 0
    cores = available_cores()
    jobs = plan_jobs(inputs, out, params=params, force=force, frame_folders=frame_folders)
    if engine is Engine.LOCAL:
        # Every core is busy with one input each once there are as many inputs as cores;
        # otherwise a cine analysis may use the spare cores itself.
        n_workers = min(n_workers, len(jobs))
        inner = max(1, cores // n_workers)
        jobs = [_with_cine_workers(j, inner) for j in jobs]
    out.mkdir(parents=True, exist_ok=True)
    _clear_partial_files(out)

    t0 = time.perf_counter()
    done: dict[int, JobResult] = {}
    summary_path = write_summary(out, [])

    def on_result(i: int, r: JobResult) -> None:
        done[i] = r
        write_summary(out, [done[k] for k in sorted(done)])
        if on_progress is not None:
            on_progress(_progress(len(jobs), done.values(), time.perf_counter() - t0, r))

    results = run_jobs(
        jobs, engine=engine, workers=n_workers or None, scheduler=scheduler, on_result=on_result
    )
    return BatchReport(
        out_dir=out,
        summary_path=summary_path,
        results=tuple(results),
        engine=engine,
        workers=n_workers,
        elapsed_s=time.perf_counter() - t0,
    )


# -- engines ------------------------------------------------------------------------------


def _run_local(jobs: Sequence[Job], workers: int, emit: Callable[[int, JobResult], None]) -> None:
    """A process pool, with a crashed worker (a segfault in a decoder) costing one input only.

    At most ``workers`` jobs are in flight, so a pool that breaks names its suspects: the
    jobs then running. A lone suspect is the culprit; several are rerun one at a time in a
    fresh pool, and the one that crashes again alone gets the error.
    """
    threads = max(1, available_cores() // workers)
    pending = collections.deque(range(len(jobs)))
    suspects: set[int] = set()
    inflight: dict = {}
    pool = _new_pool(workers, threads)
    try:
        while pending or inflight:
            while pending and len(inflight) < workers:
                i = pending[0]
                alone = i in suspects or any(j in suspects for j in inflight.values())
                if alone and inflight:
                    break
                pending.popleft()
                inflight[pool.submit(run_job, jobs[i])] = i
                if alone:
                    break
            finished, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
            crashed: list[int] = []
            for fut in finished:
                i = inflight.pop(fut)
                try:
                    emit(i, fut.result())
                except BrokenProcessPool:
                    crashed.append(i)
                except Exception as exc:  # e.g. a result that cannot be sent back
                    emit(i, _failed(jobs[i], f"the batch worker failed: {exc}"))
            if not crashed:
                continue
            crashed.extend(inflight.values())
            inflight.clear()
            pool.shutdown(wait=False, cancel_futures=True)
            pool = _new_pool(workers, threads)
            if len(crashed) == 1 or all(i in suspects for i in crashed):
                for i in crashed:
                    emit(i, _failed(jobs[i], _CRASH))
            else:
                suspects.update(crashed)
                pending.extendleft(sorted(crashed, reverse=True))
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


_CRASH = (
    "the worker process died while analysing this input (a crash in a decoder, or out of "
    "memory?)"
)


def _new_pool(workers: int, threads: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(
        max_workers=workers, mp_context=_mp_context(), initializer=_init_worker, initargs=(threads,)
    )


def _mp_context():
    # A forkserver forks every worker from a clean, pre-imported process: no threads or
    # locks of this one are inherited (unlike fork), and no per-worker import cost (spawn).
    if sys.platform.startswith("linux"):
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(list(PRELOAD))
        return ctx
    return multiprocessing.get_context("spawn")


def _init_worker(threads: int) -> None:
    import cv2

    # Several workers already fill the cores; OpenCV's own thread pool would oversubscribe.
    cv2.setNumThreads(threads)


def _run_dask(jobs: Sequence[Job], scheduler: str, emit: Callable[[int, JobResult], None]) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise DaskUnavailableError(
            "`--scheduler` needs Dask distributed, which is not installed; "
            "install it with: pip install 'pennaview[dask]'"
        ) from None
    token = uuid.uuid4().hex[:8]
    try:
        client = Client(scheduler, set_as_default=False, timeout=15)
    except (OSError, TimeoutError) as exc:
        raise OSError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    with client:
        futures = {
            client.submit(run_job, job, key=f"pennaview-batch-{token}-{i}", pure=False): i
            for i, job in enumerate(jobs)
        }
        for fut in as_completed(futures, loop=client.loop):
            i = futures[fut]
            try:
                emit(i, fut.result())
            except Exception as exc:  # a worker died (KilledWorker) or the task was lost
                emit(i, _failed(jobs[i], f"the Dask task failed: {type(exc).__name__}: {exc}"))
            fut.release()


# -- helpers ------------------------------------------------------------------------------


def _check_workers(workers: int | None) -> int:
    if workers is None:
        return available_cores()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"`workers` must be a whole number of at least 1, got {workers!r}")
    return workers


def _with_cine_workers(job: Job, n: int) -> Job:
    from dataclasses import replace

    return replace(job, cine_workers=n)


def _failed(job: Job, message: str) -> JobResult:
    return JobResult(input=job.input, name=job.name, status=Status.ERROR, error=" ".join(message.split()))


def _progress(total: int, done: Iterable[JobResult], elapsed_s: float, last: JobResult) -> Progress:
    rs = list(done)
    ok = sum(r.status is Status.OK for r in rs)
    skipped = sum(r.status is Status.SKIPPED for r in rs)
    errors = len(rs) - ok - skipped
    frames = sum(r.frames for r in rs if r.computed)
    analysed = ok + errors
    eta = None
    if analysed and elapsed_s > 0:
        eta = (total - len(rs)) * elapsed_s / analysed
    return Progress(total, len(rs), ok, skipped, errors, frames, elapsed_s, eta, last)


def _clear_partial_files(out: Path) -> None:
    # atomic_write's temporaries are ".<name>.<random>.part", a cine table is built in
    # ".<name>.csv.work.csv" (+ ".part"); a killed run can leave some.
    for p in [*out.glob(".*.part"), *out.glob(".*.work.csv")]:
        try:
            p.unlink()
        except OSError:
            pass
