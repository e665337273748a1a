"""Figures are written in the format their file name asks for (``save_figure``), by every writer:
``simulate --plot``, ``compare --plot`` and ``cine --plot``."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from pennaview.cine.series import CineSeries, track_series
from pennaview.cine.stream import FrameResult
from pennaview.cli import app
from pennaview.coupling import MeasuredSeries, compare
from pennaview.measurement import measure
from pennaview.models import Problem, build_model, simulate
from pennaview.phantom import make_phantom, phantom_frames
from pennaview.plot import figure_format, save_figure
from pennaview.plot.cine import plot_cine
from pennaview.plot.compare import write_compare_plot
from pennaview.plot.models import plot_simulation
from writers import to_u8, write_tiff_stack

#: The first bytes of each format, from the format's own specification.
MAGIC = {".png": b"\x89PNG\r\n\x1a\n", ".pdf": b"%PDF-", ".svg": b"<?xml", ".jpg": b"\xff\xd8\xff"}


@pytest.fixture(scope="module")
def simulation():
    return simulate(build_model("hill-zajac"), problem=Problem(3), t_end_s=1.0, n_samples=21)


@pytest.fixture(scope="module")
def comparison():
    t = np.arange(11) / 10.0
    return compare(MeasuredSeries.from_arrays(time_s=t, pennation_deg=15 + 5 * t, thickness_mm=20 + 0 * t))


@pytest.fixture(scope="module")
def cine_series():
    s = CineSeries()
    for i, angle_deg in enumerate((18.0, 19.0, 20.0)):
        ph = make_phantom(shape=(240, 280), thickness_px=120.0, fascicle_angle_deg=angle_deg, seed=i)
        s.append(FrameResult(i, i / 10.0, measure(ph.pixels)))
    return s


@pytest.fixture(scope="module")
def writers(simulation, comparison, cine_series):
    """Each figure writer as ``write(path)``."""
    return {
        "simulation": lambda p: plot_simulation(simulation, p),
        "compare": lambda p: write_compare_plot(p, comparison),
        "cine": lambda p: plot_cine(cine_series, track_series(cine_series), p, title="run"),
    }


def _is_format(data: bytes, suffix: str) -> bool:
    if suffix == ".svg":
        return data.startswith(MAGIC[".svg"]) and b"<svg" in data[:2000]
    return data.startswith(MAGIC[suffix])


@pytest.mark.parametrize("which", ["simulation", "compare", "cine"])
@pytest.mark.parametrize("suffix", [".png", ".pdf", ".svg"])
def test_each_writer_saves_the_format_of_the_suffix(writers, which, suffix, tmp_path):
    path = tmp_path / f"fig{suffix}"
    writers[which](path)
    data = path.read_bytes()
    assert _is_format(data, suffix), (which, suffix, data[:16])
    others = [s for s in (".png", ".pdf", ".svg") if s != suffix]
    assert not any(_is_format(data, s) for s in others)
    # nothing but the figure: the atomic write leaves no temporary file behind
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


@pytest.mark.parametrize("which", ["simulation", "compare", "cine"])
def test_unsupported_suffix_is_the_cine_error_and_writes_nothing(writers, which, tmp_path):
    path = tmp_path / "fig.xyz"
    with pytest.raises(ValueError) as exc:
        writers[which](path)
    assert str(exc.value) == f"{path}: unsupported figure format 'xyz'; use .jpeg, .jpg, .pdf, .png, .svg"
    with pytest.raises(ValueError) as same:
        figure_format(path)
    assert str(exc.value) == str(same.value)
    assert list(tmp_path.iterdir()) == []


def test_save_figure_suffix_rules(tmp_path):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2.0, 1.5))
    fig.subplots().plot([0, 1], [1, 0])
    assert save_figure(fig, tmp_path / "a.PDF").read_bytes().startswith(MAGIC[".pdf"])
    assert save_figure(fig, tmp_path / "plain").read_bytes().startswith(MAGIC[".png"])
    assert save_figure(fig, tmp_path / "b.jpg").read_bytes().startswith(MAGIC[".jpg"])
    # dpi reaches raster formats: twice the dpi, twice the width (PNG IHDR width at bytes 16..20)
    lo = save_figure(fig, tmp_path / "lo.png", dpi=50).read_bytes()
    hi = save_figure(fig, tmp_path / "hi.png", dpi=100).read_bytes()
    assert int.from_bytes(lo[16:20], "big") == 100 and int.from_bytes(hi[16:20], "big") == 200


def test_simulation_figure_needs_no_pyplot():
    # A fresh interpreter: other tests may have imported pyplot already.
    code = (
        "import sys, tempfile, pathlib\n"
        "import pennaview.plot.models as pm\n"
        "assert 'matplotlib' not in sys.modules, 'matplotlib imported with the module'\n"
        "from pennaview.models import Problem, build_model, simulate\n"
        "res = simulate(build_model('ww-uni'), problem=Problem(3), t_end_s=1.0, n_samples=11)\n"
        "pm.plot_simulation(res, pathlib.Path(tempfile.mkdtemp()) / 'f.png')\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_cli_simulate_plot_svg_and_bad_suffix(tmp_path):
    fig = tmp_path / "sim.svg"
    res = CliRunner().invoke(app, ["simulate", "ww-uni", "--plot", str(fig), "--n-samples", "21"])
    assert res.exit_code == 0, res.stderr
    assert _is_format(fig.read_bytes(), ".svg")
    bad = CliRunner().invoke(app, ["simulate", "ww-uni", "--plot", str(tmp_path / "sim.xyz"), "--n-samples", "21"])
    assert bad.exit_code == 2
    lines = bad.stderr.strip().splitlines()
    assert lines == [f"error: Invalid value for '--plot': {tmp_path / 'sim.xyz'}: unsupported figure format 'xyz'; "
                     "use .jpeg, .jpg, .pdf, .png, .svg"]


@pytest.mark.parametrize("command", [["simulate", "ww-uni", "--n-samples", "21"], ["compare", "LOOP", "--model", "ww-uni"]])
def test_a_bad_figure_name_fails_before_any_work(tmp_path, command):
    """No run and no results file: the name is checked first, as ``cine`` does."""
    loop = write_tiff_stack(tmp_path / "loop.tif", [to_u8(ph.pixels) for ph in phantom_frames([16.0, 17.0], seed=2)],
                            interval_s=0.1, mm_per_px=0.1)
    args = [str(loop) if a == "LOOP" else a for a in command]
    out = tmp_path / "results.csv"
    res = CliRunner().invoke(app, [*args, "--out", str(out), "--plot", str(tmp_path / "f.xyz")])
    assert res.exit_code == 2
    assert "unsupported figure format 'xyz'" in res.stderr
    assert not out.exists()


def test_cli_compare_plot_pdf(tmp_path):
    frames = [to_u8(ph.pixels) for ph in phantom_frames(np.linspace(16.0, 21.0, 6), thickness_px=200.0, seed=2)]
    stack = write_tiff_stack(tmp_path / "loop.tif", frames, interval_s=0.1, mm_per_px=0.1)
    fig = tmp_path / "cmp.pdf"
    res = CliRunner().invoke(app, ["compare", str(stack), "--model", "ww-uni", "--out", str(tmp_path / "c.csv"),
                                   "--plot", str(fig)])
    assert res.exit_code == 0, res.output
    assert fig.read_bytes().startswith(MAGIC[".pdf"])
