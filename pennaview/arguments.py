"""Checks of the arguments several public entries share, so each says the same thing.

Every layer may use these (like :mod:`pennaview.errors`); each names the argument as the user
typed it in Python (``fps_hz``), which the command line turns into its option (``--fps``).

Examples
--------
>>> as_roi((245, 48, 743, 640)), as_roi("1,2,30,40"), as_roi(None)
(Roi(x=245, y=48, w=743, h=640), Roi(x=1, y=2, w=30, h=40), None)
>>> frame_rate("30")
Traceback (most recent call last):
...
pennaview.errors.ArgumentError: `fps_hz` must be a positive number (frames per second), got '30' (str)
"""

from __future__ import annotations

import enum
import numbers

import numpy as np

from pennaview.errors import ArgumentError, TimingError
from pennaview.types import Image, Roi, positive_number

__all__ = ["as_roi", "as_regions", "in_memory_loop", "check_stack", "frame_rate", "no_frame_times", "choice"]


def as_roi(roi, *, name: str = "roi") -> Roi | None:
    """A region argument as a :class:`~pennaview.types.Roi`.

    Parameters
    ----------
    roi : Roi, "x,y,w,h", a sequence (or 1-D integer array) of four integers, or None
        The region as given.
    name : str
        The argument's name, for the message.

    Returns
    -------
    Roi or None

    Raises
    ------
    RoiError
        Text that is not four integers.
    TypeError
        Any other kind of value, or a sequence that is not four integers.
    """
    if roi is None or isinstance(roi, Roi):
        return roi
    if isinstance(roi, str):
        return Roi.parse(roi)
    if isinstance(roi, (tuple, list, np.ndarray)) and np.ndim(roi) == 1 and len(roi) == 4 and all(
            isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_)) for v in roi):
        return Roi(*(int(v) for v in roi))
    raise TypeError(f"`{name}` must be a Roi, 'x,y,w,h' or four integers (x, y, w, h), got {roi!r}")


def as_regions(roi, *, name: str = "roi") -> list[Roi | None]:
    """One region or a sequence of them (a bipennate model's two) as a list of :class:`Roi`.

    Parameters
    ----------
    roi : region, sequence of regions, or None
        Each region as :func:`as_roi` takes it; four integers are one region.
    name : str
        The argument's name, for the message.

    Returns
    -------
    list of Roi or None
        ``[None]`` for None.

    Examples
    --------
    >>> as_regions((0, 0, 10, 10)), as_regions(["0,0,5,5", (5, 0, 5, 5)])
    ([Roi(x=0, y=0, w=10, h=10)], [Roi(x=0, y=0, w=5, h=5), Roi(x=5, y=0, w=5, h=5)])
    """
    if isinstance(roi, (list, tuple)) and roi and not isinstance(roi[0], numbers.Number):
        return [as_roi(r, name=name) for r in roi]
    return [as_roi(roi, name=name)]


def in_memory_loop(source) -> bool:
    """Whether ``source`` is a loop held in memory: an array, or a sequence of arrays or Images.

    Parameters
    ----------
    source : anything
        A cine source as given.

    Returns
    -------
    bool
        True for a ``(frames, rows, cols)`` array or a list of frames; False for a path or a
        frame source.

    Examples
    --------
    >>> in_memory_loop(np.zeros((2, 8, 8))), in_memory_loop("loop.avi")
    (True, False)
    """
    return isinstance(source, np.ndarray) or (
        isinstance(source, (list, tuple)) and len(source) > 0 and isinstance(source[0], (np.ndarray, Image)))


def check_stack(source, name: str) -> None:
    """Refuse an array that cannot be a loop in memory (not ``(frames, rows, cols)``).

    Parameters
    ----------
    source : anything
        A cine source as given; only an ndarray is judged.
    name : str
        The argument's name, for the message.

    Raises
    ------
    ArgumentError
        An ndarray that is not 3-D.

    Examples
    --------
    >>> check_stack(np.zeros((2, 8, 8)), "stack"), check_stack("loop.avi", "stack")
    (None, None)
    >>> check_stack(np.zeros((8, 8)), "stack")
    Traceback (most recent call last):
    ...
    pennaview.errors.ArgumentError: `stack` must be a (frames, rows, cols) array, got one of shape (8, 8) (one image: measure it with pennaview.measure)
    """
    if isinstance(source, np.ndarray) and source.ndim != 3:
        hint = " (one image: measure it with pennaview.measure)" if source.ndim == 2 else ""
        raise ArgumentError(f"`{name}` must be a (frames, rows, cols) array, got one of shape {source.shape}{hint}")


def frame_rate(fps_hz, *, needed_by: str | None = None) -> float | None:
    """A frame-rate argument, checked (:func:`pennaview.types.positive_number`).

    Parameters
    ----------
    fps_hz : float or None
        Frames per second, as the caller gave it.
    needed_by : str, optional
        What has no frame times of its own (``"a loop in memory"``); with it, None is refused.

    Returns
    -------
    float or None
        ``fps_hz`` as a float.

    Raises
    ------
    ArgumentError
        Not a positive finite real number.
    TimingError
        None while ``needed_by`` is given (:func:`no_frame_times`).
    """
    if fps_hz is None and needed_by is not None:
        raise no_frame_times(needed_by)
    return positive_number(fps_hz, "fps_hz", "frames per second")


def no_frame_times(what: str) -> TimingError:
    """The error for an input without frame times and no ``fps_hz``.

    Parameters
    ----------
    what : str
        The input, as the message names it.

    Returns
    -------
    TimingError

    Examples
    --------
    >>> print(no_frame_times("a loop in memory"))
    a loop in memory records no frame times; give `fps_hz` (the frame rate in Hz)
    """
    return TimingError(f"{what} records no frame times; give `fps_hz` (the frame rate in Hz)")


def choice(kind: type[enum.Enum], value, name: str, *, error: type[Exception] = ArgumentError):
    """``value`` as a member of the enum ``kind``, or an error listing the valid values.

    Parameters
    ----------
    kind : Enum class
    value : member or its value
    name : str
        The argument's name, for the message.
    error : exception class
        Raised for a value that is not one of them (a ValueError subclass).

    Returns
    -------
    member of ``kind``

    Raises
    ------
    ArgumentError
        Not one of the values (or ``error``).

    Examples
    --------
    >>> class Way(str, enum.Enum):
    ...     UP = "up"
    ...     DOWN = "down"
    >>> choice(Way, "up", "way").name
    'UP'
    >>> choice(Way, "x", "way")
    Traceback (most recent call last):
    ...
    pennaview.errors.ArgumentError: `way` must be one of 'up', 'down'; got 'x'
    """
    try:
        return kind(value)
    except ValueError:
        names = ", ".join(repr(m.value) for m in kind)
        raise error(f"`{name}` must be one of {names}; got {value!r}") from None
