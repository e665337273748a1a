"""The Dask engine: the same jobs on a Dask distributed cluster, reached by its address.

``dask[distributed]`` is optional (``pip install 'pennaview[dask]'``) and imported only here,
when a batch is run with a scheduler. The workers must see the inputs and the output folder at
the same paths (a shared file system) and have pennaview installed.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Sequence

from pennaview.batch.jobs import Job, JobResult, run_job
from pennaview.errors import PennaviewError

__all__ = ["DaskUnavailableError", "run_dask"]


class DaskUnavailableError(PennaviewError, ImportError):
    """``--scheduler`` was given but ``dask[distributed]`` is not installed.

    Parameters
    ----------
    message : str
        What is missing and how to install it.

    Examples
    --------
    It is both a :class:`~pennaview.errors.PennaviewError` and an :class:`ImportError`:

    >>> from pennaview.errors import PennaviewError
    >>> issubclass(DaskUnavailableError, PennaviewError), issubclass(DaskUnavailableError, ImportError)
    (True, True)
    """


def run_dask(jobs: Sequence[Job], scheduler: str, emit: Callable[[int, JobResult], None]) -> None:
    """Submit every job to the cluster at ``scheduler``; ``emit(index, result)`` as each ends.

    A task whose workers keep dying (Dask retries it elsewhere first) becomes an error row.

    Parameters
    ----------
    jobs : sequence of Job
    scheduler : str
        The scheduler's address (``tcp://host:8786``).
    emit : callable
        ``emit(index, result)``, called in this process as each job ends, in any order.

    Raises
    ------
    DaskUnavailableError
        ``distributed`` is not installed.
    OSError
        The scheduler cannot be reached (within ``distributed.comm.timeouts.connect``).
    """
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise DaskUnavailableError(
            "`scheduler` needs Dask distributed, which is not installed; "
            "install it with: pip install 'pennaview[dask]'"
        ) from None
    token = uuid.uuid4().hex[:8]
    try:
        # connect timeout: Dask's own setting, distributed.comm.timeouts.connect
        client = Client(scheduler, set_as_default=False)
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
                r = fut.result()
            except (KeyboardInterrupt, SystemExit):
                raise
            except BaseException as exc:  # workers died (KilledWorker), the task was cancelled
                r = JobResult.failed(jobs[i], f"the Dask task failed: {type(exc).__name__}: {exc}")
            emit(i, r)
            fut.release()
