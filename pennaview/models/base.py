"""Shared pieces of the muscle models: variant enums, parameter checks, the result dataclass."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from pennaview.errors import ModelParameterError
from pennaview.models.driver import RunStatus
from pennaview.types import read_only

__all__ = [
    "ModelKind",
    "Problem",
    "SimulationResult",
    "check_positive",
    "check_non_negative",
    "check_pennation",
    "DEG",
]

DEG = math.pi / 180.0


class ModelKind(str, enum.Enum):
    """The paper's six models and ``thelen``, with the names the CLI and ``table2 --json`` use.

    Attributes
    ----------
    WW_UNI, BZ_UNI, HILL_ZAJAC : str
        ``"ww-uni"``, ``"bz-uni"``, ``"hill-zajac"``: the unipennate models (paper 2.2-2.4).
    WW_BI, BZ_BI : str
        ``"ww-bi"``, ``"bz-bi"``: the bipennate models (paper 2.5, 2.6).
    FUSIFORM : str
        ``"fusiform"``: the unipennate WW model at zero pennation.
    THELEN : str
        ``"thelen"``: OpenSim's ``Thelen2003Muscle``, beyond the paper.

    Examples
    --------
    >>> ModelKind("ww-bi") is ModelKind.WW_BI, ModelKind.THELEN == "thelen", len(ModelKind)
    (True, True, 7)
    """

    WW_UNI = "ww-uni"
    BZ_UNI = "bz-uni"
    HILL_ZAJAC = "hill-zajac"
    WW_BI = "ww-bi"
    BZ_BI = "bz-bi"
    FUSIFORM = "fusiform"
    THELEN = "thelen"  # beyond the paper: OpenSim's Thelen2003Muscle (docs/design.md)


class Problem(enum.IntEnum):
    """The three dynamics problems of paper section 2.1.

    1: given ``x(t)`` and ``F_ext(t)`` find ``P(t)``; 2: given ``x(t)`` and ``P(t)`` find
    ``F_ext(t)``; 3: given ``F_ext(t)`` and ``P(t)`` find ``x(t)`` (the paper's simulations).

    Attributes
    ----------
    INTERNAL_FORCE : int
        1: the internal force ``P(t)`` from ``x(t)`` and ``F_ext(t)``.
    EXTERNAL_FORCE : int
        2: the external force ``F_ext(t)`` from ``x(t)`` and ``P(t)``.
    DISPLACEMENT : int
        3: the insertion displacement ``x(t)`` from ``F_ext(t)`` and ``P(t)``.

    Examples
    --------
    >>> Problem(3) is Problem.DISPLACEMENT, int(Problem.INTERNAL_FORCE), Problem.EXTERNAL_FORCE.name
    (True, 1, 'EXTERNAL_FORCE')
    """

    INTERNAL_FORCE = 1
    EXTERNAL_FORCE = 2
    DISPLACEMENT = 3


def check_positive(name: str, value: float) -> None:
    """Raise :class:`ModelParameterError` unless ``value`` is finite and > 0.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : float
        The value to check (a real number; ``bool`` and strings fail).

    Raises
    ------
    ModelParameterError
        ``value`` is not a positive finite number.

    Examples
    --------
    >>> check_positive("l0_m", 0.3429)
    >>> check_positive("l0_m", 0.0)
    Traceback (most recent call last):
    ...
    pennaview.errors.ModelParameterError: `l0_m` must be a positive finite number, got 0.0
    """
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value) and value > 0):
        raise ModelParameterError(f"`{name}` must be a positive finite number, got {value!r}")


def check_non_negative(name: str, value: float) -> None:
    """Raise :class:`ModelParameterError` unless ``value`` is finite and >= 0.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : float
        The value to check.

    Raises
    ------
    ModelParameterError
        ``value`` is negative, not finite or not a number.
    """
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)
            and value >= 0):
        raise ModelParameterError(f"`{name}` must be a finite number >= 0, got {value!r}")


def check_pennation(name: str, alpha_rad: float, *, allow_zero: bool = False) -> None:
    """Raise :class:`ModelParameterError` unless the pennation lies in (0, 90) degrees.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    alpha_rad : float
        The pennation angle, rad.
    allow_zero : bool
        Accept 0 as well, ``[0, 90)`` degrees (a fusiform muscle).

    Raises
    ------
    ModelParameterError
        ``alpha_rad`` is outside the range or not a finite number (the message gives degrees).

    Examples
    --------
    >>> check_pennation("alpha_p0", 0.0, allow_zero=True)
    >>> check_pennation("alpha_p0", math.pi / 2)
    Traceback (most recent call last):
    ...
    pennaview.errors.ModelParameterError: `alpha_p0` must lie in (0, 90) degrees, got 90.0 deg
    """
    ok = isinstance(alpha_rad, (int, float, np.floating, np.integer)) and math.isfinite(alpha_rad)
    lo_ok = ok and (alpha_rad >= 0 if allow_zero else alpha_rad > 0)
    if not (lo_ok and alpha_rad < math.pi / 2):
        deg = math.degrees(alpha_rad) if ok else alpha_rad
        span = "[0, 90)" if allow_zero else "(0, 90)"
        raise ModelParameterError(f"`{name}` must lie in {span} degrees, got {deg!r} deg")


@dataclass(frozen=True)
class SimulationResult:
    """Time series of one simulation (any model, any problem).

    Part quantities have shape ``(n_parts, n_t)``: one row for a unipennate or fusiform model,
    two (left, right) for a bipennate one.

    Attributes
    ----------
    model : :class:`ModelKind`.
    problem : :class:`Problem`.
    t_s : ``(n_t,)`` times.
    x_m : ``(n_t,)`` insertion (muscle-axis) displacement, positive = shortening.
        BZ models: ``x1`` (unipennate, the fibre end projected on the axis) or ``x_z``
        (bipennate, the tendon mass).
    x0_m : ``(n_parts, n_t)`` fibre shortening (WW ``x0``, BZ ``x_w`` / ``x2``, ``x3``).
    alpha_rad : ``(n_parts, n_t)`` pennation angle.
    stiffness_n_per_m : ``(n_parts, n_t)`` ``F_ext / (x0 cos(alpha_p))``; ``nan`` where
        ``x0 = 0`` (at ``t = 0``), where it is undefined.
    p_n : ``(n_parts, n_t)`` internal (contractile element) force.
    f_ext_n : ``(n_t,)`` external force.
    extra : name -> ``(n_t,)`` array: the model's other outputs (``x1_m``, ``x2_m``, ...).
    final : name -> float or list of floats, the state at the last time, degrees for angles.
    status : :class:`~pennaview.models.driver.RunStatus` (a ``str`` enum: ``"ok"``,
        ``"geometric_limit"`` or, BZ models, ``"diverged"``).
    message : empty, or why the run stopped early.
    nfev : number of right-hand-side evaluations the integrator made.
    warnings : outputs outside their physical range, each naming the equation responsible.

    Examples
    --------
    >>> from pennaview.models import UnipennateWW, simulate
    >>> r = simulate(UnipennateWW.table1(), n_samples=11)
    >>> r.t_s.shape, r.alpha_rad.shape, r.n_parts, r.status.value
    ((11,), (1, 11), 1, 'ok')
    """

    model: ModelKind
    problem: Problem
    t_s: np.ndarray
    x_m: np.ndarray
    x0_m: np.ndarray
    alpha_rad: np.ndarray
    stiffness_n_per_m: np.ndarray
    p_n: np.ndarray
    f_ext_n: np.ndarray
    extra: dict = field(default_factory=dict)
    final: dict = field(default_factory=dict)
    status: RunStatus = RunStatus.OK
    message: str = ""
    nfev: int = 0
    warnings: tuple[str, ...] = ()

    def __post_init__(self):
        for name in ("t_s", "x_m", "x0_m", "alpha_rad", "stiffness_n_per_m", "p_n", "f_ext_n"):
            object.__setattr__(self, name, read_only(getattr(self, name)))
        object.__setattr__(self, "extra", {k: read_only(v) for k, v in self.extra.items()})

    @property
    def n_parts(self) -> int:
        """Number of parts: 1 (unipennate, fusiform) or 2 (bipennate), the rows of ``x0_m``."""
        return int(self.x0_m.shape[0])




def stiffness(f_ext_n, x0_m, cos_alpha):
    """``F_ext / (x0 cos(alpha_p))``; ``nan`` where ``x0 = 0`` or ``alpha_p = 90`` deg.

    Examples
    --------
    >>> stiffness(np.array([10.0, 10.0, 10.0]), np.array([0.0, 0.04, 0.05]), np.array([0.9, 0.5, 0.0]))
    array([ nan, 500.,  nan])
    """
    c = np.asarray(cos_alpha, dtype=float)
    den = np.asarray(x0_m, dtype=float) * c
    with np.errstate(all="ignore"):  # the entries it could warn about are replaced below
        out = np.asarray(f_ext_n, dtype=float) / den
    # undefined where x0 = 0 (t = 0) and at the 90 deg geometric limit (cos = 0)
    return np.where((den == 0.0) | (np.abs(c) < 1e-9), np.nan, out)


def final_dict(res_kwargs: dict) -> dict:
    """The ``final`` mapping: last sample, angles in degrees, lists for two-part models."""
    def last(a):
        a = np.asarray(a, dtype=float)
        if a.ndim == 2:
            v = a[:, -1].tolist()
            return v[0] if len(v) == 1 else v
        return float(a[-1])

    out = {
        "t_s": last(res_kwargs["t_s"]),
        "x_m": last(res_kwargs["x_m"]),
        "x0_m": last(res_kwargs["x0_m"]),
        "alpha_deg": _deg(last(res_kwargs["alpha_rad"])),
        "stiffness_n_per_m": last(res_kwargs["stiffness_n_per_m"]),
        "p_n": last(res_kwargs["p_n"]),
        "f_ext_n": last(res_kwargs["f_ext_n"]),
    }
    for k, v in res_kwargs.get("extra", {}).items():
        out[k] = last(v)
    return out


def _deg(v):
    if isinstance(v, list):
        return [math.degrees(a) for a in v]
    return math.degrees(v)
