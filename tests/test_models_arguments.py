"""The model entries' defaults and argument checks (a new user's report, items 9, 14, 15, 16)."""

from __future__ import annotations

import numpy as np
import pytest

import pennaview as pv
from pennaview.errors import ModelParameterError
from pennaview.models import build_model, simulate, table2


def test_fusiform_runs_with_its_defaults():
    # the 15 deg default of the pennate models is not passed to the fusiform one
    r = pv.simulate("fusiform")
    assert r.status.value == "ok" and np.all(r.alpha_rad == 0.0)
    assert type(build_model("fusiform")).__name__ == "FusiformWW"
    with pytest.raises(ModelParameterError, match="leave `alpha0_deg` out or 0"):
        build_model("fusiform", alpha0_deg=10.0)


def test_the_pennate_default_is_still_table1s():
    assert build_model("ww-uni").alpha_p0_rad == pytest.approx(np.radians(15.0))
    assert round(pv.simulate("ww-uni").final["alpha_deg"], 2) == 16.92


@pytest.mark.parametrize("kw, word", [
    (dict(alpha0_deg=-5), "`alpha0_deg` must lie in (0, 90)"),
    (dict(alpha0_deg="abc"), "`alpha0_deg` must be DEG or A,B"),
    (dict(alpha0_deg="15,20"), "`alpha0_deg` for ww-uni"),
])
def test_messages_name_alpha0_deg(kw, word):
    with pytest.raises(ModelParameterError) as exc:
        build_model("ww-uni", **kw)
    assert word in str(exc.value)


def test_unknown_bz_law_lists_the_choices():
    with pytest.raises(ModelParameterError, match="`bz_law` must be one of 'linear\\+cubic', 'cubic', 'linear'; got 'x'"):
        build_model("bz-uni", bz_law="x")
    with pytest.raises(ModelParameterError, match="`bz_law`"):
        table2(bz_law="x")
    assert type(build_model("bz-uni", bz_law="cubic")).__name__ == "UnipennateBZ"


@pytest.mark.parametrize("n", [2.5, "11", True, 1])
def test_n_samples_must_be_a_whole_number(n):
    with pytest.raises(ModelParameterError, match="`n_samples` must be a whole number of at least 2"):
        simulate(build_model("ww-uni"), n_samples=n)
    assert simulate(build_model("ww-uni"), n_samples=np.int64(3)).t_s.size == 3


@pytest.mark.parametrize("t", [0, -1.0, float("nan"), "1"])
def test_table2_names_t_s(t):
    with pytest.raises(ModelParameterError, match="^`t_s` must be a positive number of seconds"):
        table2(t_s=t)


def test_simulation_arrays_are_read_only():
    r = pv.simulate("ww-bi", alpha0_deg="15,20", n_samples=11)
    for name in ("t_s", "x_m", "x0_m", "alpha_rad", "stiffness_n_per_m", "p_n", "f_ext_n"):
        a = getattr(r, name)
        assert not a.flags.writeable, name
        with pytest.raises(ValueError):
            a[0] = 1.0
    assert r.extra and not any(v.flags.writeable for v in r.extra.values())
