"""Overlays and time-series figures (matplotlib). Only the CLI and scripts import this package."""
