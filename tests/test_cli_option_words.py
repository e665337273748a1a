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
