"""`pennaview batch --regions` (per-input regions, labels.csv as it is) and `--overlays`."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from pennaview.batch import Params, Region, read_regions
from pennaview.batch.regions import params_for
from pennaview.cli import app
from pennaview.phantom import make_phantom, phantom_frames
from pennaview.types import Roi
import writers
from writers import error_line, to_u8

runner = CliRunner()


def _png(path: Path, shape=(160, 200), angle=20.0, seed=1, mirror=False) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    px = to_u8(make_phantom(shape=shape, fascicle_angle_deg=angle, thickness_px=80.0, seed=seed).pixels)
    cv2.imwrite(str(path), px[:, ::-1] if mirror else px)
    return path


def _summary(out: Path) -> dict:
    with open(out / "summary.csv", newline="", encoding="utf-8") as f:
        return {Path(r["input"]).name: r for r in csv.DictReader(f)}


def test_regions_give_each_image_its_own_region_scale_and_direction(tmp_path):
    """Images of different sizes: one --roi could not fit both; the regions file can."""
    _png(tmp_path / "small.png", shape=(160, 200))
    _png(tmp_path / "big.png", shape=(300, 360), seed=2, mirror=True)
    regions = tmp_path / "regions.csv"
    regions.write_text('path,roi,mm_per_px,rise\nsmall.png,"10,5,180,150",0.1,\nbig.png,"20,20,300,250",,left\n'
                       'gone.png,"0,0,50,50",,\n')
    out = tmp_path / "out"
    res = runner.invoke(app, ["batch", "--regions", str(regions), "-o", str(out), "-q"])
    assert res.exit_code == 1, (res.stderr, res.exception)  # gone.png is missing: one error row
    rows = _summary(out)
    assert rows["gone.png"]["status"] == "error" and rows["small.png"]["status"] == "ok"
    small = json.loads((out / "small.json").read_text())
    big = json.loads((out / "big.json").read_text())
    assert small["roi"] == [10, 5, 180, 150] and small["thickness_mm"] == pytest.approx(0.1 * small["thickness_px"], abs=1e-3)
    assert big["roi"] == [20, 20, 300, 250] and big["thickness_mm"] is None
    assert (big["fascicles_rise"], big["rise_source"]) == ("left", "given")
    assert (small["fascicles_rise"], small["rise_source"]) == ("right", "detected")
    assert rows["big.png"]["fascicles_rise"] == "left"


def test_regions_file_errors_stop_before_any_work(tmp_path):
    _png(tmp_path / "a.png")
    bad = tmp_path / "bad.csv"
    bad.write_text("path,region\na.png,1\n")
    assert "lacks the column roi" in error_line(runner.invoke(app, ["batch", "--regions", str(bad), "-o", str(tmp_path / "o")]))
    bad.write_text('path,roi\na.png,0,0,64,48\n')
    assert 'quote the region: "x,y,w,h"' in error_line(
        runner.invoke(app, ["batch", "--regions", str(bad), "-o", str(tmp_path / "o")]))
    bad.write_text('path,roi\na.png,"1,2,3"\n')
    line = error_line(runner.invoke(app, ["batch", "--regions", str(bad), "-o", str(tmp_path / "o")]))
    # the cell, not the batch's --roi
    assert line == "error: `--regions` bad.csv line 2: the roi cell must be X,Y,W,H (four integers), got '1,2,3'"
    with pytest.raises(ValueError, match="^`regions` bad.csv line 2"):  # in Python, the argument of run_batch
        read_regions(bad)
    bad.write_text('path,roi,rise\na.png,,up\n')
    assert "rise must be right or left" in error_line(
        runner.invoke(app, ["batch", "--regions", str(bad), "-o", str(tmp_path / "o")]))
    # a text with more fields on a line than its first line names (a README given by mistake)
    bad.write_text("# a title\nsome text, with a comma, and another\n")
    assert "lacks the columns path, roi" in error_line(
        runner.invoke(app, ["batch", "--regions", str(bad), "-o", str(tmp_path / "o")]))
    assert "not a CSV text file" in error_line(
        runner.invoke(app, ["batch", "--regions", str(tmp_path / "a.png"), "-o", str(tmp_path / "o")]))
    assert not (tmp_path / "o").exists()


def test_a_region_of_the_regions_file_outside_its_image_names_the_cell(tmp_path):
    _png(tmp_path / "a.png")  # 200x160
    (tmp_path / "r.csv").write_text('path,roi\na.png,"150,0,100,100"\n')
    res = runner.invoke(app, ["batch", "--regions", str(tmp_path / "r.csv"), "-o", str(tmp_path / "o"), "-q"])
    assert res.exit_code == 1
    want = "the roi cell of `--regions` (150,0,100,100) lies outside the 200x160 image"
    assert want in res.stderr and "--roi" not in res.stderr
    assert _summary(tmp_path / "o")["a.png"]["error"].startswith(want)
    # the batch's own --roi keeps its name
    res = runner.invoke(app, ["batch", str(tmp_path / "a.png"), "--roi", "150,0,100,100", "-o", str(tmp_path / "o2"), "-q"])
    assert "`--roi` 150,0,100,100 lies outside the 200x160 image" in res.stderr


def test_params_for_keeps_the_batch_options_where_a_row_is_empty():
    base = Params(roi=Roi(0, 0, 20, 20), mm_per_px=0.2)
    rows = [Region(Path("/x/a.png"), None, None, "left")]
    (a, b) = params_for([Path("/x/a.png"), Path("/x/b.png")], rows, base)
    assert (a.roi, a.mm_per_px, a.rise) == (Roi(0, 0, 20, 20), 0.2, "left") and b == base


@pytest.mark.realdata
def test_labels_csv_works_as_it_is(labelled_dir, tmp_path):
    labels = labelled_dir / "labels.csv"
    regions = read_regions(labels)
    with open(labels, newline="", encoding="utf-8") as f:
        table = list(csv.DictReader(f))
    assert len(regions) == len(table) and all(r.path.is_file() for r in regions)
    assert all(r.rise == t["fascicles_rise"] for r, t in zip(regions, table))
    # one image of each set: the labelled region and direction reach the measurement
    picks = [next(r for r in regions if f"/{s}/" in f"/{r.path.relative_to(labelled_dir)}")
             for s in ("vl-ge-logiq", "gm-telemed", "gm-philips")]
    out = tmp_path / "out"
    res = runner.invoke(app, ["batch", *[str(r.path) for r in picks], "--regions", str(labels),
                              "-o", str(out), "-q", "-w", "1"])
    assert res.exit_code == 0, res.stderr
    rows = _summary(out)
    for r in picks:
        row = rows[r.path.name]
        obj = json.loads((out / row["result"]).read_text())
        if r.roi is not None:
            assert obj["roi"] == r.roi.as_list()
        assert (obj["fascicles_rise"], obj["rise_source"]) == (r.rise, "given")
        assert row["fascicles_rise"] == r.rise


def test_overlays_one_per_still(tmp_path):
    still = _png(tmp_path / "s.png")
    frames = phantom_frames([18.0, 19.0, 20.0], shape=(160, 200), thickness_px=80.0, seed=3)
    loop = writers.write_avi(tmp_path / "l.avi", [to_u8(p.pixels) for p in frames], 25.0, grey=True)
    out = tmp_path / "out"
    res = runner.invoke(app, ["batch", str(still), str(loop), "-o", str(out), "--overlays", "-q"])
    assert res.exit_code == 0, res.stderr
    pic = cv2.imread(str(out / "s.overlay.png"), cv2.IMREAD_COLOR)
    # the image, with the overlay's text strip below it
    assert pic is not None and pic.shape[1:] == (200, 3) and pic.shape[0] > 160
    grey = cv2.imread(str(still), cv2.IMREAD_GRAYSCALE)
    # coloured lines drawn over the grey image
    assert (abs(pic[..., 2].astype(int) - pic[..., 0].astype(int)) > 60).sum() > 200
    assert not (grey[..., None] == pic[: grey.shape[0]]).all()
    assert not (out / "l.overlay.png").exists()
    # a rerun keeps the result and the overlay; a deleted overlay is drawn again
    (out / "s.overlay.png").unlink()
    res = runner.invoke(app, ["batch", str(still), str(loop), "-o", str(out), "--overlays", "-q"])
    assert res.exit_code == 0 and (out / "s.overlay.png").is_file()
    assert [r["status"] for r in _summary(out).values()] == ["ok", "skipped"]


def test_a_rows_scale_and_region_are_named_as_its_cells_in_warnings(tmp_path):
    """A row's implausible mm_per_px and a row's region reaching past the field are warned in the
    row's words, not as `--mm-per-px` and `--roi` (which the batch was not given)."""
    screen = np.full((240, 320), 0.25, np.float32)
    screen[30:210, 60:260] = make_phantom(shape=(180, 200), fascicle_angle_deg=18.0, thickness_px=80.0,
                                          seed=4).pixels
    cv2.imwrite(str(tmp_path / "shot.png"), to_u8(screen))
    (tmp_path / "r.csv").write_text('path,roi,mm_per_px\nshot.png,"0,0,320,240",1000\n')
    res = runner.invoke(app, ["batch", "--regions", str(tmp_path / "r.csv"), "-o", str(tmp_path / "o"), "-q"])
    assert res.exit_code == 0, (res.stderr, res.exception)
    warnings = json.loads((tmp_path / "o" / "shot.json").read_text())["warnings"]
    scale = [w for w in warnings if w.startswith("a pixel size of 1000 mm")]
    region = [w for w in warnings if w.startswith("the region reaches beyond")]
    assert scale and scale[0].endswith("check the mm_per_px cell of `--regions`")
    assert region and "draw the roi cell of `--regions` inside the image" in region[0]
    assert not [w for w in warnings if "`--roi`" in w or "`--mm-per-px`" in w]
