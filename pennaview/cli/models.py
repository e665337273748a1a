"""``pennaview table2`` and ``pennaview simulate``: the paper's muscle models."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import typer

from pennaview.cli import app, option_words
from pennaview.cli._common import figure_name, scale_words, sig, table_name
from pennaview.errors import ModelParameterError

__all__ = ["table2", "simulate", "initial_from_image", "result_rows", "SERIES_COLUMNS"]

# `BZLaw.LINEAR_PLUS_CUBIC.value`, spelt out so that `pennaview --help` and the image commands
# do not import SciPy's integrators at start-up (tests/test_cli_models.py checks they agree).
_DEFAULT_BZ_LAW = "linear+cubic"


def initial_from_image(image: Path, *, roi, mm_per_px: float | None, frame: int | None = None,
                       model: str = "ww-uni") -> dict:
    """Hook for ``simulate --from-image``: the model's starting geometry measured in an image.

    Parameters
    ----------
    image : Path
    roi : str, list of str or None
        One ``X,Y,W,H`` (None: the ultrasound field), or a list of them (two for a bipennate
        model).
    mm_per_px : float or None
        ``--mm-per-px``; default the file's own scale or the depth ruler.
    frame : int, optional
        Frame of a multi-frame file.
    model : str
        The model's name (:func:`pennaview.coupling.from_image`).

    Returns
    -------
    dict
        ``alpha0_deg`` (degrees; two parts: comma-separated text), ``tt_m`` (m; two parts: a
        tuple) and ``from_image`` (:meth:`ImageStart.to_dict`).

    Raises
    ------
    ScaleRequiredError, MeasurementError, RoiError, ImageReadError, ModelParameterError
        As :func:`pennaview.coupling.from_image`.
    """
    # --- image coupling (pennaview.coupling, issue 6): begin ---------------------------------
    from pennaview.coupling import from_image as _from_image

    rois = [r for r in (roi if isinstance(roi, (list, tuple)) else [roi])]
    st = _from_image(image, roi=rois if len(rois) > 1 else rois[0], frame=frame,
                     mm_per_px=mm_per_px, model=model)
    ics = st.initial
    if len(ics) == 1:
        return {"alpha0_deg": ics[0].alpha_p0_deg, "tt_m": ics[0].tt_m, "from_image": st.to_dict()}
    return {"alpha0_deg": ",".join(repr(ic.alpha_p0_deg) for ic in ics),
            "tt_m": tuple(ic.tt_m for ic in ics), "from_image": st.to_dict()}
    # --- image coupling: end -------------------------------------------------------------------


def _num(v):
    if v is None:
        return None
    if isinstance(v, list):
        return [_num(u) for u in v]
    v = float(v)
    return v if math.isfinite(v) else None


def _bz_law(text: str):
    """``--bz-law`` text -> ``BZLaw``, or the one error line both commands give."""
    from pennaview.models import BZLaw

    try:
        return BZLaw(text)
    except ValueError:
        raise ModelParameterError(f"`--bz-law` must be linear+cubic, cubic or linear, got {text!r}") from None


@app.command()
def table2(
    json_out: bool = typer.Option(False, "--json", help="Print a JSON list."),
    bz_law: str = typer.Option(_DEFAULT_BZ_LAW, "--bz-law",
                               help="BZ nonlinearity reading: linear+cubic, cubic or linear."),
) -> None:
    """Recompute the paper's Table 2 (state at t = 1 s, P = 50 N, F_ext = 10 N steps).

    \f
    Each parameter is the argument or option beside it; its ``help=`` says what it does
    (``pennaview table2 -h``).

    Parameters
    ----------
    json_out, bz_law
        ``--json``, ``--bz-law``.
    """
    from pennaview.models import table2 as compute_table2

    rows = compute_table2(bz_law=_bz_law(bz_law))
    if json_out:
        out = []
        for r in rows:
            d = r.as_json()
            for k in ("alpha0_deg", "alpha_1s_deg", "stiffness_n_per_m", "x_1s_m", "x0_1s_m"):
                d[k] = _num(d[k])
            # the paper's printed values as numbers too ("[-]" in the paper: null)
            d["paper"] = {k: _num(v) for k, v in d["paper"].items()}
            out.append(d)
        typer.echo(json.dumps(out))
        return
    head = (f"{'model':<11}{'case':<7}{'part':<6}{'alpha0':>8}{'alpha(1s)':>18}"
            f"{'stiffness N/m':>20}{'x (1s) m':>22}{'x0 (1s) m':>22}")
    typer.echo("ours / paper" + " " * 4 + "(x, x0 columns: see x_name/x0_name in --json)")
    typer.echo(head)

    def pair(ours, paper, nd):
        p = "-" if paper is None else paper
        return f"{ours:.{nd}f} / {p}"

    for r in rows:
        p = r.paper
        typer.echo(
            f"{r.model:<11}{(r.case or '-'):<7}{(r.part or '-'):<6}{r.alpha0_deg:>8.2f}"
            f"{pair(r.alpha_1s_deg, p['alpha_1s_deg'], 2):>18}"
            f"{pair(r.stiffness_n_per_m, p['stiffness_n_per_m'], 1):>20}"
            f"{pair(r.x_1s_m, p['x_1s_m'], 5):>22}{pair(r.x0_1s_m, p['x0_1s_m'], 5):>22}")


#: Each CSV input's accepted value column (after ``time_s``): the documented name first, then the
#: column ``simulate --out`` writes for the same quantity.
SERIES_COLUMNS = {"--x-csv": ("x_m",), "--fext-csv": ("f_n", "f_ext_n"), "--p-csv": ("p_n",),
                  "--excitation-csv": ("u", "excitation")}


def _check_loads(kind, problem: int, given: dict) -> None:
    """Refuse load options that would be ignored or conflict; ``given`` maps each option to its value."""
    thelen = kind.value == "thelen"  # ModelKind.THELEN, without importing the models here
    for step in ("--p", "--fext", "--excitation"):
        if given[step] is not None and given[step + "-csv"] is not None:
            raise ModelParameterError(f"give `{step}` or `{step}-csv`, not both (a step or a series)")
    # what a problem finds is not an input of it (problem 1 finds P, or thelen's excitation;
    # problem 2 finds F_ext); the other model's drive is refused below
    found = {1: ("--excitation", "--excitation-csv") if thelen else ("--p", "--p-csv"),
             2: ("--fext", "--fext-csv")}.get(problem, ())
    named = [o for o in found if given[o] is not None]
    if named:
        what = {1: "thelen's excitation" if thelen else "the internal force P", 2: "the external force F_ext"}[problem]
        raise ModelParameterError(f"`{named[0]}` is what problem {problem} finds ({what}, from --x-csv); "
                                  f"leave it out, or choose another --problem")
    if thelen and (given["--p"] is not None or given["--p-csv"] is not None):
        raise ModelParameterError("`--p` and `--p-csv` are loads of the paper's models; thelen is driven by "
                                  "--excitation or --excitation-csv")
    if not thelen and (given["--excitation"] is not None or given["--excitation-csv"] is not None):
        raise ModelParameterError("`--excitation` and `--excitation-csv` are inputs of the thelen model only")
    if given["--excitation"] is not None and not 0.0 <= given["--excitation"] <= 1.0:
        raise ModelParameterError(f"`--excitation` must lie in [0, 1], got {given['--excitation']}")
    if problem == 3 and given["--x-csv"] is not None:
        raise ModelParameterError("`--x-csv` is an input of problems 1 and 2 only; add --problem 1 or 2")


def _read_series(path: Path, option: str, t_end: float):
    """A ``time_s,<value>`` CSV input covering ``[0, t_end]`` -> ``Sampled``."""
    from pennaview.io.tables import read_series_csv
    from pennaview.models import Sampled

    return Sampled.from_arrays(*read_series_csv(path, SERIES_COLUMNS[option], option=option, until_s=t_end))


def result_rows(res):
    """CSV header and rows of a simulation result (angles in degrees).

    Parameters
    ----------
    res : SimulationResult

    Returns
    -------
    header : list of str
        ``time_s, x_m, f_ext_n``, then per part ``x0_m, alpha_deg, stiffness_n_per_m, p_n``
        (``x0_left_m``, ``x0_right_m``, ... for two), then the model's other per-time outputs.
    data : ndarray, shape (n_t, len(header))
    """
    n = res.n_parts
    suf = [""] if n == 1 else ["_left", "_right"]
    cols = [("time_s", res.t_s), ("x_m", res.x_m), ("f_ext_n", res.f_ext_n)]
    for i in range(n):
        cols += [(f"x0{suf[i]}_m", res.x0_m[i]), (f"alpha{suf[i]}_deg", np.degrees(res.alpha_rad[i])),
                 (f"stiffness{suf[i]}_n_per_m", res.stiffness_n_per_m[i]), (f"p{suf[i]}_n", res.p_n[i])]
    for k, v in res.extra.items():
        if np.ndim(v) == 1 and len(v) == len(res.t_s):
            cols.append((k, v))
    header = [c[0] for c in cols]
    data = np.column_stack([np.asarray(c[1], dtype=float) for c in cols])
    return header, data


@app.command()
def simulate(
    model: str = typer.Argument(..., metavar="MODEL", help="ww-uni, bz-uni, hill-zajac, ww-bi, bz-bi, fusiform or thelen. hill-zajac is the paper's model, equations (6)-(8) as printed (for reproducing the paper; non-physical outputs are flagged with a warning naming the equation); thelen is OpenSim's Thelen2003Muscle, the standard Hill-type muscle (driven by --excitation; --l0 is its optimal fibre length)."),
    problem: int = typer.Option(3, "--problem", help="1: find P; 2: find F_ext; 3: find x."),
    alpha0: str | None = typer.Option(None, "--alpha0", help="Initial pennation, deg; A,B for bipennate (default 15; fusiform 0)."),
    l0: float | None = typer.Option(None, "--l0", help="Initial length, m (default Table 1)."),
    tt: float | None = typer.Option(None, "--tt", help="Thickness, m: sets l0 = tt/sin(alpha0)."),
    p: float | None = typer.Option(None, "--p", help="Internal force step, N (default 50; not for thelen, driven by --excitation)."),
    fext: float | None = typer.Option(None, "--fext", help="External force step, N (default 10)."),
    t_end: float = typer.Option(1.0, "--t-end", help="End time, s."),
    n_samples: int = typer.Option(201, "--n-samples", help="Output samples."),
    x_csv: Path | None = typer.Option(None, "--x-csv", help="x(t) for problems 1, 2: CSV with the header time_s,x_m, from t = 0 to --t-end."),
    fext_csv: Path | None = typer.Option(None, "--fext-csv", help="F_ext(t) CSV with the header time_s,f_n (or time_s,f_ext_n), from t = 0 to --t-end (instead of --fext)."),
    p_csv: Path | None = typer.Option(None, "--p-csv", help="P(t) CSV with the header time_s,p_n, from t = 0 to --t-end (instead of --p)."),
    excitation: float | None = typer.Option(None, "--excitation", help="thelen: step excitation (0-1) at t = 0 (default 0.05)."),
    excitation_csv: Path | None = typer.Option(None, "--excitation-csv", help="thelen: excitation u(t) CSV with the header time_s,u (or time_s,excitation), from t = 0 to --t-end (instead of --excitation)."),
    bz_law: str = typer.Option(_DEFAULT_BZ_LAW, "--bz-law", help="BZ reading."),
    from_image: Path | None = typer.Option(None, "--from-image", help="Start from an image's measurement."),
    roi: list[str] | None = typer.Option(None, "--roi", help="With --from-image: X,Y,W,H; twice for a bipennate model (left, right part)."),
    frame: int | None = typer.Option(None, "--frame", help="With --from-image: frame of a multi-frame file (0-based)."),
    mm_per_px: float | None = typer.Option(None, "--mm-per-px", help="With --from-image: pixel size in mm; default: the image's own (DICOM, ImageJ TIFF, NIfTI), else its depth ruler."),
    out: Path | None = typer.Option(None, "--out", help="Trajectory table: .csv, .xlsx (sheets rows and run) or .json."),
    plot: Path | None = typer.Option(None, "--plot", help="Figure (PNG, PDF, SVG) of the time series."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Simulate one model on one dynamics problem (step loads at t = 0 unless CSVs are given).

    \f
    Each parameter is the argument or option beside it; its ``help=`` says what it does
    (``pennaview simulate -h``).

    Parameters
    ----------
    model, problem, alpha0, l0, tt, p, fext
        ``MODEL``, ``--problem``, ``--alpha0``, ``--l0``, ``--tt``, ``--p``, ``--fext``.
    t_end, n_samples, x_csv, fext_csv, p_csv
        ``--t-end``, ``--n-samples``, ``--x-csv``, ``--fext-csv``, ``--p-csv``.
    excitation, excitation_csv, bz_law, from_image, roi
        ``--excitation``, ``--excitation-csv``, ``--bz-law``, ``--from-image``, ``--roi``.
    frame, mm_per_px, out, plot, json_out
        ``--frame``, ``--mm-per-px``, ``--out``, ``--plot``, ``--json``.
    """
    from pennaview.models import ModelKind, Problem, build_model, simulate as run_simulation

    try:
        kind = ModelKind(model)
    except ValueError:
        names = ", ".join(k.value for k in ModelKind)
        raise ModelParameterError(f"MODEL must be one of {names}; got {model!r}") from None
    if problem not in (1, 2, 3):
        raise ModelParameterError(f"`--problem` must be 1, 2 or 3, got {problem}")
    inputs = [x_csv, fext_csv, p_csv, excitation_csv, from_image]  # none of them is written over
    figure_name(plot, inputs=inputs)
    from pennaview.io.tables import write_table

    if out is not None:
        table_name(out, inputs=inputs)  # a bad name fails now, not after the run
    law = _bz_law(bz_law)
    if from_image is None:
        given = [o for o, v in (("--roi", roi), ("--frame", frame), ("--mm-per-px", mm_per_px)) if v]
        if given:
            raise ModelParameterError(f"`{given[0]}` belongs to --from-image IMAGE; give that too, or leave it out")
    else:
        # the image gives alpha_p0 and tt, and with them l0 = tt/sin(alpha_p0) (thelen's optimal
        # fibre length too)
        given = [o for o, v in (("--alpha0", alpha0), ("--tt", tt), ("--l0", l0)) if v is not None]
        if given:
            raise ModelParameterError(f"`{given[0]}` is measured from the image with --from-image; leave it out, "
                                      "or leave out --from-image to give it yourself")
    _check_loads(kind, problem, {"--p": p, "--p-csv": p_csv, "--fext": fext, "--fext-csv": fext_csv,
                                 "--excitation": excitation, "--excitation-csv": excitation_csv, "--x-csv": x_csv})
    if fext is None:
        fext = 10.0
    if p is None:
        p = 50.0
    # the default pennation is Table 1's for pennate models, none for the fusiform one
    alpha0_arg: str | float = alpha0 if alpha0 is not None else (0.0 if kind is ModelKind.FUSIFORM else "15")
    if from_image is not None:
        init = initial_from_image(from_image, roi=list(roi or []) or None, mm_per_px=mm_per_px,
                                  frame=frame, model=kind.value)  # image coupling (issue 6)
        alpha0_arg, tt = init["alpha0_deg"], init.get("tt_m", tt)
    m = build_model(kind, alpha0_deg=alpha0_arg, l0_m=l0, tt_m=tt, bz_law=law)
    x_sig = _read_series(x_csv, "--x-csv", t_end) if x_csv else None
    if problem in (1, 2) and x_sig is None:
        raise ModelParameterError(f"problem {problem} needs the displacement: give --x-csv FILE")
    f_sig = _read_series(fext_csv, "--fext-csv", t_end) if fext_csv else fext
    p_sig = _read_series(p_csv, "--p-csv", t_end) if p_csv else p
    thelen = kind is ModelKind.THELEN
    u_sig = (_read_series(excitation_csv, "--excitation-csv", t_end) if excitation_csv
             else excitation)
    res = run_simulation(m, problem=Problem(problem), t_end_s=t_end, p_n=p_sig, f_ext_n=f_sig,
                         x_m=x_sig, excitation=u_sig, n_samples=n_samples)
    # the library names its arguments (`p_n`); the user typed options (P from --p-csv, if so)
    names = {"p_n": "`--p-csv`"} if p_csv else None
    message = option_words(res.message, names)
    warnings = [option_words(w, names) for w in res.warnings]
    if from_image is not None:  # the measurement the model starts from, when doubtful
        init["from_image"]["warnings"] = [option_words(w) for w in init["from_image"]["warnings"]]
        for w in init["from_image"]["warnings"]:
            typer.echo(f"warning: the image: {w}", err=True)
    if message:
        typer.echo(f"warning: {message}", err=True)
    for w in warnings:
        typer.echo(f"warning: {w}", err=True)
    if plot is not None:
        from pennaview.plot.models import plot_simulation

        plot_simulation(res, plot)
    params = {"model": kind.value, "problem": problem, "alpha0_deg": _num(
        [float(a) for a in (alpha0_arg.split(",") if isinstance(alpha0_arg, str) else [alpha0_arg])]),
        "l0_m": l0, "tt_m": tt,
        # inputs only: problem 1 finds P, problem 2 finds F_ext; CSV inputs are not numbers
        "p_n": None if (p_csv or problem == 1 or thelen) else p,
        "f_ext_n": None if (fext_csv or problem == 2) else fext,
        "t_end_s": t_end, "bz_law": law.value if kind in (ModelKind.BZ_UNI, ModelKind.BZ_BI) else None}
    if thelen:
        params["excitation"] = (None if (excitation_csv or problem == 1) else
                                0.05 if excitation is None else excitation)
    if from_image is not None:  # image coupling (issue 6): what the model was started from
        params["from_image"] = init["from_image"]
    final = {k: _num(v) for k, v in res.final.items()}
    if out is not None:
        header, data = result_rows(res)
        write_table(out, header, ([float(f"{v:.10g}") if math.isfinite(v) else None for v in row] for row in data),
                    params=params, summary={"status": res.status.value, "message": message,
                                            "warnings": warnings, "final": final})
    if json_out:
        typer.echo(json.dumps({"params": params, "final": final, "status": res.status.value,
                               "message": message, "warnings": warnings,
                               "nfev": res.nfev}))
        return
    if from_image is not None:
        typer.echo(_start_line(init["from_image"]))
    typer.echo(f"{kind.value}, problem {problem}, t = {sig(final['t_s'])} s ({res.status.value})")
    for k, v in final.items():
        if k != "t_s":
            typer.echo(f"  {k:<22} {sig(v)}")
    if out is not None:
        typer.echo(f"trajectory written to {out}")
    if plot is not None:
        typer.echo(f"figure written to {plot}")


def _start_line(st: dict) -> str:
    """What ``--from-image`` measured and started the model from, in words."""
    ics = st["initial"] if isinstance(st["initial"], list) else [st["initial"]]
    parts = []
    for ic in ics:
        parts.append(f"alpha_p0 = {sig(ic['alpha_p0_deg'])} deg, tt = {sig(ic['tt_m'] * 1e3)} mm, "
                     f"l0 = tt/sin(alpha_p0) = {sig(ic['l0_m'] * 1e3)} mm (measured fascicle "
                     f"{sig(None if ic['fascicle_length_measured_m'] is None else ic['fascicle_length_measured_m'] * 1e3)} mm)")
    return (f"started from {st['source']} at {sig(ics[0]['mm_per_px'])} mm/px ({scale_words(st.get('scale_source'))}): "
            + "; ".join(parts))
