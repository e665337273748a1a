"""``pennaview angle``: measure one image."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import typer

from pennaview.cli import app, option_words
from pennaview.cli._common import (RISE_HELP, echo_json, fmt, overlay_name, parse_rise, parse_roi, positive,
                                   scale_words, sig)

__all__ = ["angle"]


@app.command()
def angle(
    image: Path = typer.Argument(..., metavar="IMAGE", help="Image: PNG, JPEG, BMP, TIFF, DICOM or NIfTI."),
    roi: str | None = typer.Option(None, "--roi", help="Region X,Y,W,H in pixels; default: the ultrasound field, found automatically."),
    frame: int | None = typer.Option(None, "--frame", help="Frame of a multi-frame file (0-based)."),
    slice_index: int | None = typer.Option(None, "--slice", help="Slice of a NIfTI volume (0-based; default: the middle one)."),
    slice_axis: int | None = typer.Option(None, "--slice-axis", help="Axis of the NIfTI volume to slice along (default 2)."),
    mm_per_px: float | None = typer.Option(None, "--mm-per-px", help="Pixel size in mm; overrides the file's own scale."),
    rise: str | None = typer.Option(None, "--rise", metavar="right|left", help=RISE_HELP),
    json_out: bool = typer.Option(False, "--json", help="Print exactly one JSON object (the documented fields)."),
    overlay: Path | None = typer.Option(None, "--overlay", help="Write a picture (PNG or JPEG, after the name) with the region, aponeuroses and fascicles drawn, the values, a legend and the warnings below."),
) -> None:
    """Measure fascicle angle, pennation angle, thickness and fascicle length in one image.

    \f
    Each parameter is the argument or option beside it; its ``help=`` says what it does
    (``pennaview angle -h``).

    Parameters
    ----------
    image, roi, frame, slice_index, slice_axis, mm_per_px
        ``IMAGE``, ``--roi``, ``--frame``, ``--slice``, ``--slice-axis``, ``--mm-per-px``.
    rise, json_out, overlay
        ``--rise``, ``--json``, ``--overlay``.
    """
    from pennaview.detection.field import region_outside_field
    from pennaview.io import load_image
    from pennaview.measurement import measure
    from pennaview.measurement.scale import find_scale

    positive(mm_per_px, "--mm-per-px")
    overlay_name(overlay, inputs=[image])
    given_rise = parse_rise(rise)
    img = load_image(image, frame=frame, slice_index=slice_index, slice_axis=slice_axis)
    region = parse_roi(roi)  # `measure` checks it against the image, with the error line
    scale = find_scale(img, mm_per_px)  # given, else the file's, else the screenshot's ruler
    result = measure(img.pixels, roi=region, mm_per_px=scale.mm_per_px, rise=given_rise,
                     scale_source=scale.source)
    notes = tuple(scale.warnings)
    if region is not None and (outside := region_outside_field(img.pixels, region)):
        notes += (outside,)
    n_frames = int(img.meta.get("n_frames", 1) or 1)
    if n_frames > 1:  # say which frame was measured, in the result's own warnings
        used = 0 if frame is None else frame
        notes += (f"a {n_frames}-frame file: frame {used} was measured"
                  + (" (the first; choose one with --frame, or measure them all with `pennaview cine`)" if frame is None else ""),)
    if notes:
        result = dataclasses.replace(result, warnings=result.warnings + notes)
    result = result.worded(option_words)  # the library's `rise` -> `--rise`, in every output

    if overlay is not None:
        from pennaview.plot.overlay import write_overlay

        write_overlay(overlay, img.pixels, result)
    if json_out:
        echo_json(result.to_dict())
        return
    _print_human(image, img.shape, result, auto_roi=region is None, overlay=overlay)


def _print_human(path, shape, m, *, auto_roi: bool, overlay) -> None:
    d = m.to_dict()
    rows, cols = shape
    x, y, w, h = d["roi"]
    lines = [
        f"image              {path} ({cols}x{rows} px)",
        f"region             x={x} y={y} w={w} h={h}" + ("  (found automatically)" if auto_roi else ""),
        f"fascicles rise     {d['fascicles_rise']} ({d['rise_source']})",
        f"fascicle angle     {fmt(d['fascicle_angle_deg'], 'deg')}  (against the image horizontal)",
        f"pennation angle    {fmt(d['pennation_angle_deg'], 'deg')}  (against the deep aponeurosis)",
        f"superficial apon.  {fmt(d['superficial_aponeurosis_angle_deg'], 'deg')}",
        f"deep aponeurosis   {fmt(d['deep_aponeurosis_angle_deg'], 'deg')}",
        f"thickness          {fmt(d['thickness_px'], 'px')}" + _mm(d["thickness_mm"]),
        f"fascicle length    {fmt(d['fascicle_length_px'], 'px')}" + _mm(d["fascicle_length_mm"]),
        f"scale              {_scale(m.mm_per_px, d['scale_source'])}",
        f"quality            {d['quality']:.2f} (0..1)",
    ]
    lines += [f"warning: {w}" for w in d["warnings"]]
    if overlay is not None:
        lines.append(f"overlay written to {overlay}")
    typer.echo("\n".join(lines))


def _scale(mm_per_px: float | None, source: str | None) -> str:
    if mm_per_px is None:
        return "none (lengths in px only)"
    return f"{mm_per_px:.4f} mm/px ({scale_words(source)})"


def _mm(value: float | None) -> str:
    return "" if value is None else f"  = {sig(value)} mm"
