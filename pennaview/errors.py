"""Exceptions raised by pennaview.

Every project exception subclasses a built-in (``ValueError``, ``OSError``, ...) so callers
can catch it the usual way, and its message says what was wrong and how to fix it. The CLI
turns these into one line ``error: ...`` and exit status 2.
"""

__all__ = [
    "PennaviewError",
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
    """Base class of every exception pennaview raises on purpose."""


class ImageReadError(PennaviewError, OSError):
    """A file could not be read as an image (missing, empty, truncated or corrupt)."""


class UnsupportedFormatError(PennaviewError, ValueError):
    """The file is of a kind pennaview does not read."""


class RoiError(PennaviewError, ValueError):
    """A region of interest is malformed, empty or outside the image."""


class ScaleRequiredError(PennaviewError, ValueError):
    """A physical scale (mm per pixel) is needed but none was given or found."""


class MeasurementError(PennaviewError, RuntimeError):
    """The image holds too little evidence to measure the requested quantity."""


class ModelParameterError(PennaviewError, ValueError):
    """A model parameter is outside its physical range."""


class GeometricLimitError(PennaviewError, RuntimeError):
    """A simulation reached a geometric limit (for example pennation reaching 90 degrees)."""


class IntegratorError(PennaviewError, RuntimeError):
    """The ODE integrator failed (step size underflow, non-finite state): nothing past that
    point can be trusted; tighten the tolerances, shorten the run or lower the loads."""


class TimingError(PennaviewError, ValueError):
    """A cine input has no frame times and no frame rate was given."""
