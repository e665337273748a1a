"""The library names its Python arguments; the command line shows its options instead."""

from __future__ import annotations

from pennaview.cli import option_words


def test_library_names_become_options():
    assert option_words("`fps_hz` 100 Hz ignored: the video records its own timing") == \
        "`--fps` 100 Hz ignored: the video records its own timing"
    assert option_words("choose another start with `from_frame`") == "choose another start with `--from-frame`"
    assert option_words("`alpha0_deg` must lie in (0, 90)") == "`--alpha0` must lie in (0, 90)"
    assert option_words("give two `roi` values") == "give two `--roi` values"
    assert option_words("`out` x.xlsx") == "`--out` x.xlsx"
    assert option_words("`parallel` must be one of") == "`--parallel` must be one of"
    assert option_words("`bz_law` must be one of") == "`--bz-law` must be one of"
    assert option_words("check `rise`") == "check `--rise`"
    assert option_words("give `mm_per_px`, the mm between two ticks") == "give `--mm-per-px`, the mm between two ticks"
    assert option_words("give `frame_folders` to read") == "give `--frame-folders` to read"
    assert option_words("`scheduler` needs Dask distributed") == "`--scheduler` needs Dask distributed"
    assert option_words("check `--rise`") == "check `--rise`"  # once in the command line's words, they stay


def test_a_frame_and_its_measurement_are_reworded_whole():
    from pennaview.cine.stream import FrameResult
    from pennaview.measurement.result import Measurement, Rise
    from pennaview.plot.video import FrameLines
    from pennaview.types import Roi

    m = Measurement(Roi(0, 0, 9, 9), Rise.LEFT, None, None, None, None, None, 0.0, warnings=("check `rise`",))
    fr = FrameResult(2, 0.1, m, ("`fps_hz` 100 Hz ignored",))
    assert fr.worded(option_words).all_warnings == ("check `--rise`", "`--fps` 100 Hz ignored")
    assert fr.worded(None) is fr and m.worded(None) is m
    assert fr.all_warnings == ("check `rise`", "`fps_hz` 100 Hz ignored")  # the original keeps its words
    # the overlay video's frame lines, which `compare` keeps in the command line's words
    lines = FrameLines(wording=option_words)
    lines.step(fr)
    lines.step(FrameResult(3, 0.2, None, ("`roi` outside",)))
    assert lines.by_index[2].warnings == ("check `--rise`", "`--fps` 100 Hz ignored")
    assert lines.by_index[3] == ("`--roi` outside",)
