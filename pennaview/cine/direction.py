"""One fascicle direction for a whole cine loop, decided from the evidence of all its frames.

The probe does not turn over during a recording, so the direction in which the fascicles rise
on screen cannot change from one frame to the next. A loop is therefore measured with one
direction for every frame (``rise_source`` ``"loop"``), and every frame still reports how its
own texture leans (``Measurement.direction_evidence``: the log of the muscle band's one-sided
spectral contrast in the loop's direction over that in the other, +-3 at most).

How the direction is decided (:func:`loop_direction`):

1. The first measurable frame's own direction starts the loop; the other frames are measured
   with it.
2. Once all frames are in, their evidence is summed. The loop's direction stands unless most
   measured frames lean the other way **and** the summed evidence is against it; then the loop
   is measured again with the other direction (``revised``), once.
3. Runs of consecutive frames that all lean against the loop's direction (at least
   ``min_run_frames`` and ``min_run_share`` of the loop) are named in a warning: a probe turned
   between two recordings joined into one file, or a stretch the measurement gets wrong. They are
   never flipped silently.

Examples
--------
>>> ev = [1.2, 0.8, -0.1, 1.0, 0.9]
>>> d = loop_direction(ev, rise="right", source="loop")
>>> d.rise, d.frames_agree, d.frames_against, d.flip
('right', 4, 1, False)
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["LoopDirection", "LoopDirectionParams", "loop_direction", "run_direction", "can_read_again",
           "UNDECIDED"]

#: What a run says when no frame was measured: no direction was decided from the loop, and its
#: rows leave ``fascicles_rise`` and ``rise_source`` empty.
UNDECIDED = "no fascicle direction could be decided (no frame was measured)"


@dataclass(frozen=True)
class LoopDirectionParams:
    """When a loop's frames contradict its direction.

    Attributes
    ----------
    min_run_frames : int
        A run of frames leaning the other way is named in a warning from this many frames
        (three: one or two frames are the measurement's own slips, warned per frame).
    min_run_share : float
        ... and when it is at least this share of the measured frames (0..1).

    Examples
    --------
    >>> LoopDirectionParams()
    LoopDirectionParams(min_run_frames=3, min_run_share=0.05)
    >>> d = loop_direction([1.0] * 10 + [-1.0] * 4 + [1.0] * 6, rise="right", source="loop",
    ...                    params=LoopDirectionParams(min_run_frames=5))
    >>> d.runs_against
    ()
    """

    min_run_frames: int = 3
    min_run_share: float = 0.05

    def __post_init__(self) -> None:
        if self.min_run_frames < 1:
            raise ValueError(f"`min_run_frames` must be at least 1, got {self.min_run_frames!r}")
        if not 0.0 <= self.min_run_share <= 1.0:
            raise ValueError(f"`min_run_share` must lie in 0..1, got {self.min_run_share!r}")


@dataclass(frozen=True)
class LoopDirection:
    """The direction a loop was measured with, and how far its frames agree.

    Attributes
    ----------
    rise : str
        ``"right"`` or ``"left"``.
    source : str
        ``"given"`` (the ``rise`` argument) or ``"loop"`` (decided from the frames).
    frames_measured, frames_agree, frames_against : int
        Frames with evidence, and those leaning the loop's way and the other way.
    evidence_sum : float
        Summed ``direction_evidence`` (positive: the loop's way).
    runs_against : tuple of (int, int)
        First and last frame index of each long run leaning the other way.
    flip : bool
        The frames' evidence is decisively against ``rise``: measure again the other way.
    revised : bool
        The loop was measured again after the first pass's direction was overturned.

    Examples
    --------
    >>> d = loop_direction([1.0] * 10 + [-1.0] * 4 + [1.0] * 6, rise="right", source="loop")
    >>> d.rise, d.other, d.frames_agree, d.frames_against, d.runs_against, d.flip
    ('right', 'left', 16, 4, ((10, 13),), False)
    >>> d.describe()
    'fascicles rise to the right in every frame, decided from all frames (16 of 20 measured frames lean that way)'
    >>> len(d.warnings)
    1
    """

    rise: str
    source: str
    frames_measured: int
    frames_agree: int
    frames_against: int
    evidence_sum: float
    runs_against: tuple[tuple[int, int], ...] = ()
    flip: bool = False
    revised: bool = False

    @property
    def decided(self) -> bool:
        """Given, or decided from at least one measured frame (not the loop's placeholder).

        Examples
        --------
        >>> loop_direction([float("nan")] * 3, rise="right", source="loop").decided
        False
        """
        return self.source == "given" or self.frames_measured > 0

    @property
    def other(self) -> str:
        """The direction not used: ``"left"`` for ``"right"`` and back."""
        return "left" if self.rise == "right" else "right"

    def describe(self) -> str:
        """One line for the run's summary.

        Returns
        -------
        str
            The direction, how it was decided, and how many measured frames agree;
            :data:`UNDECIDED` when no frame was measured.
        """
        if not self.decided:
            return UNDECIDED
        how = "given (`rise`)" if self.source == "given" else (
            "decided from all frames, after a second pass" if self.revised else "decided from all frames")
        count = (f" ({self.frames_agree} of {self.frames_measured} measured frames lean that way)"
                 if self.frames_measured else " (no frame was measured)")
        return f"fascicles rise to the {self.rise} in every frame, {how}{count}"

    @property
    def warnings(self) -> tuple[str, ...]:
        """Run warnings: frames leaning the other way, named."""
        if not self.runs_against:
            return ()
        spans = ", ".join(f"{a}-{b}" if b > a else f"{a}" for a, b in self.runs_against)
        fix = ("check `rise`" if self.source == "given" else
               "if the probe was turned, analyse the parts separately, or give `rise`")
        return (f"frames {spans} look as if their fascicles rise to the {self.other}, against the "
                f"{self.rise} used for the loop ({fix})",)


def loop_direction(
    evidence: Sequence[float],
    *,
    rise: str,
    source: str,
    frame_index: Sequence[int] | None = None,
    revised: bool = False,
    params: LoopDirectionParams = LoopDirectionParams(),
) -> LoopDirection:
    """Weigh every frame's direction evidence against the direction the loop was measured with.

    Parameters
    ----------
    evidence : sequence of float, shape (n,)
        ``Measurement.direction_evidence`` of each frame, in frame order, measured with ``rise``
        (NaN: no evidence).
    rise : {'right', 'left'}
    source : {'given', 'loop'}
    frame_index : sequence of int, optional
        The frames' indices (default ``0..n-1``), for the warning.
    revised : bool
        This is the second pass, after the first one was overturned: never overturned again.
    params : LoopDirectionParams

    Returns
    -------
    LoopDirection

    Raises
    ------
    ValueError
        An unknown ``rise`` or ``source``, or ``frame_index`` of another length.

    Examples
    --------
    >>> d = loop_direction([-1.0, -0.8, 0.2, -1.1], rise="left", source="loop")
    >>> d.flip, d.frames_against
    (True, 3)
    >>> loop_direction([1.0] * 10 + [-1.0] * 5, rise="right", source="given").warnings[0][:16]
    'frames 10-14 loo'
    """
    if rise not in ("right", "left"):
        raise ValueError(f"`rise` must be 'right' or 'left', got {rise!r}")
    if source not in ("given", "loop"):
        raise ValueError(f"`source` must be 'given' or 'loop', got {source!r}")
    e = np.asarray(evidence, dtype=float).ravel()
    idx = np.arange(e.size) if frame_index is None else np.asarray(frame_index, dtype=int).ravel()
    if idx.shape != e.shape:
        raise ValueError(f"`frame_index` has {idx.size} values for {e.size} frames")
    have = np.isfinite(e)
    m = int(have.sum())
    agree, against = int(np.sum(e[have] > 0)), int(np.sum(e[have] < 0))
    total = float(np.sum(e[have])) if m else 0.0
    flip = source == "loop" and not revised and against > m / 2 and total < 0
    # runs over the measured frames: a frame without evidence neither breaks nor extends one
    need = max(params.min_run_frames, math.ceil(params.min_run_share * m))
    runs, start, length = [], None, 0
    for k in np.flatnonzero(have):
        if e[k] < 0:
            start = k if start is None else start
            last, length = k, length + 1
            continue
        if start is not None and length >= need:
            runs.append((int(idx[start]), int(idx[last])))
        start, length = None, 0
    if start is not None and length >= need:
        runs.append((int(idx[start]), int(idx[last])))
    if flip:
        runs = []  # the loop is measured again the other way; these runs are then its own
    return LoopDirection(rise, source, m, agree, against, total, tuple(runs), flip, revised)


def run_direction(run, series, *, revised: bool = False) -> LoopDirection | None:
    """:func:`loop_direction` of a finished pass: a run's direction against its frames' evidence.

    Parameters
    ----------
    run : CineRun
        The pass (its ``rise`` and ``rise_source`` are read).
    series : CineSeries
        Its frames (``direction_evidence`` and ``frame_index``).
    revised : bool
        This is the second pass (see :func:`loop_direction`).

    Returns
    -------
    LoopDirection or None
        None when no frame could set the direction (``run.rise`` is None).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> series = SimpleNamespace(direction_evidence=[-1.0, -0.5, 0.2], frame_index=[0, 1, 2])
    >>> run_direction(SimpleNamespace(rise="left", rise_source="loop"), series).flip
    True
    """
    if run.rise is None:
        return None
    return loop_direction(series.direction_evidence, rise=run.rise, source=run.rise_source,
                          frame_index=series.frame_index, revised=revised)


def can_read_again(source) -> bool:
    """Whether a loop's frames can be read a second time, to measure them again the other way.

    Parameters
    ----------
    source : object
        What the loop was read from.

    Returns
    -------
    bool
        True for a path or frames held in a sequence; False for an open stream or iterator.

    Examples
    --------
    >>> can_read_again("loop.avi"), can_read_again(iter([]))
    (True, False)
    """
    return isinstance(source, (str, os.PathLike, Sequence))
