"""The paper's 2D pennate-muscle models, the three dynamics problems and Table 2."""

from pennaview.models.base import ModelKind, Problem, SimulationResult
from pennaview.models.loads import Function, Sampled, Signal, Step, as_signal
from pennaview.models.problems import simulate
from pennaview.models.ww import BipennateWW, FusiformWW, UnipennateWW, WWPart

__all__ = [
    "ModelKind", "Problem", "SimulationResult",
    "Signal", "Step", "Function", "Sampled", "as_signal",
    "simulate",
    "UnipennateWW", "BipennateWW", "FusiformWW", "WWPart",
]
