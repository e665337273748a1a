"""Exceptions raised by pennaview.

Every project exception subclasses a built-in (``ValueError``, ``OSError``, ...) so callers
can catch it the usual way, and its message says what was wrong and how to fix it. The CLI
turns these into one line ``error: ...`` and exit status 2.
"""

__all__ = [
    "PennaviewError",
    "ArgumentError",
    "ImageReadError",
    "UnsupportedFormatError",
    "RoiError",
    "ScaleRequiredError",
    "MeasurementError",
    "ModelParameterError",
    "GeometricLimitError",
    "IntegratorError",
    "TimingError",
]


class PennaviewError(Exception):
    """Base class of every exception pennaview raises on purpose.

    Parameters
    ----------
    message : str
        What was wrong and how to fix it; the CLI prints it as one line ``error: message``.

    Examples
    --------
    >>> try:
    ...     raise RoiError("`roi` 0,0,0,0 is empty")
    ... except ValueError as exc:  # each subclass is also a built-in exception
    ...     isinstance(exc, PennaviewError), str(exc)
    (True, '`roi` 0,0,0,0 is empty')
    """


class ArgumentError(PennaviewError, ValueError):
    """A library function's argument is out of its range or of the wrong kind.

    Parameters
    ----------
    message : str
        The argument as named in Python (```mm_per_px```), what it got and what it takes; the
        command line turns the name into its option (``--mm-per-px``).

    Examples
    --------
    >>> import pennaview as pv, numpy as np
    >>> try:
    ...     pv.measure(np.zeros((64, 64), np.float32), rise="up")
    ... except ArgumentError as exc:
    ...     print(exc)
    `rise` must be 'right' or 'left' (which way the fascicles rise on screen), got 'up'
    """


class ImageReadError(PennaviewError, OSError):
    """A file could not be read as an image (missing, empty, truncated or corrupt).

    Parameters
    ----------
    message : str
        The file and what is wrong with it.
    """


class UnsupportedFormatError(PennaviewError, ValueError):
    """The file is of a kind pennaview does not read.

    Parameters
    ----------
    message : str
        The file, the kind found and the kinds that are read.
    """


class RoiError(PennaviewError, ValueError):
    """A region of interest is malformed, empty or outside the image.

    Parameters
    ----------
    message : str
        The region as given and the limits it must keep.
    """


class ScaleRequiredError(PennaviewError, ValueError):
    """A physical scale (mm per pixel) is needed but none was given or found.

    Parameters
    ----------
    message : str
        What needs the scale and how to give one.
    """


class MeasurementError(PennaviewError, RuntimeError):
    """The image holds too little evidence to measure the requested quantity.

    Parameters
    ----------
    message : str
        The quantity and why it could not be measured.
    """


class ModelParameterError(PennaviewError, ValueError):
    """A model parameter is outside its physical range.

    Parameters
    ----------
    message : str
        The parameter, its value and the range it must lie in.
    """


class GeometricLimitError(PennaviewError, RuntimeError):
    """A simulation reached a geometric limit (for example pennation reaching 90 degrees).

    Parameters
    ----------
    message : str
        The limit reached, and when where known.
    """


class IntegratorError(PennaviewError, RuntimeError):
    """The ODE integrator failed (step size underflow, non-finite state).

    Nothing past that point can be trusted; tighten the tolerances, shorten the run or lower
    the loads.

    Parameters
    ----------
    message : str
        The integrator's reason and what to change.
    """


class TimingError(PennaviewError, ValueError):
    """A cine input has no frame times and no frame rate was given.

    Parameters
    ----------
    message : str
        The input and how to give its frame rate (``fps_hz``).
    """
