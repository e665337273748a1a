"""The local engine: a process pool on this machine, where a crashed worker costs one input.

Workers start from a fork server (Linux) or by spawning (elsewhere), so, as with any
``multiprocessing`` code, a script calling the batch must do so under
``if __name__ == "__main__":`` (the ``pennaview`` command and ``python -m pennaview`` are fine).
"""

from __future__ import annotations

import collections
import contextlib
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from pennaview.batch._analysis import PRELOAD
from pennaview.batch.jobs import Job, JobResult, run_job

__all__ = ["run_local", "available_cores"]


def available_cores() -> int:
    """Cores this process may run on.

    Returns
    -------
    int
        At least 1.

    Examples
    --------
    >>> available_cores() >= 1
    True
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def run_local(jobs: Sequence[Job], workers: int, emit: Callable[[int, JobResult], None]) -> None:
    """A process pool, with a crashed worker (a segfault in a decoder) costing one input only.

    At most two jobs per worker are in flight (one running, one queued, so a worker never
    waits for this process to hand it the next), and a pool that breaks names its suspects:
    the jobs then in flight. A lone suspect is the culprit; several are rerun one at a time
    in a fresh pool, and the one that crashes again alone gets the error.

    Parameters
    ----------
    jobs : sequence of Job
    workers : int
        Worker processes.
    emit : callable
        ``emit(index, result)``, called in this process as each job ends, in any order; a
        crashed job's result is an error row.
    """
    pending = collections.deque(range(len(jobs)))
    suspects: set[int] = set()
    inflight: dict = {}
    pool = _new_pool(workers)
    try:
        while pending or inflight:
            while pending and len(inflight) < 2 * workers:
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
                    emit(i, JobResult.failed(jobs[i], f"the batch worker failed: {exc}"))
            if not crashed:
                continue
            crashed.extend(inflight.values())
            inflight.clear()
            pool.shutdown(wait=False, cancel_futures=True)
            pool = _new_pool(workers)
            if len(crashed) == 1 or all(i in suspects for i in crashed):
                for i in crashed:
                    emit(i, JobResult.failed(jobs[i], _CRASH))
            else:
                suspects.update(crashed)
                pending.extendleft(sorted(crashed, reverse=True))
    except BaseException:
        # Interrupted (Ctrl-C): the workers ignore SIGINT, so stop them here; whatever they
        # were writing is a temporary file, never a result.
        _terminate(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _terminate(pool: ProcessPoolExecutor) -> None:
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            proc.terminate()


_CRASH = (
    "the worker process died while analysing this input (a crash in a decoder, or out of "
    "memory?)"
)


def _new_pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(
        max_workers=workers, mp_context=_mp_context(), initializer=_init_worker
    )


def _mp_context():
    # A forkserver forks every worker from a clean, pre-imported process: no threads or
    # locks of this one are inherited (unlike fork), and no per-worker import cost (spawn).
    if sys.platform.startswith("linux"):
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(list(PRELOAD))
        return ctx
    return multiprocessing.get_context("spawn")


def _init_worker() -> None:
    import cv2

    # Ctrl-C reaches the whole process group; the parent decides (and stops the workers).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # One OpenCV thread per worker: the workers (or a cine analysis's own processes) already
    # fill the cores, and a process that has started OpenCV's thread pool cannot safely fork
    # the processes a cine analysis with spare cores starts.
    cv2.setNumThreads(1)
