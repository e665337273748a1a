"""The paper's 2D pennate-muscle models, the three dynamics problems and Table 2.

Models (frozen dataclasses, SI units, ``table1()`` constructors): :class:`UnipennateWW`,
:class:`UnipennateBZ`, :class:`HillZajac`, :class:`BipennateWW`, :class:`BipennateBZ`,
:class:`FusiformWW`, and beyond the paper :class:`Thelen2003` (OpenSim's Hill-type muscle); :func:`build_model` makes any of them from a kind and the image numbers.
:func:`simulate` runs problem 1, 2 or 3 (:class:`Problem`) and returns a
:class:`SimulationResult`; :func:`table2` recomputes the paper's Table 2. See ``docs/models.md``.

Examples
--------
>>> from pennaview.models import build_model, simulate
>>> r = simulate(build_model("ww-uni", alpha0_deg=15.0, l0_m=0.3429))
>>> round(r.final["x0_m"], 5)
0.038
"""

from pennaview.models.base import ModelKind, Problem, SimulationResult
from pennaview.models.build import build_model, parse_alpha0, static_equilibrium_ww, static_force_ratio
from pennaview.models.bz import BipennateBZ, BZLaw, UnipennateBZ
from pennaview.models.curves import ThelenCurves
from pennaview.models.hill_zajac import HillZajac, hill_zajac_outputs
from pennaview.models.loads import Function, Sampled, Signal, Step, as_signal
from pennaview.models.problems import simulate
from pennaview.models.driver import Integration, MuscleModel, RunStatus, Setup, integrate
from pennaview.models.table2 import PAPER_TABLE2, Table2Row, table2
from pennaview.models.thelen import (Thelen2003, fibre_length_from_pennation_m, fibre_state,
                                     static_equilibrium, x_from_fibre_length)
from pennaview.models.ww import BipennateWW, FusiformWW, UnipennateWW, WWPart

__all__ = [
    "ModelKind", "Problem", "SimulationResult",
    "Signal", "Step", "Function", "Sampled", "as_signal",
    "simulate",
    "UnipennateWW", "BipennateWW", "FusiformWW", "WWPart",
    "UnipennateBZ", "BipennateBZ", "BZLaw",
    "HillZajac", "hill_zajac_outputs", "ThelenCurves",
    "table2", "Table2Row", "PAPER_TABLE2",
    "build_model", "parse_alpha0", "static_force_ratio", "static_equilibrium_ww",
    "Thelen2003", "fibre_state", "static_equilibrium", "x_from_fibre_length",
    "fibre_length_from_pennation_m",
    "RunStatus", "Setup", "Integration", "MuscleModel", "integrate",
]
