"""Closed-form fixed-thickness geometry against the paper's printed (4A)-(4D)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pennaview.models import geometry as g

angles = st.floats(min_value=1.0, max_value=60.0)
lengths = st.floats(min_value=0.02, max_value=0.6)
fracs = st.floats(min_value=-0.5, max_value=0.97)


@settings(max_examples=300, deadline=None)
@given(a0=angles, l0=lengths, frac=fracs, xdot=st.floats(min_value=-2.0, max_value=2.0))
def test_closed_form_matches_4a_to_4d(a0, l0, frac, xdot):
    a0 = math.radians(a0)
    x = frac * g.limit_x_m(l0, a0)  # from stretched (negative) to near 90 deg
    s = g.fibre_state(x, l0_m=l0, alpha_p0_rad=a0)
    # (4A): pennation from the fibre shortening
    assert g.paper_alpha_4a(s.x0_m, l0_m=l0, alpha_p0_rad=a0) == pytest.approx(s.alpha_rad, rel=1e-10, abs=1e-12)
    # (4B): fibre shortening from insertion displacement and pennation
    assert g.paper_x0_4b(x, s.alpha_rad, l0_m=l0, alpha_p0_rad=a0) == pytest.approx(s.x0_m, rel=1e-9, abs=1e-12)
    # (4C) with (4D): the rate; closed form xdot0 = xdot cos(alpha)
    ref = g.paper_x0dot_4c(xdot, s.x0_m, s.alpha_rad, l0_m=l0, alpha_p0_rad=a0)
    assert float(g.x0_rate(x, xdot, l0_m=l0, alpha_p0_rad=a0)) == pytest.approx(ref, rel=1e-8, abs=1e-12)
    # thickness is constant
    assert s.l_m * s.sin_alpha == pytest.approx(l0 * math.sin(a0), rel=1e-12)


def test_4d_is_the_derivative_of_4a():
    a0, l0 = math.radians(15.0), 0.3429
    x0 = np.linspace(-0.05, 0.2, 41)
    h = 1e-7
    num = (g.paper_alpha_4a(x0 + h, l0_m=l0, alpha_p0_rad=a0)
           - g.paper_alpha_4a(x0 - h, l0_m=l0, alpha_p0_rad=a0)) / (2 * h)
    np.testing.assert_allclose(g.paper_a_4d(x0, l0_m=l0, alpha_p0_rad=a0), num, rtol=1e-6)


def test_rate_is_time_derivative_along_a_trajectory():
    a0, l0 = math.radians(25.0), 0.2
    t = np.linspace(0.0, 1.0, 20001)
    x = 0.05 * np.sin(3 * t) + 0.03 * t
    x0 = g.x0_from_x(x, l0_m=l0, alpha_p0_rad=a0)
    num = np.gradient(x0, t)
    rate = g.x0_rate(x, 0.15 * np.cos(3 * t) + 0.03, l0_m=l0, alpha_p0_rad=a0)
    np.testing.assert_allclose(rate[5:-5], num[5:-5], atol=1e-6)


def test_inverse_and_limit():
    a0, l0 = math.radians(15.0), 0.3429
    x = np.linspace(-0.1, 0.3, 17)
    x0 = g.x0_from_x(x, l0_m=l0, alpha_p0_rad=a0)
    np.testing.assert_allclose(g.x_from_x0(x0, l0_m=l0, alpha_p0_rad=a0), x, atol=1e-12)
    xl = g.limit_x_m(l0, a0)
    assert math.degrees(g.pennation_rad(xl, l0_m=l0, alpha_p0_rad=a0)) == pytest.approx(90.0)
    assert g.fibre_length_m(xl, l0_m=l0, alpha_p0_rad=a0) == pytest.approx(l0 * math.sin(a0))


def test_table2_geometry_point():
    # docs/design.md: x = 0.03952 m gives alpha 16.92 deg, x0 0.03800 m at l0 = 0.3429 m, 15 deg
    s = g.fibre_state(0.03952, l0_m=0.3429, alpha_p0_rad=math.radians(15.0))
    assert round(math.degrees(s.alpha_rad), 2) == 16.92
    assert round(s.x0_m, 5) == 0.03800


@settings(max_examples=200, deadline=None)
@given(a0=angles, l0=lengths, frac=fracs)
def test_pennation_from_fibre_shortening_is_4a(a0, l0, frac):
    a0 = math.radians(a0)
    s = g.fibre_state(frac * g.limit_x_m(l0, a0), l0_m=l0, alpha_p0_rad=a0)
    got = g.pennation_from_x0_rad(s.x0_m, l0_m=l0, alpha_p0_rad=a0)
    assert got == pytest.approx(s.alpha_rad, rel=1e-9, abs=1e-12)
    assert got == pytest.approx(g.paper_alpha_4a(s.x0_m, l0_m=l0, alpha_p0_rad=a0), rel=1e-12)


def test_pennation_from_fibre_shortening_at_and_past_the_limit():
    a0, l0 = math.radians(15.0), 0.4029
    x0l = g.limit_x0_m(l0, a0)
    assert x0l == pytest.approx(l0 - l0 * math.sin(a0), rel=1e-15)
    assert float(g.x0_from_x(g.limit_x_m(l0, a0), l0_m=l0, alpha_p0_rad=a0)) == pytest.approx(x0l)
    a = g.pennation_from_x0_rad([0.0, x0l, x0l + 0.01, l0 + 0.1], l0_m=l0, alpha_p0_rad=a0)
    np.testing.assert_allclose(a, [a0, math.pi / 2, math.pi / 2, math.pi / 2], rtol=1e-15)
