"""Types shared by every layer: the region of interest and a loaded image.

Coordinates (see ``docs/design.md``): x to the right, y down, origin at the top-left pixel.
Arrays are indexed ``(row, col)`` = ``(y, x)``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from pennaview.errors import ArgumentError, RoiError

__all__ = ["Roi", "Image", "positive_number", "check_mm_per_px", "read_only"]


def positive_number(value, name: str, unit: str) -> float | None:
    """A number argument as given, checked: None, or a positive finite real (not a bool).

    Parameters
    ----------
    value : float or None
    name : str
        The argument's name in messages.
    unit : str
        What it counts, for the message (``"mm per pixel"``, ``"frames per second"``).

    Returns
    -------
    float or None

    Raises
    ------
    ArgumentError
        Not a real number (a string, a list, a bool), or not positive and finite.

    Examples
    --------
    >>> positive_number(np.float64(0.1), "mm_per_px", "mm per pixel"), positive_number(None, "fps_hz", "Hz")
    (0.1, None)
    >>> positive_number("0.1", "mm_per_px", "mm per pixel")
    Traceback (most recent call last):
    ...
    pennaview.errors.ArgumentError: `mm_per_px` must be a positive number (mm per pixel), got '0.1' (str)
    """
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ArgumentError(f"`{name}` must be a positive number ({unit}), got {value!r} ({type(value).__name__})")
    if not (math.isfinite(value) and value > 0):
        raise ArgumentError(f"`{name}` must be a positive number ({unit}), got {value!r}")
    return float(value)


def check_mm_per_px(value, name: str = "mm_per_px") -> float | None:
    """A pixel size, checked: :func:`positive_number` in mm per pixel.

    Parameters
    ----------
    value : float or None
        Millimetres per pixel, as given.
    name : str
        How messages name it.

    Returns
    -------
    float or None
        The size as a float; None stays None.
    """
    return positive_number(value, name, "mm per pixel")


def read_only(a):
    """A read-only view of array ``a`` (``a`` itself stays writeable); anything else unchanged.

    A frozen result holds its arrays this way, so that its values cannot be changed in place.

    Parameters
    ----------
    a : ndarray or anything

    Returns
    -------
    ndarray or ``a``

    Examples
    --------
    >>> a = np.zeros(3)
    >>> read_only(a).flags.writeable, a.flags.writeable
    (False, True)
    """
    if not isinstance(a, np.ndarray):
        return a
    v = a.view()
    v.flags.writeable = False
    return v


@dataclass(frozen=True)
class Roi:
    """A rectangular region of interest in pixels, ``x, y, w, h``.

    Attributes
    ----------
    x, y : int
        The top-left pixel (x to the right, y down).
    w, h : int
        Width and height in pixels.

    Raises
    ------
    RoiError
        A value that is not an integer (numpy integers are stored as ``int``).

    Examples
    --------
    >>> Roi.parse("10,20,300,200")
    Roi(x=10, y=20, w=300, h=200)
    >>> Roi(0, 0, 50, 40).slices
    (slice(0, 40, None), slice(0, 50, None))
    >>> Roi(np.int64(5), 0, 10, 10).as_list()
    [5, 0, 10, 10]
    """

    x: int
    y: int
    w: int
    h: int

    def __post_init__(self) -> None:
        for name in ("x", "y", "w", "h"):
            v = getattr(self, name)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral):
                raise RoiError(f"`roi` {name} must be an integer number of pixels, got {v!r} ({type(v).__name__})")
            object.__setattr__(self, name, int(v))

    @classmethod
    def parse(cls, text: str) -> "Roi":
        """Parse ``"X,Y,W,H"`` (integers, pixels).

        Parameters
        ----------
        text : str
            Four comma-separated integers; spaces around them are allowed.

        Returns
        -------
        Roi
            Not yet checked against an image (see :meth:`validate`).

        Raises
        ------
        RoiError
            Not four integers.

        Examples
        --------
        >>> Roi.parse(" 1, 2, 30, 40")
        Roi(x=1, y=2, w=30, h=40)
        """
        parts = [p.strip() for p in str(text).split(",")]
        if len(parts) != 4:
            raise RoiError(f"`roi` must be X,Y,W,H (four integers), got {text!r}")
        try:
            x, y, w, h = (int(p) for p in parts)
        except ValueError:
            raise RoiError(f"`roi` must be X,Y,W,H (four integers), got {text!r}") from None
        return cls(x, y, w, h)

    @classmethod
    def full(cls, shape: tuple[int, ...]) -> "Roi":
        """The whole image of array shape ``(rows, cols)``.

        Parameters
        ----------
        shape : tuple of int
            Array shape ``(rows, cols, ...)``; further axes are ignored.

        Returns
        -------
        Roi

        Examples
        --------
        >>> Roi.full((48, 64))
        Roi(x=0, y=0, w=64, h=48)
        """
        return cls(0, 0, int(shape[1]), int(shape[0]))

    def validate(self, shape: tuple[int, ...], *, min_size_px: int = 8, automatic: bool = False) -> "Roi":
        """Check the region against an image of array shape ``(rows, cols)``; return it.

        Parameters
        ----------
        shape : tuple of int
            Array shape ``(rows, cols, ...)`` of the image.
        min_size_px : int
            Smallest width and height accepted, pixels.
        automatic : bool
            The region was found automatically, not given: a message names the image (or the
            field found in it), not ``roi``.

        Returns
        -------
        Roi
            ``self``, unchanged.

        Raises
        ------
        RoiError
            Empty, partly outside the image or smaller than ``min_size_px``.

        Examples
        --------
        >>> Roi(0, 0, 50, 40).validate((40, 50))
        Roi(x=0, y=0, w=50, h=40)
        >>> Roi(10, 0, 50, 40).validate((40, 50))  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        pennaview.errors.RoiError: `roi` 10,0,50,40 lies outside the 50x40 image; keep ...
        >>> Roi(0, 0, 5, 5).validate((5, 5), automatic=True)
        Traceback (most recent call last):
        ...
        pennaview.errors.RoiError: the image is 5x5 px, too small to measure (at least 8x8 px)
        """
        rows, cols = int(shape[0]), int(shape[1])
        name = f"`roi` {self.as_text()}"
        if automatic:
            name = ("the image" if self == Roi.full(shape) else
                    f"the ultrasound field found automatically ({self.as_text()})")
        if self.w <= 0 or self.h <= 0:
            raise RoiError(f"{name} is empty: width and height must be positive")
        if self.x < 0 or self.y < 0 or self.x + self.w > cols or self.y + self.h > rows:
            raise RoiError(
                f"{name} lies outside the {cols}x{rows} image; "
                f"keep x, y >= 0, x+w <= {cols} and y+h <= {rows}"
            )
        if self.w < min_size_px or self.h < min_size_px:
            if automatic:
                raise RoiError(f"{name} is {self.w}x{self.h} px, too small to measure "
                               f"(at least {min_size_px}x{min_size_px} px)")
            raise RoiError(f"{name} is too small to measure; use at least {min_size_px}x{min_size_px} px")
        return self

    @property
    def slices(self) -> tuple[slice, slice]:
        """``(rows, cols)`` slices selecting the region from an array."""
        return slice(self.y, self.y + self.h), slice(self.x, self.x + self.w)

    def as_list(self) -> list[int]:
        """The region as ``[x, y, w, h]`` (the JSON ``roi`` field).

        Returns
        -------
        list of int
        """
        return [self.x, self.y, self.w, self.h]

    def as_text(self) -> str:
        """The region as ``"X,Y,W,H"``, the form :meth:`parse` and ``--roi`` take.

        Returns
        -------
        str
        """
        return ",".join(str(v) for v in self.as_list())

    def iou(self, other: "Roi") -> float:
        """Intersection over union with another region.

        Parameters
        ----------
        other : Roi

        Returns
        -------
        float
            Overlap area over the union's area, 0..1 (0 when both are empty).

        Examples
        --------
        >>> Roi(0, 0, 10, 10).iou(Roi(5, 0, 10, 10))
        0.3333333333333333
        """
        inter = self.overlap_px(other)
        union = self.w * self.h + other.w * other.h - inter
        return inter / union if union else 0.0

    def overlap_px(self, other: "Roi") -> int:
        """The area, in pixels, that this region shares with another.

        Parameters
        ----------
        other : Roi

        Returns
        -------
        int

        Examples
        --------
        >>> Roi(0, 0, 10, 10).overlap_px(Roi(5, 0, 10, 10))
        50
        """
        ix = max(0, min(self.x + self.w, other.x + other.w) - max(self.x, other.x))
        iy = max(0, min(self.y + self.h, other.y + other.h) - max(self.y, other.y))
        return ix * iy


@dataclass(frozen=True)
class Image:
    """A grey-level image ready for analysis.

    Built from any 2-D array of real numbers, which is converted by the readers' rule
    (:func:`pennaview.io.convert.grey_pixels`: integers by their range, floats above 1 by their
    maximum) and then read-only.

    Attributes
    ----------
    pixels : ndarray, shape (rows, cols), float32
        Intensities scaled to 0..1 (read-only).
    mm_per_px : float or None
        Physical pixel size (isotropic, or the mean of x and y) when the source knows it.
    mm_per_px_xy : tuple of float or None
        ``(x, y)`` pixel size when the source gives both.
    source : str
        Where the image came from (path, ``path[frame]``), for messages.
    meta : dict
        What the reader knows besides (``format``, ``n_frames``, ...).

    Raises
    ------
    ArgumentError
        ``pixels`` is not a 2-D array of finite real numbers, or a pixel size is not a positive
        number.

    Examples
    --------
    >>> img = Image(np.zeros((48, 64), np.float32), mm_per_px=0.1)
    >>> img.shape, img.mm_per_px, img.pixels.flags.writeable
    ((48, 64), 0.1, False)
    >>> Image(np.array([[0, 255]], np.uint8)).pixels.tolist()
    [[0.0, 1.0]]
    """

    pixels: np.ndarray
    mm_per_px: float | None = None
    mm_per_px_xy: tuple[float, float] | None = None
    source: str = ""
    meta: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        from pennaview.io.convert import grey_pixels  # OpenCV only once an image is made

        object.__setattr__(self, "pixels", read_only(grey_pixels(self.pixels)))
        object.__setattr__(self, "mm_per_px", check_mm_per_px(self.mm_per_px))
        if self.mm_per_px_xy is not None:
            xy = tuple(self.mm_per_px_xy) if np.ndim(self.mm_per_px_xy) == 1 else ()
            if len(xy) != 2:
                raise ArgumentError(f"`mm_per_px_xy` must be two pixel sizes (x, y), got {self.mm_per_px_xy!r}")
            object.__setattr__(self, "mm_per_px_xy", tuple(check_mm_per_px(v, "mm_per_px_xy") for v in xy))

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of :attr:`pixels`."""
        return self.pixels.shape  # type: ignore[return-value]
