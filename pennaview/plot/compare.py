"""The ``compare --plot`` figure: measured against predicted pennation, fascicle length and
thickness over time (and the estimated internal force when there is one).

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> from pennaview.coupling import MeasuredSeries, compare
>>> t = np.arange(11) / 10.0
>>> c = compare(MeasuredSeries.from_arrays(time_s=t, pennation_deg=15 + 5 * t, thickness_mm=20 + 0 * t))
>>> p = pathlib.Path(tempfile.mkdtemp()) / "cmp.png"
>>> write_compare_plot(p, c)
>>> p.stat().st_size > 0
True
"""

from __future__ import annotations

import os

import numpy as np

from pennaview.plot._save import save_figure

__all__ = ["render_compare_figure", "write_compare_plot"]

_MEASURED = "#1f77b4"
_PREDICTED = "#d62728"


def render_compare_figure(comparison, *, force=None, title: str | None = None):
    """A matplotlib ``Figure`` with one panel per quantity (3, or 4 with ``force``).

    Pennation, fascicle length and thickness, measured (dots) against predicted (lines, the
    dense model curve when the comparison has one); a bipennate model's parts are drawn
    solid (left) and dashed (right). A grey line marks the start frame.

    Parameters
    ----------
    comparison : Comparison
        From :func:`pennaview.coupling.compare`.
    force : ForceEstimate, optional
        Adds the panel of ``P(t)`` and its step estimate.
    title : str, optional
        Default: the model, start frame and loads; the pennation MAE is appended either way.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    c = comparison
    n_rows = 3 + (force is not None)
    fig = Figure(figsize=(7.5, 2.3 * n_rows + 0.6), layout="constrained")
    axes = fig.subplots(n_rows, 1, sharex=True)
    t = c.time_s
    two = len(c.parts) == 2
    for i, p in enumerate(c.parts):
        tag = ("left " if i == 0 else "right ") if two else ""
        ls = "-" if i == 0 else "--"
        axes[0].plot(t, np.degrees(p.pennation_measured_rad), "o", ls=ls, ms=3.5, color=_MEASURED,
                     label=f"{tag}measured")
        td, ad, ld = _model_curve(c, i)
        axes[0].plot(td, np.degrees(ad), ls=ls, color=_PREDICTED, label=f"{tag}predicted ({c.model.value})")
        axes[1].plot(t, 1e3 * p.fascicle_length_measured_m, "o", ls=ls, ms=3.5, color=_MEASURED,
                     label=f"{tag}measured")
        axes[1].plot(td, 1e3 * ld, ls=ls, color=_PREDICTED, label=f"{tag}model l0 - x0")
        axes[2].plot(t, 1e3 * p.thickness_measured_m, "o", ls=ls, ms=3.5, color=_MEASURED,
                     label=f"{tag}measured")
        model_t = np.where(np.isfinite(c.model_time_s), 1e3 * p.thickness_model_m, np.nan)
        axes[2].plot(t, model_t, ls=ls, color=_PREDICTED, label=f"{tag}model tt (constant)")
    axes[0].set_ylabel("pennation (deg)")
    axes[1].set_ylabel("fascicle length (mm)")
    axes[2].set_ylabel("thickness (mm)")
    if force is not None:
        axes[3].plot(t, force.p_n, "o-", ms=3.5, color="#2ca02c", label="P(t), problem 1")
        if np.isfinite(force.step_force_n):
            axes[3].axhline(force.step_force_n, color="k", lw=0.8, ls=":",
                            label=f"step estimate {force.step_force_n:.1f} N")
        axes[3].set_ylabel("internal force (N)")
    t0 = t[c.from_frame]
    for ax in axes:
        ax.axvline(t0, color="0.6", lw=0.8)
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", useOffset=False)  # an offset made a 1 um wobble look like a change
        ax.legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("time (s)")
    head = title or f"{c.model.value}: start frame {int(c.frame[c.from_frame])}, P = {c.p_n:.2f} N, F_ext = {c.f_ext_n:.2f} N"
    mae = c.pennation_mae_deg
    fig.suptitle(head + (f"; pennation MAE {mae:.2f} deg" if np.isfinite(mae) else ""), fontsize=9)
    return fig


def _model_curve(c, i: int):
    """The model between the frames when the comparison carries it, else at the frames."""
    if c.dense is not None:
        t, a, length = c.dense
        return t, a[i], length[i]
    p = c.parts[i]
    return c.time_s, p.pennation_predicted_rad, p.fascicle_length_predicted_m


def write_compare_plot(path: str | os.PathLike, comparison, *, force=None, title: str | None = None) -> None:
    """Write :func:`render_compare_figure` to ``path`` atomically, in the format of its suffix.

    Parameters
    ----------
    path : path-like
        ``.png`` (also no suffix), ``.pdf``, ``.svg``, ``.jpg`` or ``.jpeg``
        (:func:`~pennaview.plot.save_figure`).
    comparison : Comparison
    force : ForceEstimate, optional
    title : str, optional
        As for :func:`render_compare_figure`.

    Raises
    ------
    ValueError
        An unsupported suffix (no file is written).
    """
    save_figure(render_compare_figure(comparison, force=force, title=title), path, dpi=110)
