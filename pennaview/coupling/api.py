"""Notebook entry points: a model run or a comparison in one call, from whatever is at hand.

``pennaview.simulate`` and ``pennaview.compare`` are these two functions. They take the
inputs a notebook has, a file, an :class:`~pennaview.types.Image`, a NumPy array (a still or a
``(frames, rows, cols)`` stack), a region as a :class:`~pennaview.types.Roi` or ``"x,y,w,h"``,
and call the library's own functions (:func:`pennaview.models.simulate`,
:func:`pennaview.coupling.from_image`, :func:`pennaview.coupling.measure_series`,
:func:`pennaview.coupling.compare`), which remain available for finer control.

Examples
--------
>>> from pennaview.phantom import make_phantom
>>> round(simulate("ww-uni").final["alpha_deg"], 2)                         # Table 1, 1 s
16.92
>>> ph = make_phantom(fascicle_angle_deg=18.0, thickness_px=200.0, seed=3)
>>> r = simulate("ww-uni", image=ph.pixels, roi="0,0,560,480", mm_per_px=0.1)
>>> r.status.value, r.final["alpha_deg"] > 18      # a 20 mm thick muscle pennates more than Table 1's
('ok', True)
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from pennaview.arguments import as_regions, check_stack
from pennaview.coupling.comparison import Comparison
from pennaview.coupling.comparison import compare as _compare
from pennaview.coupling.series import MeasuredSeries, measure_series
from pennaview.coupling.start import from_image
from pennaview.models import SimulationResult, build_model
from pennaview.models import simulate as _simulate
from pennaview.types import Image, Roi

__all__ = ["simulate", "compare"]


def simulate(
    model="ww-uni",
    *,
    image: str | os.PathLike | Image | np.ndarray | None = None,
    roi: Roi | str | Sequence[Roi | str] | None = None,
    mm_per_px: float | None = None,
    frame: int | None = None,
    problem: int = 3,
    t_end_s: float = 1.0,
    p_n=50.0,
    f_ext_n=10.0,
    x_m=None,
    n_samples: int = 201,
    **model_options,
) -> SimulationResult:
    """Run one of the paper's models, from Table 1 or started from an image.

    Parameters
    ----------
    model : str or model
        A kind (``"ww-uni"``, ``"bz-uni"``, ``"hill-zajac"``, ``"ww-bi"``, ``"bz-bi"``,
        ``"fusiform"``) or a model object (``pennaview.UnipennateWW.table1()``, ...).
    image : path, Image or ndarray, optional
        Start the model from this image's measurement (pennation, thickness; see
        :func:`pennaview.coupling.from_image`); needs a kind as ``model``.
    roi : Roi or "x,y,w,h", optional
        The region measured (two for a bipennate model: left part, right part); default: the
        ultrasound field found automatically.
    mm_per_px : float, optional
        Pixel size; required with ``image`` unless the image carries it.
    frame : int, optional
        Frame of a multi-frame file.
    problem, t_end_s, p_n, f_ext_n, x_m, n_samples
        As for :func:`pennaview.models.simulate` (problem 3 and step loads of 50 N and 10 N
        over 1 s by default: the paper's case).
    **model_options
        Without ``image``, passed to :func:`pennaview.models.build_model` (``alpha0_deg``,
        ``l0_m``, ``tt_m``, ...); with it, Table 1 overrides (``model_params``), not the
        geometry the image sets (``alpha0_deg``, ``tt_m``, ``l0_m`` are refused).

    Returns
    -------
    SimulationResult

    Raises
    ------
    ScaleRequiredError
        ``image`` without a scale.
    ArgumentError
        ``mm_per_px`` is not a positive number.
    ModelParameterError
        An unknown kind, a parameter out of range, or with ``image`` one the image sets.

    Examples
    --------
    >>> r = simulate("fusiform")                      # no pennation: Table 1's length
    >>> r.status.value
    'ok'
    >>> r = simulate("ww-bi", alpha0_deg="15,20")
    >>> [round(a, 2) for a in r.final["alpha_deg"]]
    [17.41, 23.16]
    """
    if image is not None:
        if not isinstance(model, str):
            raise TypeError("`model` must be a kind such as 'ww-uni' when `image` is given")
        mdl = from_image(image, roi=roi, frame=frame, mm_per_px=mm_per_px, model=model,
                         model_params=model_options or None).model
    elif isinstance(model, str):
        mdl = build_model(model, **model_options)
    else:
        mdl = model
    return _simulate(mdl, problem=problem, t_end_s=t_end_s, p_n=p_n, f_ext_n=f_ext_n, x_m=x_m,
                     n_samples=n_samples)


def compare(
    source,
    *,
    model: str = "ww-uni",
    roi: Roi | str | Sequence[Roi | str] | None = None,
    fps_hz: float | None = None,
    mm_per_px: float | None = None,
    p_n: float = 50.0,
    f_ext_n: float = 10.0,
    from_frame: int = 0,
    initial_frames: int = 1,
    tracked: bool = True,
) -> Comparison:
    """Measure a loop, start ``model`` from one frame and predict the others.

    Parameters
    ----------
    source : path, ndarray or MeasuredSeries
        A cine input (video, multi-frame DICOM, TIFF stack, folder of frames), a stack
        ``(frames, rows, cols)`` (give ``fps_hz``), or series already measured
        (:func:`pennaview.coupling.measure_series`; two for a bipennate model).
    model : str
        ``"ww-uni"``, ``"ww-bi"``, ``"bz-uni"`` or ``"bz-bi"``.
    roi : Roi or "x,y,w,h", optional
        Region measured in every frame (two for a bipennate model).
    fps_hz, mm_per_px : float, optional
        Frame rate and scale when the source records none (a scale is required).
    p_n, f_ext_n : float
        Step loads switched on at the start frame, N.
    from_frame : int
        Position of the start frame (0-based).
    initial_frames : int
        Frames whose pennation sets the start angle (see :func:`pennaview.coupling.compare`).
    tracked : bool
        Use the tracked (smoothed) series; False: the single-frame values.

    Returns
    -------
    Comparison
        Measured against predicted per frame; ``.summary()`` gives the comparison's part of the
        ``compare --json`` object (the command adds the run's settings: scale, loads used, tracking).

    Examples
    --------
    >>> from pennaview.phantom import phantom_frames
    >>> stack = np.stack([p.pixels for p in phantom_frames(np.linspace(16, 20, 6), thickness_px=200.0, seed=2)])
    >>> c = compare(stack, roi="0,0,560,480", fps_hz=10, mm_per_px=0.1)
    >>> c.summary()["frames"], round(c.summary()["initial"]["tt_m"], 3)   # 200 px at 0.1 mm/px
    (6, 0.02)
    """
    if isinstance(source, MeasuredSeries) or (
            isinstance(source, (list, tuple)) and source and isinstance(source[0], MeasuredSeries)):
        series = source
    else:
        check_stack(source, "source")
        rois = as_regions(roi)
        measured = [measure_series(source, roi=r, fps_hz=fps_hz, mm_per_px=mm_per_px, tracked=tracked)
                    for r in rois]
        series = measured[0] if len(measured) == 1 else tuple(measured)
    return _compare(series, model=model, p_n=p_n, f_ext_n=f_ext_n, from_frame=from_frame,
                    initial_frames=initial_frames)
