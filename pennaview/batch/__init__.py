"""Many inputs at once: ``pennaview batch`` on a local process pool or a Dask cluster.

:func:`run_batch` expands the inputs, gives each a safe result name, and runs the one job
function :func:`run_job` on the chosen :class:`Engine`; results are resumable (see
:mod:`pennaview.batch.record`) and ``summary.csv`` is rewritten after every finished input.
"""

from pennaview.batch.dask_engine import DaskUnavailableError
from pennaview.batch.engine import BatchReport, Progress, plan_jobs, run_batch, run_jobs
from pennaview.batch.inputs import expand_inputs
from pennaview.batch.jobs import Job, JobResult, Params, run_job
from pennaview.batch.kinds import Engine, InputKind, Status
from pennaview.batch.local_engine import available_cores
from pennaview.batch.naming import assign_names, safe_stem
from pennaview.batch.regions import Region, params_for, read_regions
from pennaview.batch.stats import FrameSummary, summarise_frames
from pennaview.batch.summary import SUMMARY_COLUMNS, SUMMARY_NAME, write_summary

__all__ = [
    "BatchReport",
    "DaskUnavailableError",
    "Engine",
    "FrameSummary",
    "InputKind",
    "Job",
    "JobResult",
    "Params",
    "Progress",
    "Region",
    "Status",
    "SUMMARY_COLUMNS",
    "SUMMARY_NAME",
    "assign_names",
    "available_cores",
    "expand_inputs",
    "params_for",
    "plan_jobs",
    "read_regions",
    "run_batch",
    "run_job",
    "run_jobs",
    "safe_stem",
    "summarise_frames",
    "write_summary",
]
