"""`pennaview table2` and `pennaview simulate` through the CLI."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from pennaview.cli import app
from writers import error_line

runner = CliRunner()

#: The paper's Table 2 as printed (model, case, part) -> alpha(1 s), stiffness, x, x0.
PRINTED = {
    ("ww-uni", None, None): ("16.92", "275.1", "0.03952", "0.03800"),
    ("hill-zajac", None, None): ("16.92", "275.1", "0.03952", "0.03800"),
    ("ww-bi", "15/15", "left"): ("17.37", "229.5", "0.04752", "0.04565"),
    ("ww-bi", "15/15", "right"): ("17.37", "229.5", "0.04752", "0.04565"),
    ("ww-bi", "15/20", "left"): ("17.41", "226.7", "0.04812", "0.04622"),
    ("ww-bi", "15/20", "right"): ("23.16", "243.0", "0.04812", "0.04476"),
    ("fusiform", None, None): (None, "258.6", "0.03867", "0.03867"),
}


def _decimals(s: str) -> int:
    return len(s.split(".")[1]) if "." in s else 0


@pytest.fixture(scope="module")
def table():
    res = runner.invoke(app, ["table2", "--json"])
    assert res.exit_code == 0, res.stderr
    return json.loads(res.stdout)


def test_table2_json_keys(table):
    assert len(table) == 12
    keys = {"model", "case", "part", "alpha0_deg", "alpha_1s_deg", "stiffness_n_per_m", "x_1s_m", "x0_1s_m"}
    for row in table:
        assert keys <= set(row)
    assert {r["model"] for r in table} == {"ww-uni", "bz-uni", "hill-zajac", "ww-bi", "bz-bi", "fusiform"}


def test_table2_matches_the_printed_digits(table):
    seen = 0
    for row in table:
        key = (row["model"], row["case"], row["part"])
        if key not in PRINTED:
            continue
        seen += 1
        for name, printed in zip(("alpha_1s_deg", "stiffness_n_per_m", "x_1s_m", "x0_1s_m"), PRINTED[key]):
            if printed is None:
                continue
            nd = _decimals(printed)
            assert f"{row[name]:.{nd}f}" == printed, (key, name, row[name], printed)
    assert seen == 7


def test_table2_bz_rows_carry_the_papers_values_beside_ours(table):
    bz = [r for r in table if r["model"].startswith("bz")]
    assert len(bz) == 5
    uni = next(r for r in bz if r["model"] == "bz-uni")
    assert uni["paper"]["stiffness_n_per_m"] == 278.2
    # every number is a JSON number (the paper's "[-]" is null), never a string
    for r in table:
        for v in [*(r[k] for k in ("alpha0_deg", "alpha_1s_deg", "stiffness_n_per_m", "x_1s_m", "x0_1s_m")),
                  *r["paper"].values()]:
            assert v is None or isinstance(v, float), (r["model"], v)
    fus = next(r for r in table if r["model"] == "fusiform")
    assert fus["paper"]["alpha0_deg"] is None and fus["paper"]["x_1s_m"] == 0.03867
    assert (uni["x_name"], uni["x0_name"]) == ("x1", "x_w")
    assert all(math.isfinite(r["x_1s_m"]) for r in bz)


def test_table2_text():
    res = runner.invoke(app, ["table2"])
    assert res.exit_code == 0
    assert "275.1 / 275.1" in res.stdout and "0.04812 / 0.04812" in res.stdout


def test_simulate_json_unipennate():
    res = runner.invoke(app, ["simulate", "ww-uni", "--json"])
    assert res.exit_code == 0, res.stderr
    obj = json.loads(res.stdout)
    f = obj["final"]
    assert round(f["alpha_deg"], 2) == 16.92 and round(f["x0_m"], 5) == 0.038
    assert {"x_m", "x0_m", "alpha_deg", "stiffness_n_per_m"} <= set(f)
    assert obj["params"]["model"] == "ww-uni" and obj["status"] == "ok"


def test_simulate_bipennate_alpha_pair():
    res = runner.invoke(app, ["simulate", "ww-bi", "--alpha0", "15,20", "--json"])
    assert res.exit_code == 0, res.stderr
    f = json.loads(res.stdout)["final"]
    assert [round(a, 2) for a in f["alpha_deg"]] == [17.41, 23.16]
    assert [round(s, 1) for s in f["stiffness_n_per_m"]] == [226.7, 243.0]


def test_simulate_loads_and_length_options():
    a = json.loads(runner.invoke(app, ["simulate", "ww-uni", "--json", "--p", "40", "--fext", "5",
                                       "--l0", "0.3", "--t-end", "2"]).stdout)
    assert a["params"]["p_n"] == 40.0 and a["final"]["t_s"] == 2.0
    assert a["final"]["x0_m"] < 0.038


def test_simulate_out_csv_and_plot(tmp_path):
    out, fig = tmp_path / "traj.csv", tmp_path / "fig.png"
    res = runner.invoke(app, ["simulate", "hill-zajac", "--out", str(out), "--plot", str(fig),
                              "--n-samples", "51"])
    assert res.exit_code == 0, res.stderr
    rows = list(csv.reader(out.open()))
    assert rows[0][:3] == ["time_s", "x_m", "f_ext_n"] and "Act" in rows[0]
    assert len(rows) == 52
    assert float(rows[-1][0]) == 1.0
    assert fig.stat().st_size > 10_000 and fig.read_bytes()[:4] == b"\x89PNG"


def test_simulate_problem1_from_csv(tmp_path):
    # problem 3's trajectory, written and read back, returns the 50 N internal force
    traj = tmp_path / "traj.csv"
    assert runner.invoke(app, ["simulate", "ww-uni", "--out", str(traj), "--n-samples", "2001"]).exit_code == 0
    data = np.genfromtxt(traj, delimiter=",", names=True)
    xcsv = tmp_path / "x.csv"
    np.savetxt(xcsv, np.column_stack([data["time_s"], data["x_m"]]), delimiter=",",
               header="time_s,x_m", comments="")
    res = runner.invoke(app, ["simulate", "ww-uni", "--problem", "1", "--x-csv", str(xcsv), "--json"])
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["final"]["p_n"] == pytest.approx(50.0, abs=1e-3)


def test_simulate_geometric_limit_warns():
    res = runner.invoke(app, ["simulate", "ww-uni", "--p", "2000", "--json"])
    assert res.exit_code == 0
    obj = json.loads(res.stdout)
    assert obj["status"] == "geometric_limit" and "90 deg" in obj["message"]
    assert obj["final"]["stiffness_n_per_m"] is None
    assert res.stderr.startswith("warning: ")


@pytest.mark.parametrize("args,needle", [
    (["simulate", "tripennate"], "MODEL"),
    (["simulate", "ww-uni", "--alpha0", "95"], "alpha0"),
    (["simulate", "ww-uni", "--alpha0", "0"], "alpha0"),
    (["simulate", "ww-bi", "--alpha0", "15,20,25"], "alpha0"),
    (["simulate", "ww-uni", "--l0", "-0.3"], "`--l0`"),
    (["simulate", "ww-uni", "--l0", "0.1", "--tt", "0.2"], "--tt"),
    (["simulate", "ww-uni", "--problem", "4"], "problem"),
    (["simulate", "ww-uni", "--problem", "1"], "x-csv"),
    (["simulate", "ww-uni", "--t-end", "0"], "`--t-end`"),
    (["simulate", "ww-uni", "--x-csv", "/nonexistent/x.csv", "--problem", "1"], "x-csv"),
    (["simulate", "ww-uni", "--from-image", "/nonexistent/img.png"], "img.png"),
    (["simulate", "ww-uni", "--x-csv", "x.csv"], "x-csv"),
    (["simulate", "bz-uni", "--bz-law", "quadratic"], "bz-law"),
    (["table2", "--bz-law", "nope"], "bz-law"),
])
def test_bad_input_is_one_error_line(args, needle):
    line = error_line(runner.invoke(app, args))
    assert needle in line


def test_default_bz_law_spelt_out_in_the_cli_matches_the_enum():
    from pennaview.cli.models import _DEFAULT_BZ_LAW
    from pennaview.models import BZLaw

    assert BZLaw(_DEFAULT_BZ_LAW) is BZLaw.LINEAR_PLUS_CUBIC
