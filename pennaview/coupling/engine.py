"""The few model calls the coupling makes, in one place: build a model from initial conditions,
run problem 3 (loads -> motion) and problem 1 (motion -> internal force) on given times.

Examples
--------
>>> from pennaview.coupling.initial import initial_conditions_from_values
>>> import math
>>> ic = initial_conditions_from_values(pennation_rad=math.radians(15.0), thickness_m=0.02)
>>> m = build_from_initial("ww-uni", (ic,))
>>> round(m.l0_m, 5), round(math.degrees(m.alpha_p0_rad), 3)
(0.07727, 15.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
import numpy as np

from pennaview.coupling.initial import InitialConditions
from pennaview.errors import ModelParameterError
from pennaview.models import ModelKind, Problem, build_model, simulate

__all__ = ["parse_kind", "n_parts_of", "build_from_initial", "run_forward", "run_inverse",
           "STARTABLE"]

#: Models that can start from an image: the pennate ones whose geometry is (alpha_p0, l0, tt);
#: ``thelen`` takes the image's fibre as its optimal fibre (l_opt = tt / sin(alpha_p0)).
STARTABLE = (ModelKind.WW_UNI, ModelKind.WW_BI, ModelKind.BZ_UNI, ModelKind.BZ_BI,
             ModelKind.THELEN)


def parse_kind(kind: ModelKind | str) -> ModelKind:
    """``"ww-uni"`` -> :class:`ModelKind`, refusing models that cannot start from an image.

    Parameters
    ----------
    kind : ModelKind or str
        A model name (``ModelKind`` value).

    Returns
    -------
    ModelKind
        One of :data:`STARTABLE`.

    Raises
    ------
    ModelParameterError
        An unknown model, or one that cannot start from an image (fusiform, Hill-Zajac).

    Examples
    --------
    >>> parse_kind("bz-bi").name
    'BZ_BI'
    """
    try:
        k = ModelKind(kind)
    except ValueError:
        names = ", ".join(k.value for k in STARTABLE)
        raise ModelParameterError(f"`model` must be one of {names}, got {kind!r}") from None
    if k not in STARTABLE:
        names = ", ".join(k.value for k in STARTABLE)
        why = ("has no pennation to take from the image" if k is ModelKind.FUSIFORM
               else "is driven by the WW model's outputs, not by loads")
        raise ModelParameterError(f"the {k.value} model {why}; use one of {names}")
    return k


def n_parts_of(kind: ModelKind | str) -> int:
    """1 for a unipennate model, 2 for a bipennate one.

    Parameters
    ----------
    kind : ModelKind or str

    Returns
    -------
    int

    Raises
    ------
    ModelParameterError
        As :func:`parse_kind`.

    Examples
    --------
    >>> n_parts_of("ww-bi"), n_parts_of("thelen")
    (2, 1)
    """
    return 2 if parse_kind(kind) in (ModelKind.WW_BI, ModelKind.BZ_BI) else 1


def build_from_initial(kind: ModelKind | str, initial: Sequence[InitialConditions], **params):
    """A model with Table 1's mechanics and the image's geometry (one initial per part).

    Parameters
    ----------
    kind : ModelKind or str
        One of :data:`STARTABLE`.
    initial : sequence of InitialConditions
        One per part: one for a unipennate model, two (left, right) for a bipennate one.
    **params
        Table 1 fields to override (for example ``K1_n_per_m=900.0``), handed to
        :func:`pennaview.models.build_model`.

    Returns
    -------
    model
        A model of :mod:`pennaview.models` with ``alpha_p0`` and ``tt`` from ``initial``
        (``l0 = tt / sin(alpha_p0)``).

    Raises
    ------
    ModelParameterError
        As :func:`parse_kind`; the wrong number of initial conditions; a parameter the
        model refuses, or one the image sets (``alpha0_deg``, ``tt_m``, ``l0_m``).
    """
    k = parse_kind(kind)
    initial = tuple(initial)
    n = n_parts_of(k)
    if len(initial) != n:
        what = "two regions, one per part (left, right)" if n == 2 else "one region"
        raise ModelParameterError(f"the {k.value} model needs {what}; got {len(initial)}")
    taken = [name for name in ("alpha0_deg", "tt_m", "l0_m") if name in params]
    if taken:
        raise ModelParameterError(
            f"`{taken[0]}` comes from the measured image (pennation and thickness; "
            "l0 = tt / sin(alpha_p0)) when the model starts from an image; leave it out")
    alpha = [ic.alpha_p0_deg for ic in initial]
    tt = [ic.tt_m for ic in initial]
    # Only tt is passed: the models derive l0 = tt / sin(alpha_p0) themselves, the same mapping.
    one = n == 1
    return build_model(k.value, alpha0_deg=alpha[0] if one else tuple(alpha),
                       tt_m=tt[0] if one else tuple(tt), **params)


def run_forward(model, *, t_s: np.ndarray, p_n, f_ext_n):
    """Problem 3 from rest at ``t_s[0] = 0``: the model's motion under the loads.

    Parameters
    ----------
    model
        From :func:`build_from_initial`.
    t_s : ndarray, shape (n,)
        Output times, seconds, increasing from 0.
    p_n, f_ext_n
        Internal and external force, N, in any form :func:`pennaview.models.simulate` takes
        (a number, ``f(t)``, a ``(t_s, values)`` pair, ...). For a ``thelen`` model ``p_n`` is
        its excitation (0-1): it is driven by an excitation, not by an internal force.

    Returns
    -------
    SimulationResult
        Its series may stop early (``status == "geometric_limit"``).

    Raises
    ------
    ModelParameterError
        Fewer than two times, a first time other than 0, or bad loads.
    GeometricLimitError
        The solution ran away.
    IntegratorError
        The integrator failed.
    """
    t = _times(t_s)
    if model.kind is ModelKind.THELEN:
        return simulate(model, problem=Problem.DISPLACEMENT, excitation=p_n, f_ext_n=f_ext_n,
                        t_eval_s=t, t_end_s=float(t[-1]))
    return simulate(model, problem=Problem.DISPLACEMENT, p_n=p_n, f_ext_n=f_ext_n,
                    t_eval_s=t, t_end_s=float(t[-1]))


def run_inverse(model, *, t_s: np.ndarray, x_m, f_ext_n):
    """Problem 1: the internal force ``P(t)`` that makes the insertion follow ``x_m``.

    Parameters
    ----------
    model
        From :func:`build_from_initial`.
    t_s : ndarray, shape (n,)
        Output times, seconds, increasing from 0.
    x_m, f_ext_n
        Insertion displacement (m, positive = shortening) and external force (N), in any
        form :func:`pennaview.models.simulate` takes.

    Returns
    -------
    SimulationResult
        ``p_n`` holds the force found.

    Raises
    ------
    ModelParameterError
        Fewer than two times, a first time other than 0, bad inputs, or a model without
        problem 1.
    GeometricLimitError
        The solution ran away.
    IntegratorError
        The integrator failed.
    """
    t = _times(t_s)
    return simulate(model, problem=Problem.INTERNAL_FORCE, x_m=x_m, f_ext_n=f_ext_n,
                    t_eval_s=t, t_end_s=float(t[-1]))


def _times(t_s) -> np.ndarray:
    t = np.asarray(t_s, dtype=float).ravel()
    if t.size < 2 or not math.isclose(t[0], 0.0, abs_tol=1e-12):
        raise ModelParameterError("the model needs at least two frame times starting at 0 s")
    return t
