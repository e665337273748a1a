"""Figure of a model simulation: the quantities of the paper's Figs. 7-14 against time."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pennaview.plot._save import save_figure

__all__ = ["plot_simulation"]


def plot_simulation(res, path: str | Path, *, dpi: int = 110) -> Path:
    """Write a figure of a simulation: displacements, stiffness, pennation (and Fig. 8's panels).

    For the Hill-Zajac model ``F_m``, ``F_CE`` and ``Act`` are drawn too (Fig. 8).

    Parameters
    ----------
    res : SimulationResult
        From :func:`pennaview.models.simulate`.
    path : path-like
        Written atomically in the format of its suffix: ``.png`` (also no suffix), ``.pdf``,
        ``.svg``, ``.jpg`` or ``.jpeg`` (:func:`~pennaview.plot.save_figure`).
    dpi : int
        Resolution of raster formats, dots per inch.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        An unsupported suffix (no file is written).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from pennaview.models import Problem, build_model, simulate
    >>> res = simulate(build_model("ww-uni"), problem=Problem(3), t_end_s=1.0, n_samples=11)
    >>> plot_simulation(res, pathlib.Path(tempfile.mkdtemp()) / "sim.svg").read_bytes()[:5]
    b'<?xml'
    """
    # A bare Figure renders with Agg and never touches pyplot's global state or a display.
    from matplotlib.figure import Figure

    t = res.t_s
    n = res.n_parts
    names = ["left", "right"] if n == 2 else [""]
    panels = ["disp", "stiff", "alpha"]
    hz = "Act" in res.extra
    if hz:
        panels += ["F_m_n", "F_CE_n", "Act"]
    cols = 3
    rows = math.ceil(len(panels) / cols)
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    axes = axes.ravel()
    ax = axes[0]
    ax.plot(t, res.x_m * 1e3, label="x")
    for i in range(n):
        ax.plot(t, res.x0_m[i] * 1e3, "--", label=f"x0 {names[i]}".strip())
    for k, v in res.extra.items():
        if k.startswith("x") and k.endswith("_m") and np.ndim(v) == 1:
            ax.plot(t, np.asarray(v) * 1e3, lw=0.8, alpha=0.7, label=k[:-2])
    ax.set(title="displacements", xlabel="t [s]", ylabel="[mm]")
    ax.legend(fontsize=7)
    ax = axes[1]
    for i in range(n):
        ax.plot(t, res.stiffness_n_per_m[i], label=names[i] or None)
    ax.set(title="muscle stiffness F_ext/(x0 cos a)", xlabel="t [s]", ylabel="[N/m]")
    finite = res.stiffness_n_per_m[np.isfinite(res.stiffness_n_per_m)]
    if finite.size:
        hi = np.percentile(np.abs(finite), 95) * 2
        ax.set_ylim(-0.05 * hi, hi)
    ax = axes[2]
    for i in range(n):
        ax.plot(t, np.degrees(res.alpha_rad[i]), label=names[i] or None)
    ax.set(title="pennation angle", xlabel="t [s]", ylabel="[deg]")
    if n == 2:
        axes[1].legend(fontsize=7)
        ax.legend(fontsize=7)
    if hz:
        for ax, key, title in zip(axes[3:6], ("F_m_n", "F_CE_n", "Act"),
                                  ("contractile muscle force F_m [N]", "F_CE [N]", "activation Act")):
            ax.plot(t, res.extra[key])
            ax.set(title=title, xlabel="t [s]")
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    fig.suptitle(f"{res.model.value}, problem {int(res.problem)}"
                 + (f" ({res.message})" if res.message else ""), fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path, dpi=dpi)
