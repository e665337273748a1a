"""Overlays and time-series figures (matplotlib). Only the CLI and scripts import this package."""

from pennaview.plot._save import encode_figure, figure_format, save_figure

__all__ = ["encode_figure", "figure_format", "save_figure"]
