"""``pennaview compare``: a model started from the first frame against every following frame."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import typer

from pennaview.cli import app, option_words
from pennaview.cli._common import (RISE_HELP, echo_json, figure_name, parse_rise, positive, scale_words, sig, table_name,
                                   video_name)
from pennaview.cli._progress import ProgressLine

__all__ = ["compare", "CSV_COLUMNS", "RIGHT_PART_COLUMNS"]

#: The contract columns (docs/design.md); ``force_estimated_n`` follows with --estimate-force,
#: ``warning`` is always last.
CSV_COLUMNS = (
    "frame", "time_s", "pennation_measured_deg", "pennation_predicted_deg", "pennation_diff_deg",
    "fascicle_length_measured_mm", "fascicle_length_predicted_mm", "thickness_measured_mm",
    "thickness_model_mm",
)
#: A bipennate model's right part (the second --roi); the contract columns hold the left part.
RIGHT_PART_COLUMNS = tuple(
    c.replace("_deg", "_right_deg").replace("_mm", "_right_mm") for c in CSV_COLUMNS[2:]
)


@app.command()
def compare(
    input: Path = typer.Argument(..., metavar="INPUT", help="Cine loop: video, multi-frame DICOM, TIFF stack or a folder of frames."),
    model: str = typer.Option(..., "--model", help="Model: ww-uni, ww-bi (two --roi), bz-uni, bz-bi, thelen (OpenSim's Hill-type muscle, driven by --excitation)."),
    roi: list[str] | None = typer.Option(None, "--roi", help="Region X,Y,W,H in pixels, every frame; a bipennate model takes two (left part, right part). Default: the field found on the first frame."),
    fps: float | None = typer.Option(None, "--fps", help="Frame rate, when the source records none (frame folders)."),
    mm_per_px: float | None = typer.Option(None, "--mm-per-px", help="Pixel size in mm; default: the source's own (DICOM tags, ImageJ TIFF), else the first frame's depth ruler."),
    rise: str | None = typer.Option(None, "--rise", metavar="right|left", help=RISE_HELP),
    p: float | None = typer.Option(None, "--p", help="Step internal force P at the start frame, N (paper: 50; not for thelen, driven by --excitation)."),
    fext: float = typer.Option(10.0, "--fext", help="Step external force F_ext at the start frame, N (paper: 10)."),
    excitation: float | None = typer.Option(None, "--excitation", help="thelen only: step excitation (0-1) at the start frame; default 0.05."),
    from_frame: int = typer.Option(0, "--from-frame", help="Frame the model starts from (0-based)."),
    init_frames: int = typer.Option(1, "--init-frames", help="Frames from the start whose measured pennation sets alpha_p0: 1 = the start frame alone; more = the alpha_p0 with which the model, under the given loads, best follows those frames (least squares)."),
    estimate_force: bool = typer.Option(False, "--estimate-force", help="Solve problem 1 on the measured motion: P(t) per frame and the step P."),
    fit: bool = typer.Option(False, "--fit", help="Fit the step P (least squares on pennation); the predicted columns then use it."),
    fit_fext: bool = typer.Option(False, "--fit-fext", help="With --fit, fit F_ext too (poorly determined near equilibrium; see its standard error)."),
    raw: bool = typer.Option(False, "--raw", help="Use single-frame values instead of the tracked (temporally smoothed) ones."),
    workers: int = typer.Option(1, "--workers", min=1, help="Processes measuring frames (1 = in this process)."),
    out: Path = typer.Option(..., "--out", help="Per-frame table: .csv, .xlsx (sheets rows and run) or .json."),
    plot: Path | None = typer.Option(None, "--plot", help="Figure (PNG, PDF, SVG): measured vs predicted pennation, fascicle length, thickness against time."),
    json_out: bool = typer.Option(False, "--json", help="Print exactly one JSON summary object."),
    overlay_video: Path | None = typer.Option(None, "--overlay-video", help="Also write every frame with the measured lines and the model's predicted fascicle (dashed) drawn: a video (.mp4, .avi) or a folder of PNG frames. A bipennate model: the first region's part."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress or direction line on stderr (warnings still are)."),
) -> None:
    """Measure every frame, start MODEL from the first (or --from-frame K), predict the rest.

    \f
    Each parameter is the argument or option beside it; its ``help=`` says what it does
    (``pennaview compare -h``).

    Parameters
    ----------
    input, model, roi, fps, mm_per_px, rise, p
        ``INPUT``, ``--model``, ``--roi``, ``--fps``, ``--mm-per-px``, ``--rise``, ``--p``.
    fext, excitation, from_frame, init_frames
        ``--fext``, ``--excitation``, ``--from-frame``, ``--init-frames``.
    estimate_force, fit, fit_fext, raw, workers, out
        ``--estimate-force``, ``--fit``, ``--fit-fext``, ``--raw``, ``--workers``, ``--out``.
    plot, json_out, overlay_video, quiet
        ``--plot``, ``--json``, ``--overlay-video``, ``--quiet``.
    """
    from pennaview.coupling import compare as run_compare
    from pennaview.coupling import estimate_force as run_force
    from pennaview.coupling import fit as run_fit
    from pennaview.coupling import measure_series
    from pennaview.coupling.engine import n_parts_of, parse_kind

    positive(fps, "--fps")
    positive(mm_per_px, "--mm-per-px")
    figure_name(plot, inputs=[input])
    table_name(out, inputs=[input])  # a bad name fails now, not after measuring every frame
    video_name(overlay_video, inputs=[input])
    given_rise = parse_rise(rise)
    if fit_fext and not fit:
        raise typer.BadParameter("needs --fit as well", param_hint="'--fit-fext'")
    if from_frame < 0:
        raise typer.BadParameter(f"must be 0 or more, got {from_frame}", param_hint="'--from-frame'")
    if init_frames < 1:
        raise typer.BadParameter(f"must be 1 or more, got {init_frames}", param_hint="'--init-frames'")
    if init_frames > 1 and fit:
        raise typer.BadParameter("settles the start under the given loads, which --fit replaces; "
                                 "use one or the other", param_hint="'--init-frames'")
    kind = parse_kind(model)
    n_parts = n_parts_of(kind)
    if kind.value == "thelen":
        given = [o for o, v in (("--estimate-force", estimate_force), ("--fit", fit),
                                ("--init-frames", init_frames > 1)) if v]
        if given:
            models = "ww-uni model" if given[0] == "--estimate-force" else "ww-uni, ww-bi, bz-uni and bz-bi models"
            raise typer.BadParameter(f"is for the {models}, not thelen (compared under a given --excitation); "
                                     "leave it out or choose one of those models", param_hint=f"'{given[0]}'")
        if p is not None:
            raise typer.BadParameter("is a load of the paper's models; thelen is driven by --excitation",
                                     param_hint="'--p'")
        if excitation is not None and not 0.0 <= excitation <= 1.0:
            raise typer.BadParameter(f"must lie in [0, 1], got {excitation}", param_hint="'--excitation'")
        p = 0.05 if excitation is None else excitation  # the coupling hands it on as the drive
    elif excitation is not None:
        raise typer.BadParameter("is an input of the thelen model only; use --p", param_hint="'--excitation'")
    elif p is None:
        p = 50.0
    rois = list(roi or [])
    if n_parts == 2 and len(rois) != 2:
        raise typer.BadParameter(f"the {kind.value} model needs two regions, one per part: "
                                 "give --roi twice (left part, then right part)", param_hint="'--roi'")
    if n_parts == 1 and len(rois) > 1:
        raise typer.BadParameter(f"the {kind.value} model takes one region, got {len(rois)}",
                                 param_hint="'--roi'")
    if estimate_force and n_parts == 2:
        raise typer.BadParameter("force estimation (problem 1) needs a unipennate model: a bipennate "
                                 "insertion cannot split one motion into two forces", param_hint="'--estimate-force'")

    from pennaview.io.frames import open_frames

    with open_frames(input, fps_hz=fps) as src:  # a start frame past the end fails now, not after a run
        if src.n_frames is not None and from_frame >= src.n_frames:
            raise typer.BadParameter(f"frame {from_frame} is not in the input ({src.n_frames} frames)",
                                     param_hint="'--from-frame'")
    regions = rois or [None]
    lines = None
    if overlay_video is not None:
        from pennaview.plot.video import FrameLines

        # each frame's lines, for the video drawn once the model has run
        lines = FrameLines(wording=option_words)
    labels = [f"region {i + 1}/{len(regions)}: " if len(regions) > 1 else "" for i in range(len(regions))]
    series = []
    for i, (r, label) in enumerate(zip(regions, labels)):
        progress = ProgressLine("frames", enabled=not quiet, label=label)
        if lines is not None and i == 0:
            lines.inner, progress = progress, lines
        series.append(measure_series(input, roi=r, fps_hz=fps, mm_per_px=mm_per_px, tracked=not raw,
                                     workers=workers, progress=progress, rise=given_rise))
    for s, label in zip(series, labels):  # each region's own direction and warnings (a bipennate muscle has two)
        if not quiet and s.direction is not None:
            typer.echo(label + option_words(s.direction.describe()), err=True)
        for w in s.run_warnings:  # warnings always reach stderr; --quiet silences progress only
            typer.echo(f"warning: {label}{option_words(w)}", err=True)
    pos = np.flatnonzero(series[0].frame == from_frame)
    if pos.size == 0:
        raise typer.BadParameter(f"frame {from_frame} is not in the input ({series[0].n_frames} frames)",
                                 param_hint="'--from-frame'")
    k = int(pos[0])
    parts = series[0] if n_parts == 1 else tuple(series)
    given = run_compare(parts, model=kind, p_n=p, f_ext_n=fext, from_frame=k, initial_frames=init_frames)
    fitted = run_fit(parts, model=kind, p_n=p, f_ext_n=fext, fit_f_ext=fit_fext, from_frame=k) if fit else None
    shown = fitted.comparison if fitted is not None else given
    force = run_force(parts, model=kind, f_ext_n=fext, from_frame=k) if estimate_force else None

    if plot is not None:
        from pennaview.plot.compare import write_compare_plot

        write_compare_plot(plot, shown, force=force)
    if overlay_video is not None:
        from pennaview.plot.video import comparison_overlays, write_overlay_video

        values, predicted = comparison_overlays(shown)
        write_overlay_video(input, overlay_video, lines, values=values, predicted=predicted, fps_hz=fps)

    summary = shown.summary()
    if summary.get("message"):  # the model's words (`p_n`) -> the options (`--p`)
        summary["message"] = option_words(summary["message"])
    if "warnings" in summary:
        summary["warnings"] = [option_words(w) for w in summary["warnings"]]
    summary["predicted_with"] = "fitted" if fitted is not None else "given"
    summary["tracked"] = all(s.tracked for s in series)  # frames too far apart are not tracked
    summary["mm_per_px"] = series[0].mm_per_px
    summary["scale_source"] = series[0].scale_source
    if force is not None:
        summary["estimated_step_force_n"] = _r(force.step_force_n)
        summary["force_status"] = getattr(force.status, "value", force.status)
    if fitted is not None:
        summary["fitted"] = fitted.to_dict()
        summary["given_loads_pennation_mae_deg"] = _r(given.pennation_mae_deg)
    summary["out"] = str(out)
    if plot is not None:
        summary["plot"] = str(plot)
    if overlay_video is not None:
        summary["overlay_video"] = str(overlay_video)
    params = {"input": str(input), "model": kind.value, "roi": rois or None, "fps": fps, "mm_per_px": mm_per_px,
              "p": p, "fext": fext, "from_frame": from_frame, "init_frames": init_frames,
              "estimate_force": estimate_force, "fit": fit, "fit_fext": fit_fext, "raw": raw}
    _write_table(out, shown, force, params=params, summary=summary)
    if json_out:
        echo_json(summary)
        return
    _print_human(input, summary)


def _r(v, nd: int = 4):
    return None if v is None or not math.isfinite(v) else round(float(v), nd)


def _cell(v, scale: float = 1.0, nd: int = 4) -> str:
    return "" if v is None or not math.isfinite(v) else f"{v * scale:.{nd}f}"


def _write_table(path: Path, c, force, *, params: dict, summary: dict) -> None:
    from pennaview.io.tables import write_table

    two = len(c.parts) == 2
    head = list(CSV_COLUMNS) + (list(RIGHT_PART_COLUMNS) if two else [])
    head += ["force_estimated_n"] if force is not None else []
    head += ["warning"]
    rows = []
    for i in range(c.frame.size):
        row = [int(c.frame[i]), _cell(c.time_s[i], nd=6)]
        for pc in c.parts:
            row += [
                _cell(pc.pennation_measured_rad[i], 180 / math.pi),
                _cell(pc.pennation_predicted_rad[i], 180 / math.pi),
                _cell(pc.pennation_diff_rad[i], 180 / math.pi),
                _cell(pc.fascicle_length_measured_m[i], 1e3),
                _cell(pc.fascicle_length_predicted_m[i], 1e3),
                _cell(pc.thickness_measured_m[i], 1e3),
                _cell(pc.thickness_model_m if math.isfinite(c.model_time_s[i]) else math.nan, 1e3),
            ]
        if force is not None:
            row.append(_cell(force.p_n[i], nd=3))
        row.append(option_words("; ".join(c.warnings[i])))  # the library's `fps_hz` -> `--fps`
        rows.append(row)
    write_table(path, head, rows, params=params, summary=summary)


def _print_human(path, s: dict) -> None:
    ini = s["initial"]
    lines = [
        f"input              {path} ({s['frames']} frames, start frame {s['from_frame']})",
        f"model              {s['model']} from the image: alpha_p0 = {sig(ini['alpha_p0_deg'])} deg, "
        f"tt = {sig(ini['tt_m'])} m, l0 = tt/sin(alpha_p0) = {sig(ini['l0_m'])} m"
        + (f" (alpha_p0 settled on {s['initial_frames']} frames)" if s.get("initial_frames", 1) > 1 else ""),
        (f"loads              excitation = {sig(s['p_n'])}, F_ext = {sig(s['f_ext_n'])} N" if s["model"] == "thelen"
         else f"loads              P = {sig(s['p_n'])} N, F_ext = {sig(s['f_ext_n'])} N ({s['predicted_with']})"),
        f"pennation          MAE {_show(s['pennation_mae_deg'])} deg, max |diff| {_show(s['pennation_max_abs_diff_deg'])} deg",
        f"thickness          up to {_show(s['thickness_max_abs_deviation_pct'])} % off the model's constant tt",
        f"scale              {s['mm_per_px']:.4f} mm/px ({scale_words(s.get('scale_source'))})",
    ]
    if "estimated_step_force_n" in s:
        lines.append(f"estimated step P   {_show(s['estimated_step_force_n'])} N (problem 1, median over frames)")
    if "fitted" in s:
        f = s["fitted"]
        lines.append(f"fitted             P = {_show(f['p_n'])} N (sd {_show(f['p_sd_n'])}), "
                     f"F_ext = {_show(f['f_ext_n'])} N; residual RMS {_show(f['residual_rms_deg'])} deg "
                     f"(was {_show(f['initial_residual_rms_deg'])})")
    if s.get("message"):
        lines.append(f"warning: {s['message']}")
    lines += [f"warning: {w}" for w in s.get("warnings", ())]
    lines.append(f"per-frame table    written to {s['out']}")
    if "plot" in s:
        lines.append(f"figure             written to {s['plot']}")
    if "overlay_video" in s:
        lines.append(f"overlay video      written to {s['overlay_video']}")
    typer.echo("\n".join(lines))


def _show(v) -> str:
    return sig(v)
