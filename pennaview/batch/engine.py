"""Run a batch: expand the inputs, name the results, run :func:`run_job` on an engine.

Two engines, one job function: a local process pool (``concurrent.futures``, embedded, the
default) and a Dask distributed cluster (``distributed.Client(address)``, optional extra
``pennaview[dask]``, imported only when asked for). With Dask, the workers must see the
inputs and the output folder at the same paths (a shared file system), as is usual for a
cluster; they write the results, this process writes the summary.

One batch per output folder at a time: a run clears the temporary files an interrupted run
left there. The engines are in :mod:`pennaview.batch.local_engine` (see there why a script
calling :func:`run_batch` needs ``if __name__ == "__main__":``) and
:mod:`pennaview.batch.dask_engine`.
"""

from __future__ import annotations

import collections
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from pennaview.batch.inputs import expand_inputs
from pennaview.batch.jobs import Job, JobResult, Params
from pennaview.batch.kinds import Engine, Status
from pennaview.batch.local_engine import available_cores, run_local
from pennaview.batch.naming import assign_names
from pennaview.batch.regions import Region, params_for
from pennaview.batch.summary import SUMMARY_NAME, write_summary

__all__ = [
    "Progress",
    "BatchReport",
    "plan_jobs",
    "run_jobs",
    "run_batch",
]


@dataclass(frozen=True)
class Progress:
    """The state of a running batch, given to ``on_progress`` after each finished input.

    Attributes
    ----------
    total, done : int
        Inputs in the batch and inputs finished.
    ok, skipped, errors : int
        Finished inputs by status.
    frames : int
        Frames analysed by this run (skipped inputs are not analysed).
    elapsed_s : float
    eta_s : float or None
        Time left, None until an input has been analysed.
    last : JobResult
        The input that just finished.

    Examples
    --------
    >>> Progress(4, 2, 1, 1, 0, 50, 10.0, 10.0, None).frames_per_s
    5.0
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
        """Frames analysed per second of the run so far (0 before any time has passed)."""
        return self.frames / self.elapsed_s if self.elapsed_s > 0 else 0.0


@dataclass(frozen=True)
class BatchReport:
    """The outcome of :func:`run_batch`.

    Attributes
    ----------
    out_dir : Path
    summary_path : Path
        ``out_dir / "summary.csv"``.
    results : tuple of JobResult
        In input order.
    engine : Engine
    workers : int
        Local processes used (0 with Dask).
    elapsed_s : float

    Examples
    --------
    >>> rep = BatchReport(Path("o"), Path("o/summary.csv"), (), Engine.LOCAL, 1, 0.0)
    >>> rep.count(Status.ERROR), rep.frames
    (0, 0)
    """

    out_dir: Path
    summary_path: Path
    results: tuple[JobResult, ...]
    engine: Engine
    workers: int
    elapsed_s: float

    def count(self, status: Status) -> int:
        """How many inputs ended with ``status``.

        Parameters
        ----------
        status : Status

        Returns
        -------
        int
        """
        return sum(r.status is status for r in self.results)

    @property
    def frames(self) -> int:
        """Frames analysed by this run."""
        return sum(r.frames for r in self.results if r.computed)


def plan_jobs(
    inputs: Iterable[str | os.PathLike],
    out_dir: str | os.PathLike,
    *,
    params: Params = Params(),
    force: bool = False,
    frame_folders: bool = False,
    cine_workers: int = 1,
    regions: Sequence[Region] = (),
    overlay_writer: Callable | None = None,
    wording: Callable[[str], str] | None = None,
) -> list[Job]:
    """Expand INPUTS (:func:`~pennaview.batch.inputs.expand_inputs`) into named jobs.

    An input that does not exist (or a pattern matching nothing) becomes a job too, whose
    result is its error row. ``regions`` (:func:`~pennaview.batch.regions.read_regions`) give
    per-input parameters; with no INPUTS, their paths are the inputs. ``overlay_writer`` and
    ``wording`` are passed to every job (:class:`~pennaview.batch.jobs.Job`).

    Parameters
    ----------
    inputs : iterable of str or path-like
        Files, folders and glob patterns.
    out_dir : path-like
        The batch's output folder.
    params : Params
        The parameters of every input without a ``regions`` row.
    force, frame_folders, cine_workers
        As for :func:`run_batch` and :class:`~pennaview.batch.jobs.Job`.
    regions : sequence of Region
    overlay_writer, wording : callable, optional

    Returns
    -------
    list of Job
        In input order, each with a result name unique in ``out_dir``.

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
    inputs = list(inputs)
    if not inputs and regions:
        inputs = [r.path for r in regions]
    paths = expand_inputs(inputs, frame_folders=frame_folders, exclude=[out], keep_missing=True)
    names = assign_names(paths)
    per_input = params_for(paths, regions, params)
    return [
        Job(
            input=os.fspath(p),
            path=os.path.abspath(p),
            name=n,
            out_dir=os.fspath(out),
            params=pp,
            force=force,
            cine_workers=cine_workers,
            overlay_writer=overlay_writer,
            wording=wording,
        )
        for p, n, pp in zip(paths, names, per_input)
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

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> jobs = plan_jobs([d / "missing.png"], d / "out")
    >>> [r.status.value for r in run_jobs(jobs, workers=1)]
    ['error']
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
            from pennaview.batch.dask_engine import run_dask

            run_dask(jobs, scheduler, emit)
        else:
            n = _check_workers(workers)
            run_local(jobs, min(n, len(jobs)), emit)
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
    regions: Sequence[Region] = (),
    overlay_writer: Callable | None = None,
    wording: Callable[[str], str] | None = None,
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
        Local processes (default: the cores available): one input each; when there are
        fewer inputs than workers, each cine analysis uses ``workers // inputs`` processes.
    scheduler : str, optional
        A Dask scheduler's address; runs the batch on that cluster instead (one process per
        input; the cluster decides how many at once).
    force : bool
        Recompute inputs whose result is up to date.
    frame_folders : bool
        Read each folder as one cine input (a folder of frames) instead of searching it.
    on_progress : callable(Progress), optional
        Called after each finished input (the summary is already rewritten then).
    regions : sequence of Region
        Per-input region, scale and direction (``--regions``); with no INPUTS, the inputs.
    overlay_writer : callable, optional
        Draws each still's overlay to ``DIR/<name>.overlay.png``
        (:func:`pennaview.plot.overlay.write_overlay`).
    wording : callable, optional
        Applied to every message the batch writes: the results' warnings and each error of
        the summary and of the returned results (the command line passes
        ``pennaview.cli.option_words``, which names its options: `fps_hz` -> `--fps`). A
        module-level function, so it travels to worker processes. Default: the library's
        words.

    Returns
    -------
    BatchReport

    Raises
    ------
    ValueError
        No input at all, or a bad option. A missing or unreadable input does not raise: it is
        an ``error`` row of the summary, and the others are analysed.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "bad.png").write_text("not an image")
    >>> rep = run_batch([d / "bad.png", d / "missing.png"], d / "out", workers=1)
    >>> [r.status.value for r in rep.results], rep.summary_path.name
    (['error', 'error'], 'summary.csv')
    """
    out = Path(out_dir)
    engine = Engine.DASK if scheduler else Engine.LOCAL
    n_workers = _check_workers(workers) if engine is Engine.LOCAL else 0
    jobs = plan_jobs(inputs, out, params=params, force=force, frame_folders=frame_folders, regions=regions,
                     overlay_writer=overlay_writer, wording=wording)
    if engine is Engine.LOCAL:
        # `workers` is the budget of processes: one input each while there are enough inputs;
        # with fewer, a cine analysis spreads its frames over the spare ones.
        budget = n_workers
        n_workers = min(budget, len(jobs))
        inner = max(1, budget // n_workers)
        jobs = [_with_cine_workers(j, inner) for j in jobs]
    out.mkdir(parents=True, exist_ok=True)
    _clear_partial_files(out)

    tally = _Tally(out, len(jobs), on_progress)
    try:
        results = run_jobs(
            jobs, engine=engine, workers=n_workers or None, scheduler=scheduler, on_result=tally.add
        )
    finally:
        tally.flush()
    return BatchReport(
        out_dir=out,
        summary_path=tally.path,
        results=tuple(results),
        engine=engine,
        workers=n_workers,
        elapsed_s=time.perf_counter() - tally.t0,
    )


_EVERY_ROW_UP_TO = 2000


class _Tally:
    """The finished inputs of a running batch: counts, progress and the summary file.

    The summary is rewritten after every finished input. Past :data:`_EVERY_ROW_UP_TO` rows,
    rewrites are spaced by ten times the last one's duration, which bounds their cost (a row
    may then wait for the next finished input); the last rewrite happens when the batch ends,
    however it ends. Results never wait for the summary: a rerun rebuilds every row.
    """

    def __init__(self, out: Path, total: int, on_progress: Callable[[Progress], None] | None):
        self.path = out / SUMMARY_NAME  # the last run's summary stays until a row is ready
        self.total = total
        self.on_progress = on_progress
        self.t0 = time.perf_counter()
        self.done: dict[int, JobResult] = {}
        self.counts = collections.Counter()
        self.frames = 0
        self._next_write = 0.0
        self._dirty = False

    def add(self, i: int, r: JobResult) -> None:
        self.done[i] = r
        self.counts[r.status] += 1
        if r.computed:
            self.frames += r.frames
        self._dirty = True
        if len(self.done) <= _EVERY_ROW_UP_TO or time.perf_counter() >= self._next_write:
            self.flush()
        if self.on_progress is not None:
            self.on_progress(self._progress(r))

    def flush(self) -> None:
        if not self._dirty:
            return
        t = time.perf_counter()
        write_summary(self.path.parent, [self.done[k] for k in sorted(self.done)])
        now = time.perf_counter()
        self._next_write = now + 10.0 * (now - t)
        self._dirty = False

    def _progress(self, last: JobResult) -> Progress:
        elapsed = time.perf_counter() - self.t0
        ok, skipped, errors = (self.counts[s] for s in (Status.OK, Status.SKIPPED, Status.ERROR))
        analysed = ok + errors
        eta = None
        if analysed and elapsed > 0:
            eta = (self.total - len(self.done)) * elapsed / analysed
        return Progress(self.total, len(self.done), ok, skipped, errors, self.frames, elapsed, eta, last)


def _check_workers(workers: int | None) -> int:
    if workers is None:
        return available_cores()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"`workers` must be a whole number of at least 1, got {workers!r}")
    return workers


def _with_cine_workers(job: Job, n: int) -> Job:
    return replace(job, cine_workers=n)


def _clear_partial_files(out: Path) -> None:
    # atomic_write's temporaries are ".<name>.<random>.part", a cine table is built in
    # ".<name>.csv.work.csv" (+ ".part"); a killed run can leave some.
    for p in [*out.glob(".*.part"), *out.glob(".*.work.csv")]:
        try:
            p.unlink()
        except OSError:
            pass
