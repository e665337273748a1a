"""The enums of a batch: a row's status and what an input turned out to be."""

from __future__ import annotations

import enum

__all__ = ["Status", "InputKind", "Engine"]


class Status(str, enum.Enum):
    """A summary row's ``status``.

    Attributes
    ----------
    OK
        Analysed in this run.
    SKIPPED
        An up-to-date result from an earlier run was kept.
    ERROR
        The input could not be analysed; the row's ``error`` says why.

    Examples
    --------
    >>> Status("ok") is Status.OK, Status.ERROR.value, Status.SKIPPED == "skipped"
    (True, 'error', True)
    """

    OK = "ok"
    SKIPPED = "skipped"  # an up-to-date result from an earlier run was kept
    ERROR = "error"


class InputKind(str, enum.Enum):
    """What an input turned out to be.

    Attributes
    ----------
    STILL
        One image; its result is ``DIR/<name>.json``.
    CINE
        A loop (video, multi-frame DICOM or TIFF, folder of frames); its result is
        ``DIR/<name>.csv``.

    Examples
    --------
    >>> InputKind("cine") is InputKind.CINE, [k.value for k in InputKind]
    (True, ['still', 'cine'])
    """

    STILL = "still"  # one image: DIR/<name>.json
    CINE = "cine"  # a loop: DIR/<name>.csv


class Engine(str, enum.Enum):
    """What runs the jobs; :func:`pennaview.batch.run_job` is the same for both.

    Attributes
    ----------
    LOCAL
        A process pool on this machine (:mod:`concurrent.futures`), nothing to start.
    DASK
        A Dask distributed cluster reached through its scheduler's address.

    Examples
    --------
    >>> Engine("dask") is Engine.DASK, Engine.LOCAL.value
    (True, 'local')
    """

    LOCAL = "local"  # a process pool on this machine (concurrent.futures), nothing to start
    DASK = "dask"  # a Dask distributed cluster reached through its scheduler's address
