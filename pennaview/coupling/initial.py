"""Image measurement -> model initial conditions (``docs/design.md``, "Image to model").

The paper's models keep the muscle thickness ``tt`` constant and need ``l * sin(alpha_p) = tt``
at every instant, so the initial fibre length is *derived*, not measured:

    alpha_p0 = measured pennation,   tt = measured thickness (m),   l0 = tt / sin(alpha_p0).

The measured fascicle length also feels the aponeuroses' tilt (it runs between two lines that
need not be parallel), so it differs from ``l0``; it is kept beside ``l0`` with the difference,
so the user sees how far the image departs from the model's geometry.

Examples
--------
>>> from pennaview.measurement.result import Measurement, LineFit, Rise
>>> from pennaview.types import Roi
>>> import math
>>> flat = LineFit(50.0, 20.0, 0.0, 0.0)
>>> m = Measurement(Roi(0, 0, 100, 100), Rise.RIGHT, math.radians(20.0), flat,
...                 LineFit(50.0, 120.0, 0.0, 0.0), 100.0, 300.0, 0.9)
>>> ic = initial_conditions(m, mm_per_px=0.2)
>>> round(ic.alpha_p0_deg, 3), round(ic.tt_m, 4), round(ic.l0_m, 5)
(20.0, 0.02, 0.05848)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pennaview.errors import MeasurementError, ScaleRequiredError
from pennaview.measurement.result import Measurement
from pennaview.types import check_mm_per_px

__all__ = [
    "InitialConditions",
    "initial_conditions",
    "initial_conditions_from_values",
    "resolve_scale",
    "SCALE_HINT",
]

SCALE_HINT = (
    "give the pixel size as `mm_per_px` (millimetres per pixel: the mm between two ticks "
    "of the scanner's depth ruler divided by their distance in px, for example 10 mm over "
    "126.1 px = 0.0793; not the depth over the image height, which also counts the margins), "
    "or use a DICOM file whose PixelSpacing or ultrasound-region PhysicalDeltaX/Y tags carry it"
)


@dataclass(frozen=True)
class InitialConditions:
    """One model part started from one image measurement. SI units, radians.

    Attributes
    ----------
    alpha_p0_rad : float
        Initial pennation angle (the measured pennation).
    tt_m : float
        Constant muscle thickness (the measured thickness).
    l0_m : float
        Initial fibre length ``tt / sin(alpha_p0)`` (what the model's geometry requires).
    fascicle_length_measured_m : float or None
        The measured fascicle length; None when it was not measured.
    fascicle_length_diff_m : float or None
        ``measured - l0``.
    mm_per_px : float
        The scale used (NaN when the values were given in SI units).

    Examples
    --------
    >>> ic = InitialConditions(math.radians(20.0), 0.02, 0.02 / math.sin(math.radians(20.0)), None, None, 0.1)
    >>> round(ic.alpha_p0_deg, 3), ic.to_dict()["l0_m"], ic.to_dict()["fascicle_length_measured_m"]
    (20.0, 0.0584761, None)
    """

    alpha_p0_rad: float
    tt_m: float
    l0_m: float
    fascicle_length_measured_m: float | None
    fascicle_length_diff_m: float | None
    mm_per_px: float

    @property
    def alpha_p0_deg(self) -> float:
        """:attr:`alpha_p0_rad` in degrees."""
        return math.degrees(self.alpha_p0_rad)

    def to_dict(self) -> dict:
        """The ``initial`` object of ``compare --json`` plus the measured fascicle length.

        Returns
        -------
        dict
            ``alpha_p0_deg`` (4 decimals), ``l0_m``, ``tt_m``, ``fascicle_length_measured_m``,
            ``fascicle_length_diff_m`` (7 decimals, None when not measured) and ``mm_per_px``.
        """
        return {
            "alpha_p0_deg": round(self.alpha_p0_deg, 4),
            "l0_m": round(self.l0_m, 7),
            "tt_m": round(self.tt_m, 7),
            "fascicle_length_measured_m": _round(self.fascicle_length_measured_m, 7),
            "fascicle_length_diff_m": _round(self.fascicle_length_diff_m, 7),
            "mm_per_px": self.mm_per_px,
        }


def _round(v: float | None, nd: int) -> float | None:
    return None if v is None else round(v, nd)


def resolve_scale(mm_per_px: float | None, found_mm_per_px: float | None = None, *,
                  why: str | None = None) -> float:
    """The scale to use: the given one, else the one the file carries, else an error.

    Parameters
    ----------
    mm_per_px : float or None
        The scale the user gave; wins.
    found_mm_per_px : float or None
        The scale the file (or its ruler) carries.
    why : str, optional
        Why none was found (for example the reason the screenshot's ruler could not be
        read), for the error's message.

    Returns
    -------
    float
        mm per pixel.

    Raises
    ------
    ScaleRequiredError
        When neither is known, saying how to give one.
    ArgumentError
        When the given scale is not a positive finite number.
    """
    scale = mm_per_px if mm_per_px is not None else found_mm_per_px
    if scale is None:
        raise ScaleRequiredError(
            "a model needs lengths in metres but the image has no scale"
            + (f" ({why})" if why else "") + ": " + SCALE_HINT
        )
    return check_mm_per_px(scale)


def initial_conditions_from_values(
    *,
    pennation_rad: float,
    thickness_m: float,
    fascicle_length_m: float | None = None,
    mm_per_px: float = float("nan"),
) -> InitialConditions:
    """The mapping itself, from values already in SI units (see module docstring).

    Parameters
    ----------
    pennation_rad : float
        Measured pennation angle, in (0, pi/2).
    thickness_m : float
        Measured thickness, positive.
    fascicle_length_m : float, optional
        Measured fascicle length, kept beside the derived ``l0``.
    mm_per_px : float
        The scale the values were measured with, recorded only.

    Returns
    -------
    InitialConditions

    Raises
    ------
    MeasurementError
        When the pennation lies outside (0, 90) degrees or the thickness is not positive.

    Examples
    --------
    >>> ic = initial_conditions_from_values(pennation_rad=math.radians(30.0), thickness_m=0.02)
    >>> round(ic.l0_m, 6), ic.fascicle_length_diff_m
    (0.04, None)
    """
    if pennation_rad is None or not (math.isfinite(pennation_rad) and 0.0 < pennation_rad < math.pi / 2):
        shown = None if pennation_rad is None else round(math.degrees(pennation_rad), 3)
        raise MeasurementError(
            f"the measured pennation ({shown} deg) must lie in (0, 90) degrees to start a "
            "pennate model; check the region (`roi`) or the frame"
        )
    if thickness_m is None or not (math.isfinite(thickness_m) and thickness_m > 0):
        raise MeasurementError(f"the measured thickness ({thickness_m} m) must be positive to start a model")
    l0 = thickness_m / math.sin(pennation_rad)
    diff = None if fascicle_length_m is None else fascicle_length_m - l0
    return InitialConditions(float(pennation_rad), float(thickness_m), float(l0),
                             None if fascicle_length_m is None else float(fascicle_length_m),
                             diff, float(mm_per_px))


def initial_conditions(measurement: Measurement, *, mm_per_px: float | None = None) -> InitialConditions:
    """Model initial conditions from one image measurement.

    Parameters
    ----------
    measurement : :class:`~pennaview.measurement.result.Measurement`
        Needs a pennation angle and a thickness.
    mm_per_px : float, optional
        Pixel size; defaults to ``measurement.mm_per_px``. One of them is required.

    Returns
    -------
    InitialConditions

    Raises
    ------
    ScaleRequiredError
        Without a scale (the message says how to give one).
    MeasurementError
        When the pennation or thickness could not be measured (the measurement's warnings are
        quoted) or lie outside the model's range.

    Examples
    --------
    >>> import math
    >>> from pennaview.measurement import measure
    >>> from pennaview.phantom import make_phantom
    >>> ic = initial_conditions(measure(make_phantom(thickness_px=200.0, seed=1).pixels), mm_per_px=0.1)
    >>> round(ic.tt_m, 3), math.isclose(ic.l0_m, ic.tt_m / math.sin(ic.alpha_p0_rad))
    (0.02, True)
    """
    scale = resolve_scale(mm_per_px, measurement.mm_per_px)
    alpha = measurement.pennation_angle_rad
    if alpha is None or measurement.thickness_px is None:
        missing = "pennation angle" if alpha is None else "thickness"
        why = "; ".join(measurement.warnings) or "no reason given"
        raise MeasurementError(f"cannot start a model: the {missing} could not be measured ({why})")
    tt_m = measurement.thickness_px * scale * 1e-3
    fl = measurement.fascicle_length_px
    fl_m = None if fl is None or not math.isfinite(fl) else fl * scale * 1e-3
    return initial_conditions_from_values(
        pennation_rad=alpha, thickness_m=tt_m, fascicle_length_m=fl_m, mm_per_px=scale
    )
