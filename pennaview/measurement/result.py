"""The result of measuring one image: frozen dataclasses, radians inside, degrees at ``to_dict``.

Angles follow ``docs/design.md``: measured in the *analysis frame* (the screen frame, mirrored
left-right when fascicles rise to the left), counter-clockwise positive, against the image
horizontal unless the name says otherwise.
"""

from __future__ import annotations

import enum
import math
import types
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from pennaview.types import Roi, read_only

__all__ = ["Rise", "LineFit", "Measurement", "CONTRACT_KEYS"]

# The `pennaview angle --json` keys, in order (docs/design.md).
CONTRACT_KEYS = (
    "fascicle_angle_deg",
    "pennation_angle_deg",
    "superficial_aponeurosis_angle_deg",
    "deep_aponeurosis_angle_deg",
    "thickness_px",
    "fascicle_length_px",
    "thickness_mm",
    "fascicle_length_mm",
    "fascicles_rise",
    "roi",
    "rise_source",
    "scale_source",
    "quality",
    "warnings",
)


class Rise(str, enum.Enum):
    """Which way the fascicles rise on screen: ``right`` (lower-left to upper-right) or ``left``.

    A ``str`` enum: a member equals its value, as the JSON and CSV write it.

    Attributes
    ----------
    RIGHT
        ``"right"``: the analysis frame is the screen frame.
    LEFT
        ``"left"``: the analysis frame is the screen mirrored left-right.

    Examples
    --------
    >>> Rise("left") is Rise.LEFT, Rise.RIGHT == "right", Rise.RIGHT.value
    (True, True, 'right')
    """

    RIGHT = "right"
    LEFT = "left"


@dataclass(frozen=True)
class LineFit:
    """An aponeurosis in image (screen) coordinates, pixels.

    Attributes
    ----------
    x_centre_px, y_centre_px : float
        A point of the line (the region's horizontal centre).
    slope : float
        Screen slope: ``y = y_centre_px + slope * (x - x_centre_px)``.
    angle_rad : float
        The line's angle in the analysis frame against the image horizontal, counter-clockwise
        positive.
    curve : tuple of float
        Polynomial coefficients (highest power first, in ``x - x_centre_px``) of the fitted
        curve kept for drawing; empty when none.
    score : float
        The band's line score (how much it stands out).

    Examples
    --------
    >>> float(LineFit(100.0, 50.0, 0.1, -0.0997).y_at(110.0))
    51.0
    """

    x_centre_px: float
    y_centre_px: float
    slope: float
    angle_rad: float
    curve: tuple[float, ...] = ()
    score: float = 0.0

    def y_at(self, x: np.ndarray | float) -> np.ndarray | float:
        """Screen ``y`` of the straight line at screen ``x``.

        Parameters
        ----------
        x : float or ndarray
            Screen x, pixels.

        Returns
        -------
        float or ndarray
            Shaped like ``x``.
        """
        return self.y_centre_px + self.slope * (np.asarray(x, dtype=float) - self.x_centre_px)


def _deg(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else round(math.degrees(v), 4)


def _num(v: float | None, nd: int = 3) -> float | None:
    return None if v is None or not math.isfinite(v) else round(float(v), nd)


@dataclass(frozen=True)
class Measurement:
    """Muscle architecture measured in one image (radians inside; :meth:`to_dict` for degrees).

    Values that could not be measured are ``None`` and ``warnings`` says why.

    Attributes
    ----------
    roi : Roi
        The region analysed.
    fascicles_rise : Rise
        Which way the fascicles rise on screen.
    fascicle_angle_rad : float or None
        Fascicle against the image horizontal, analysis frame (always positive).
    superficial, deep : LineFit or None
        The aponeurosis lines (their muscle-side edges).
    thickness_px, fascicle_length_px : float or None
        As ``docs/design.md`` defines them, pixels.
    quality : float
        0..1, the estimated probability that the result is not a gross error.
    mm_per_px : float or None
        The scale the ``*_mm`` values use.
    warnings : tuple of str
    segments_px : ndarray, shape (n, 4)
        Detected fascicle segments ``x1, y1, x2, y2`` in screen pixels, for overlays (empty
        when measured with ``segments=False``); read-only.
    fascicle_line_px : tuple of 4 float or None
        The representative fascicle's end points, for overlays.
    rise_source : str
        ``"given"`` (``rise=``, or a previous frame that was given it), ``"detected"`` in this
        image, or decided once for a whole cine ``"loop"`` (:mod:`pennaview.cine.direction`).
    quality_features : mapping of str to float
        The evidence features ``quality`` was computed from (diagnostics, not in the JSON); a
        read-only mapping (``dict(m.quality_features)`` for a copy).
    direction_evidence : float
        How clearly the image's own texture leans the chosen way: ``log`` of the muscle band's
        one-sided spectral contrast in that direction over the contrast in the other, clipped to
        +-3 (negative: the image leans the other way; NaN: not measured).
    scale_source : str or None
        Where ``mm_per_px`` came from: ``"given"``, ``"dicom"``, ``"file"`` (an ImageJ TIFF's or
        NIfTI header's), ``"ruler"`` (read off the screenshot) or None without a scale.

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> from pennaview.measurement import measure
    >>> m = measure(make_phantom(fascicle_angle_deg=20.0, seed=1).pixels, mm_per_px=0.1)
    >>> d = m.to_dict()
    >>> round(d["fascicle_angle_deg"]), d["fascicles_rise"], round(d["thickness_mm"] / d["thickness_px"], 3)
    (20, 'right', 0.1)
    """

    roi: Roi
    fascicles_rise: Rise
    fascicle_angle_rad: float | None
    superficial: LineFit | None
    deep: LineFit | None
    thickness_px: float | None
    fascicle_length_px: float | None
    quality: float
    mm_per_px: float | None = None
    warnings: tuple[str, ...] = ()
    segments_px: np.ndarray = field(default_factory=lambda: np.empty((0, 4)), compare=False, repr=False)
    fascicle_line_px: tuple[float, float, float, float] | None = field(default=None, compare=False)
    rise_source: str = "detected"
    quality_features: dict = field(default_factory=dict, compare=False, repr=False)
    direction_evidence: float = field(default=math.nan, compare=False)
    scale_source: str | None = None

    def __post_init__(self) -> None:
        # frozen all the way down: read-only views, nothing copied
        object.__setattr__(self, "segments_px", read_only(np.asarray(self.segments_px)))
        object.__setattr__(self, "quality_features", types.MappingProxyType(dict(self.quality_features)))

    def __getstate__(self) -> dict:
        # a mapping proxy does not pickle (cine workers send results between processes)
        return {**self.__dict__, "quality_features": dict(self.quality_features)}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.__post_init__()

    @property
    def superficial_angle_rad(self) -> float | None:
        """The superficial aponeurosis' angle, analysis frame (None when not found)."""
        return None if self.superficial is None else self.superficial.angle_rad

    @property
    def deep_angle_rad(self) -> float | None:
        """The deep aponeurosis' angle, analysis frame (None when not found)."""
        return None if self.deep is None else self.deep.angle_rad

    @property
    def pennation_angle_rad(self) -> float | None:
        """Fascicle angle against the deep aponeurosis."""
        if self.fascicle_angle_rad is None or self.deep is None:
            return None
        return self.fascicle_angle_rad - self.deep.angle_rad

    @property
    def thickness_mm(self) -> float | None:
        """``thickness_px * mm_per_px``; None without either."""
        if self.thickness_px is None or self.mm_per_px is None:
            return None
        return self.thickness_px * self.mm_per_px

    @property
    def fascicle_length_mm(self) -> float | None:
        """``fascicle_length_px * mm_per_px``; None without either."""
        if self.fascicle_length_px is None or self.mm_per_px is None:
            return None
        return self.fascicle_length_px * self.mm_per_px

    def to_dict(self) -> dict:
        """The ``pennaview angle --json`` object (``docs/design.md``), degrees and plain types.

        Returns
        -------
        dict
            The keys of :data:`CONTRACT_KEYS`, in that order: angles in degrees (4 decimals),
            lengths in px (3 decimals) and mm (4), ``roi`` as ``[x, y, w, h]``, ``None`` for
            what was not measured (and ``scale_source`` None without a scale).
        """
        return {
            "fascicle_angle_deg": _deg(self.fascicle_angle_rad),
            "pennation_angle_deg": _deg(self.pennation_angle_rad),
            "superficial_aponeurosis_angle_deg": _deg(self.superficial_angle_rad),
            "deep_aponeurosis_angle_deg": _deg(self.deep_angle_rad),
            "thickness_px": _num(self.thickness_px),
            "fascicle_length_px": _num(self.fascicle_length_px),
            "thickness_mm": _num(self.thickness_mm, 4),
            "fascicle_length_mm": _num(self.fascicle_length_mm, 4),
            "fascicles_rise": self.fascicles_rise.value,
            "roi": self.roi.as_list(),
            "rise_source": self.rise_source,
            "scale_source": self.scale_source if self.mm_per_px is not None else None,
            "quality": _num(self.quality, 3),
            "warnings": list(self.warnings),
        }

    def worded(self, wording: Callable[[str], str] | None) -> "Measurement":
        """The measurement with each warning passed through ``wording``.

        Parameters
        ----------
        wording : callable or None
            ``wording(message)``, a message in other words (the command line's
            ``pennaview.cli.option_words`` names its options: `rise` -> `--rise`); None keeps
            the warnings as they are.

        Returns
        -------
        Measurement
            A copy; ``self`` when there is nothing to reword.

        Examples
        --------
        >>> m = Measurement(Roi(0, 0, 9, 9), Rise.LEFT, None, None, None, None, None, 0.0, warnings=("check `rise`",))
        >>> m.worded(lambda w: w.replace("`rise`", "`--rise`")).warnings
        ('check `--rise`',)
        """
        if wording is None or not self.warnings:
            return self
        return replace(self, warnings=tuple(wording(w) for w in self.warnings))
