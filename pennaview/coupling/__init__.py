"""Image measurements -> model initial conditions; model predictions against measured frames."""

from pennaview.coupling.comparison import Comparison, PartComparison, compare
from pennaview.coupling.fitting import FitResult, fit
from pennaview.coupling.force import ForceEstimate, estimate_force
from pennaview.coupling.initial import InitialConditions, initial_conditions
from pennaview.coupling.series import MeasuredSeries, measure_series
from pennaview.coupling.start import ImageStart, from_image, from_image_bipennate

__all__ = [
    "InitialConditions", "initial_conditions",
    "MeasuredSeries", "measure_series",
    "ImageStart", "from_image", "from_image_bipennate",
    "Comparison", "PartComparison", "compare",
    "ForceEstimate", "estimate_force",
    "FitResult", "fit",
]
