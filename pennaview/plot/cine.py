"""Time-series figure of a cine run: fascicle angle, pennation, thickness, fascicle length.

Raw (single-frame) values are drawn as dots, tracked values as a line, against time; frames
whose single-frame value the tracking refused as a jump are crosses.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from pennaview.cine.series import CineSeries, TrackedSeries
# figure_format is re-exported: the cine CLI checks its --plot name here before the run starts.
from pennaview.plot._save import encode_figure, figure_format, save_figure

__all__ = ["plot_cine", "render_cine", "figure_format"]


def render_cine(series: CineSeries, tracked: TrackedSeries | None, *, title: str = "", fmt: str = "png",
                dpi: int = 110) -> bytes:
    """Draw the run; return the encoded figure.

    Parameters
    ----------
    series : CineSeries
        Raw per-frame values and times.
    tracked : TrackedSeries or None
        Tracked values (``None``: raw only).
    title : str
    fmt : str
        Matplotlib format name (``png``, ``pdf``, ``svg``).
    dpi : int
        Resolution of raster formats, dots per inch.

    Returns
    -------
    bytes

    Examples
    --------
    >>> from pennaview.cine.stream import FrameResult
    >>> s = CineSeries(); s.append(FrameResult(0, 0.0, None))
    >>> render_cine(s, None)[:4]
    b'\\x89PNG'
    """
    return encode_figure(_cine_figure(series, tracked, title=title), fmt, dpi=dpi)


def _cine_figure(series: CineSeries, tracked: TrackedSeries | None, *, title: str):
    # A bare Figure renders with Agg and never touches pyplot's global state or a display.
    from matplotlib.figure import Figure

    t = series.times_s
    if not np.all(np.isfinite(t)):
        t = np.arange(len(t), dtype=float)
    v = series.values
    mm = series.mm_per_px
    use_mm = bool(np.any(np.isfinite(mm)))
    raw = {
        "fascicle": np.degrees(v["fascicle_angle_rad"]),
        "pennation": np.degrees(v["fascicle_angle_rad"] - v["deep_angle_rad"]),
        "thickness": v["thickness_px"] * mm if use_mm else v["thickness_px"],
        "length": v["fascicle_length_px"] * mm if use_mm else v["fascicle_length_px"],
    }
    trk = None
    if tracked is not None:
        trk = {
            "fascicle": tracked.fascicle_angle_deg,
            "pennation": tracked.pennation_angle_deg,
            "thickness": tracked.thickness_mm if use_mm else tracked.thickness_px,
            "length": tracked.fascicle_length_mm if use_mm else tracked.fascicle_length_px,
        }
    unit = "mm" if use_mm else "px"
    panels = (
        ("fascicle", "fascicle angle (deg)"),
        ("pennation", "pennation angle (deg)"),
        ("thickness", f"thickness ({unit})"),
        ("length", f"fascicle length ({unit})"),
    )
    fig = Figure(figsize=(8.0, 8.5))
    axes = fig.subplots(len(panels), 1, sharex=True)
    # the refused single-frame values behind each panel's quantity
    behind = {"fascicle": ("fascicle_angle_rad",), "pennation": ("fascicle_angle_rad", "deep_angle_rad"),
              "thickness": ("thickness_px",), "length": ("fascicle_length_px",)}
    for ax, (key, label) in zip(axes, panels):
        ax.plot(t, raw[key], ".", ms=3, color="0.55", label="raw (single frame)")
        masks = [tracked.refused[q] for q in behind[key] if tracked is not None and q in tracked.refused]
        refused = np.logical_or.reduce(masks) if masks else np.zeros(t.shape, dtype=bool)
        if refused.shape == t.shape and refused.any():
            ax.plot(t[refused], raw[key][refused], "x", ms=5, color="tab:orange", label="refused (a jump)")
        if trk is not None:
            ax.plot(t, trk[key], "-", lw=1.6, color="tab:red", label="tracked")
        ax.set_ylabel(label)
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.grid(True, alpha=0.3)
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize="small")
            break
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title, fontsize="medium")
    fig.tight_layout()
    return fig


def plot_cine(series: CineSeries, tracked: TrackedSeries | None, path: str | os.PathLike, *,
              title: str = "") -> Path:
    """Write the figure of :func:`render_cine` to ``path`` atomically, in the format of its suffix.

    Parameters
    ----------
    series : CineSeries
        Raw per-frame values and times.
    tracked : TrackedSeries or None
        Tracked values (``None``: raw only).
    path : path-like
        ``.png`` (also no suffix), ``.pdf``, ``.svg``, ``.jpg`` or ``.jpeg``
        (:func:`~pennaview.plot.save_figure`).
    title : str

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        An unsupported suffix (no file is written).
    """
    return save_figure(_cine_figure(series, tracked, title=title), path, dpi=110)
