"""Choosing the aponeurosis pair among band candidates (``pennaview.detection.muscle``)."""

from __future__ import annotations

import numpy as np
import pytest

from pennaview.detection.aponeurosis import Band
from pennaview.detection.muscle import choose_pair

BANDS = [Band(y, 0.0, 1.0, 50.0) for y in (10.0, 60.0, 150.0)]


def _two_muscles(upper: float, lower: float) -> np.ndarray:
    """Evidence of an upper muscle (rows 10-60, rising right) over a thicker lower one (60-150,
    rising left), at the given strengths per row."""
    ev = np.zeros((160, 100))
    ev[10:60] = upper
    ev[60:150] = -lower
    return ev


def test_the_superficial_of_two_similar_muscles_is_chosen():
    # the lower muscle's evidence sum is larger (more rows), yet within 80 % per the score
    pair = choose_pair(BANDS, _two_muscles(1.0, 0.75), min_thickness_px=20, margin_px=1)
    assert (pair.superficial.y_centre, pair.deep.y_centre, pair.sign) == (10.0, 60.0, 1)


def test_a_clearly_stronger_lower_muscle_wins():
    pair = choose_pair(BANDS, _two_muscles(0.2, 1.0), min_thickness_px=20, margin_px=1)
    assert (pair.superficial.y_centre, pair.deep.y_centre, pair.sign) == (60.0, 150.0, -1)


@pytest.mark.parametrize("upper_rel_score", [1.0, 1.5])
def test_preferring_the_upper_muscle_can_be_turned_off(upper_rel_score):
    pair = choose_pair(BANDS, _two_muscles(1.0, 0.75), min_thickness_px=20, margin_px=1,
                       upper_rel_score=upper_rel_score)
    assert (pair.superficial.y_centre, pair.deep.y_centre, pair.sign) == (60.0, 150.0, -1)


@pytest.mark.parametrize(("layer", "expected"), [((10.0, 60.0), (60.0, 150.0, -1)), ((60.0, 150.0), (10.0, 60.0, 1)),
                                                 ((5.0, 40.0), (60.0, 150.0, -1))])
def test_a_layer_known_not_to_be_the_muscle_is_left_out(layer, expected):
    """Without it the upper muscle wins; a layer excluded leaves out every pair that shares more
    than ``margin_px`` rows with it, the pair holding it among them (10-150 holds all of 10-60),
    and a pair sharing part of it (5-40 shares 30 of the upper muscle's rows); a pair beside it
    stands."""
    pair = choose_pair(BANDS, _two_muscles(1.0, 0.75), min_thickness_px=20, margin_px=1, exclude_layer=layer)
    assert (pair.superficial.y_centre, pair.deep.y_centre, pair.sign) == expected


def test_no_pair_when_every_layer_is_excluded():
    assert choose_pair(BANDS, _two_muscles(1.0, 0.75), min_thickness_px=20, margin_px=1,
                       exclude_layer=(0.0, 160.0)) is None


def test_a_band_left_out_still_sets_what_counts_as_strong():
    """The region's brightest band (the skin under the probe) is left out of the candidates;
    the others' strengths stay relative to it. Relative to the strongest band left, a septum
    (rows of faint texture above it cost a little) counted nearly as fully as the aponeurosis
    above it and won."""
    skin, apo, septum, deep = (Band(y, 0.0, s, 50.0) for y, s in ((5.0, 1.0), (40.0, 0.6), (80.0, 0.25), (150.0, 0.6)))
    ev = np.zeros((160, 100))
    ev[40:80] = 0.2
    ev[80:150] = 1.0
    kw = dict(min_thickness_px=20, margin_px=1, sign=1)
    assert choose_pair([skin, apo, septum, deep], ev, **kw).superficial is apo
    assert choose_pair([apo, septum, deep], ev, **kw, strongest=1.0).superficial is apo
    assert choose_pair([apo, septum, deep], ev, **kw).superficial is septum
