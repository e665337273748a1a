"""Build a model from a kind and the few numbers an image gives (pennation, length, thickness).

``build_model`` is the one entry the CLI and the image coupling use: Table 1 supplies every
other parameter. With a thickness ``tt_m`` the length follows the fixed-thickness geometry,
``l0 = tt / sin(alpha_p0)`` (docs/design.md, "Image to model").

Examples
--------
>>> m = build_model("ww-uni", alpha0_deg=15.0, l0_m=0.3429)
>>> type(m).__name__, round(m.tt_m, 5)
('UnipennateWW', 0.08875)
>>> build_model("ww-bi", alpha0_deg=(15.0, 20.0)).right.alpha_p0_rad > 0
True
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pennaview.arguments import choice
from pennaview.errors import ModelParameterError
from pennaview.models.base import DEG, ModelKind, check_pennation, check_positive, stiffness
from pennaview.models.bz import TABLE1_BZ, BipennateBZ, BZLaw, UnipennateBZ
from pennaview.models.hill_zajac import HillZajac
from pennaview.models.thelen import Thelen2003
from pennaview.models.ww import TABLE1_WW, BipennateWW, FusiformWW, UnipennateWW, WWPart

__all__ = ["build_model", "parse_alpha0", "static_force_ratio", "static_equilibrium_ww"]


def parse_alpha0(text: str | float | tuple, *, kind: ModelKind | str) -> tuple[float, ...]:
    """``"15"`` or ``"15,20"`` -> degrees tuple of the length the model needs (2 for bipennate).

    Parameters
    ----------
    text : str, float or tuple
        ``"DEG"``, ``"A,B"``, a number or a pair; a single value for a bipennate model is used
        for both parts.
    kind : ModelKind or str
        The model the angles are for.

    Returns
    -------
    tuple of float
        Degrees, one per part.

    Raises
    ------
    ModelParameterError
        Text that is not numbers (an empty part too: ``"10,"``), or the wrong count for ``kind``.
    ValueError
        An unknown ``kind``.

    Examples
    --------
    >>> parse_alpha0("15,20", kind="ww-bi"), parse_alpha0(15, kind="ww-bi"), parse_alpha0("18", kind="ww-uni")
    ((15.0, 20.0), (15.0, 15.0), (18.0,))
    """
    kind = ModelKind(kind)
    if isinstance(text, str):
        try:
            vals = tuple(float(p) for p in text.split(","))  # an empty part ("10,") is no number
        except ValueError:
            raise ModelParameterError(f"`alpha0_deg` must be DEG or A,B in degrees, got {text!r}") from None
    elif isinstance(text, (tuple, list)):
        vals = tuple(float(v) for v in text)
    else:
        vals = (float(text),)
    two = kind in (ModelKind.WW_BI, ModelKind.BZ_BI)
    if two and len(vals) == 1:
        vals = vals * 2
    if len(vals) != (2 if two else 1):
        need = "A,B (left, right)" if two else "a single angle"
        raise ModelParameterError(f"`alpha0_deg` for {kind.value} must be {need}, got {text!r}")
    return vals


def _length(alpha_deg: float, l0_m, tt_m, default: float | None = None, *,
            allow_zero=False) -> float | None:
    a = alpha_deg * DEG
    check_pennation("alpha0_deg", a, allow_zero=allow_zero)
    if tt_m is not None:
        check_positive("tt_m", tt_m)
        if a == 0:
            raise ModelParameterError("`tt_m` cannot set the length of a fusiform model (zero pennation)")
        derived = tt_m / math.sin(a)
        if l0_m is not None:
            check_positive("l0_m", l0_m)
            if tt_m >= l0_m:
                raise ModelParameterError(
                    f"`tt_m` = {tt_m:g} m must be less than `l0_m` = {l0_m:g} m "
                    "(the thickness is the fibre length times sin(alpha_p0))")
            if not math.isclose(derived, l0_m, rel_tol=1e-6):
                raise ModelParameterError(
                    f"`l0_m` = {l0_m:g} m and `tt_m` = {tt_m:g} m disagree with `alpha0_deg` = "
                    f"{alpha_deg:g} deg: the fixed-thickness geometry needs l0 = tt/sin(alpha0) "
                    f"= {derived:.6g} m; give one of them")
        return derived
    if l0_m is None:
        return default
    check_positive("l0_m", l0_m)
    return float(l0_m)


def build_model(kind: ModelKind | str, *, alpha0_deg=None, l0_m=None, tt_m=None,
                bz_law: BZLaw | str = BZLaw.LINEAR_PLUS_CUBIC, **overrides):
    """A model of ``kind`` with Table 1 parameters and the given geometry.

    Parameters
    ----------
    kind : ``ww-uni``, ``bz-uni``, ``hill-zajac``, ``ww-bi``, ``bz-bi``, ``fusiform`` or
        ``thelen`` (its ``l0_m`` is the optimal fibre length, default Table 1's belly 0.1524 m).
    alpha0_deg : initial pennation in degrees; ``(A, B)`` or ``"A,B"`` for a bipennate model.
        Default: Table 1's 15 degrees (each part), none for ``fusiform`` (which takes only 0).
    l0_m : initial length; default Table 1's. For a bipennate model one value (both parts) or
        a ``(left, right)`` pair.
    tt_m : thickness; sets ``l0 = tt / sin(alpha0)`` (must agree with ``l0_m`` if both given);
        a pair for a bipennate model.
    bz_law : reading of the BZ nonlinearity (:class:`~pennaview.models.bz.BZLaw` or its value).
    **overrides : other fields of the model's dataclass (for example ``K1_n_per_m=900.0``),
        validated like the rest.

    Returns
    -------
    UnipennateWW, UnipennateBZ, HillZajac, BipennateWW, BipennateBZ, FusiformWW or Thelen2003

    Raises
    ------
    ModelParameterError
        An unknown kind, a parameter out of range or one the model does not have.

    Examples
    --------
    >>> m = build_model("ww-uni", alpha0_deg=20.0, tt_m=0.02)
    >>> type(m).__name__, round(m.l0_m, 5)                   # l0 = tt / sin(alpha0)
    ('UnipennateWW', 0.05848)
    >>> len(build_model("ww-bi", alpha0_deg="15,20").parts)
    2
    """
    bz_law = choice(BZLaw, bz_law, "bz_law", error=ModelParameterError)
    model = _build(kind, alpha0_deg=alpha0_deg, l0_m=l0_m, tt_m=tt_m, bz_law=bz_law)
    if overrides:
        fields = set(model.__dataclass_fields__)
        bad = sorted(set(overrides) - fields)
        if bad:
            raise ModelParameterError(
                f"{type(model).__name__} has no parameter {', '.join(map(repr, bad))}")
        model = replace(model, **overrides)
    return model


def _build(kind, *, alpha0_deg, l0_m, tt_m, bz_law):
    try:
        kind = ModelKind(kind)
    except ValueError:
        names = ", ".join(k.value for k in ModelKind)
        raise ModelParameterError(f"`model` must be one of {names}; got {kind!r}") from None
    if kind is ModelKind.FUSIFORM:
        (a,) = parse_alpha0(0.0 if alpha0_deg is None else alpha0_deg, kind=kind)
        if a != 0.0:
            raise ModelParameterError("the fusiform model has zero pennation; leave `alpha0_deg` out or 0")
        if tt_m is not None:
            raise ModelParameterError("the fusiform model has no thickness parameter (`tt_m`)")
        return FusiformWW.table1(l0_m=_length(0.0, l0_m, None, TABLE1_WW["l0_m"], allow_zero=True))
    angles = parse_alpha0(15.0 if alpha0_deg is None else alpha0_deg, kind=kind)  # Table 1's
    if kind is ModelKind.WW_UNI:
        return UnipennateWW.table1(alpha_p0_deg=angles[0],
                                   l0_m=_length(angles[0], l0_m, tt_m, TABLE1_WW["l0_m"]))
    if kind is ModelKind.THELEN:
        # the image's fibre is taken at its optimal length: l_opt = tt / sin(alpha_opt)
        return Thelen2003.table1(alpha_opt_deg=angles[0],
                                 l_opt_m=_length(angles[0], l0_m, tt_m, 0.1524))
    if kind is ModelKind.HILL_ZAJAC:
        return HillZajac.table1(alpha_p0_deg=angles[0],
                                l0_m=_length(angles[0], l0_m, tt_m, TABLE1_WW["l0_m"]))
    if kind is ModelKind.BZ_UNI:
        return UnipennateBZ.table1(alpha_p0_deg=angles[0], law=BZLaw(bz_law),
                                   l0_m=_length(angles[0], l0_m, tt_m, TABLE1_BZ["l0_m"]))
    a, b = angles
    l0s, tts = _pair(l0_m, "l0_m"), _pair(tt_m, "tt_m")
    if kind is ModelKind.WW_BI:
        dflt = TABLE1_WW["l0_m"]
        left = WWPart.table1(alpha_p0_deg=a, l0_m=_length(a, l0s[0], tts[0], dflt))
        right = WWPart.table1(alpha_p0_deg=b, l0_m=_length(b, l0s[1], tts[1], dflt))
        return BipennateWW(m_kg=TABLE1_WW["m_kg"][0], left=left, right=right)
    given = [(l0s[i], tts[i]) for i in range(2)]
    # no length given -> None: BipennateBZ.table1 picks Table 1's length for that case
    lengths = [None if l is None and t is None else _length(ang, l, t)
               for ang, (l, t) in zip((a, b), given)]
    return BipennateBZ.table1(alpha_deg=a, beta_deg=b, l0_left_m=lengths[0],
                              l0_right_m=lengths[1], law=BZLaw(bz_law))


def _pair(v, name):
    """A bipennate length: one value for both parts or a ``(left, right)`` pair."""
    if isinstance(v, (tuple, list)):
        if len(v) != 2:
            raise ModelParameterError(f"`{name}` for a bipennate model is one value or (left, right)")
        return tuple(v)
    return (v, v)


def static_force_ratio(alpha_deg):
    """Fig. 17's normalised static force ``F_ext / F_m = cos(alpha_p)`` (eq. 1).

    Parameters
    ----------
    alpha_deg : float or array-like
        Pennation angles in [0, 90) degrees.

    Returns
    -------
    ndarray
        ``cos(alpha_p)``, the shape of ``alpha_deg``.

    Raises
    ------
    ModelParameterError
        An angle outside [0, 90) degrees or not finite.

    Examples
    --------
    >>> static_force_ratio([0.0, 60.0]).round(3).tolist()
    [1.0, 0.5]
    """
    a = np.asarray(alpha_deg, dtype=float)
    if np.any((a < 0) | (a >= 90)) or not np.all(np.isfinite(a)):
        raise ModelParameterError("`alpha_deg` must lie in [0, 90) degrees")
    return np.cos(np.radians(a))


def static_equilibrium_ww(model: UnipennateWW, *, p_n: float = 50.0, f_ext_n: float = 10.0) -> dict:
    """Rest state of a unipennate WW model under constant loads (scalar root in ``x``).

    Statics of eq. (3): the upper fragment carries ``f = -F_ext / cos(alpha_p)`` (line 1), the
    lower one the same (lines 2 + 3), the active one ``P + f``; so
    ``x0 = f/K0 + (P + f)/K1 + f/K2``, solved together with the geometry ``x0(x)``.

    Parameters
    ----------
    model : UnipennateWW
    p_n, f_ext_n : float
        The constant internal and external forces, N.

    Returns
    -------
    dict
        ``x_m`` and ``x0_m`` (m), ``alpha_deg`` (degrees), ``stiffness_n_per_m`` (N/m).

    Raises
    ------
    ModelParameterError
        No equilibrium before the geometric limit for these loads.

    Examples
    --------
    >>> from pennaview.models import UnipennateWW
    >>> eq = static_equilibrium_ww(UnipennateWW.table1())
    >>> sorted(eq), eq["alpha_deg"] > 15
    (['alpha_deg', 'stiffness_n_per_m', 'x0_m', 'x_m'], True)
    """
    from scipy.optimize import brentq

    from pennaview.models.geometry import fibre_state

    k0, k1, k2 = model.K0_n_per_m, model.K1_n_per_m, model.K2_n_per_m

    def resid(x):
        g = fibre_state(x, l0_m=model.l0_m, alpha_p0_rad=model.alpha_p0_rad)
        f = -f_ext_n / g.cos_alpha
        return f / k0 + (p_n + f) / k1 + f / k2 - g.x0_m

    hi = model.l0_m * math.cos(model.alpha_p0_rad) * (1 - 1e-9)
    lo = -model.l0_m
    if resid(lo) * resid(hi) > 0:
        raise ModelParameterError("no static equilibrium before the geometric limit for these loads")
    x = brentq(resid, lo, hi, xtol=1e-15, rtol=1e-13)
    g = fibre_state(x, l0_m=model.l0_m, alpha_p0_rad=model.alpha_p0_rad)
    return {"x_m": x, "x0_m": g.x0_m, "alpha_deg": math.degrees(g.alpha_rad),
            "stiffness_n_per_m": float(stiffness(f_ext_n, g.x0_m, g.cos_alpha))}
