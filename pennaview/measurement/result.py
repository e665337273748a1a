"""The result of measuring one image: frozen dataclasses, radians inside, degrees at ``to_dict``.

Angles follow ``DESIGN.md``: measured in the *analysis frame* (the screen frame, mirrored
left-right when fascicles rise to the left), counter-clockwise positive, against the image
horizontal unless the name says otherwise.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from pennaview.types import Roi

__all__ = ["Rise", "LineFit", "Measurement", "CONTRACT_KEYS"]

# The `pennaview angle --json` keys, in order (DESIGN.md).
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
    """Which way the fascicles rise on screen: ``right`` (lower-left to upper-right) or ``left``."""

    RIGHT = "right"
    LEFT = "left"


@dataclass(frozen=True)
class LineFit:
    """An aponeurosis in image (screen) coordinates, pixels.

    ``y = y_centre_px + slope * (x - x_centre_px)`` is the straight line; ``curve`` holds
    polynomial coefficients (highest power first, in ``x - x_centre_px``) of the fitted curve
    kept for drawing. ``angle_rad`` is the line's angle in the analysis frame against the image
    horizontal, counter-clockwise positive.
    """

    x_centre_px: float
    y_centre_px: float
    slope: float
    angle_rad: float
    curve: tuple[float, ...] = ()
    score: float = 0.0

    def y_at(self, x: np.ndarray | float) -> np.ndarray | float:
        """Screen ``y`` of the straight line at screen ``x``."""
        return self.y_centre_px + self.slope * (np.asarray(x, dtype=float) - self.x_centre_px)


def _deg(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else round(math.degrees(v), 4)


def _num(v: float | None, nd: int = 3) -> float | None:
    return None if v is None or not math.isfinite(v) else round(float(v), nd)


@dataclass(frozen=True)
class Measurement:
    """Muscle architecture measured in one image.

    Values that could not be measured are ``None`` and ``warnings`` says why. ``rise_source``
    says whether the direction was ``"given"`` (``rise=``, or a previous frame that was given
    it) or ``"detected"``. ``quality_features`` are the evidence features ``quality`` was computed
    from (``measurement.stages.confidence``; diagnostics, not part of the JSON).
    ``segments_px`` (shape ``(n, 4)``, ``x1, y1, x2, y2`` in screen pixels) are the detected
    fascicle segments and ``fascicle_line_px`` the representative fascicle's end points, both
    kept for overlays. ``scale_source`` says where ``mm_per_px`` came from: ``"given"``,
    ``"dicom"``, ``"file"`` (an ImageJ TIFF's or NIfTI header's), ``"ruler"`` (read off the
    screenshot) or None without a scale.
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
    scale_source: str | None = None

    @property
    def superficial_angle_rad(self) -> float | None:
        return None if self.superficial is None else self.superficial.angle_rad

    @property
    def deep_angle_rad(self) -> float | None:
        return None if self.deep is None else self.deep.angle_rad

    @property
    def pennation_angle_rad(self) -> float | None:
        """Fascicle angle against the deep aponeurosis."""
        if self.fascicle_angle_rad is None or self.deep is None:
            return None
        return self.fascicle_angle_rad - self.deep.angle_rad

    @property
    def thickness_mm(self) -> float | None:
        if self.thickness_px is None or self.mm_per_px is None:
            return None
        return self.thickness_px * self.mm_per_px

    @property
    def fascicle_length_mm(self) -> float | None:
        if self.fascicle_length_px is None or self.mm_per_px is None:
            return None
        return self.fascicle_length_px * self.mm_per_px

    def to_dict(self) -> dict:
        """The ``pennaview angle --json`` object (``DESIGN.md``), degrees and plain types."""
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
