"""Measurement: angles, thickness and fascicle length from one image, as result dataclasses."""

from pennaview.measurement.measure import measure
from pennaview.measurement.params import MeasureParams
from pennaview.measurement.result import CONTRACT_KEYS, LineFit, Measurement, Rise

__all__ = ["measure", "MeasureParams", "Measurement", "LineFit", "Rise", "CONTRACT_KEYS"]
