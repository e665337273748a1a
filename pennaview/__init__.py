"""pennaview: pennate muscle architecture from ultrasound, and the 2D muscle models it starts."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("pennaview")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

__all__ = ["__version__"]
