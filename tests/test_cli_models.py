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


def test_a_fusiform_fibre_shortened_to_nothing_stops_at_the_limit():
    # the fibre's length reaches 0 at x = l0, where the fast path's cos(alpha) divided by zero
    # (a ZeroDivisionError traceback): now the run stops there with the fusiform model's reason
    res = runner.invoke(app, ["simulate", "fusiform", "--p", "400", "--fext", "0", "--json"])
    assert res.exit_code == 0, res.stderr
    obj = json.loads(res.stdout)
    assert obj["status"] == "geometric_limit" and "fibre has shortened to no length" in obj["message"]
    assert "Traceback" not in res.stderr and "RuntimeWarning" not in res.stderr


@pytest.mark.parametrize("fext", ["1e200", "1e308"])
def test_loads_far_beyond_any_muscle_end_in_one_error_line(fext):
    # 1e200 N made solve_ivp's LSODA step on without end (finite states, ever smaller steps);
    # 1e308 N overflows the state at once
    res = runner.invoke(app, ["simulate", "ww-uni", "--fext", fext])
    assert res.exit_code == 2
    line = error_line(res)
    assert line.startswith("error: the integrat") and ("200,000 evaluations" in line or "non-finite" in line)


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


def _csv(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize("option,text,needle", [
    # a foreign header or column count is not data
    ("--fext-csv", "a,b,c\n0,2,3\n1,3,4\n", "expected the columns time_s,f_n (or time_s,f_ext_n), got a,b,c"),
    ("--p-csv", "time_s,x_m\n0,0.038\n1,0.0395\n", "expected the columns time_s,p_n, got time_s,x_m"),
    ("--x-csv", "foo,bar\n0,1\n1,2\n", "expected the columns time_s,x_m, got foo,bar"),
    ("--x-csv", "0,0.038\n1,0.0395\n", "got no header line (the first line is 0,0.038)"),
    ("--x-csv", "time_s,x_m\n0,0.038,1\n1,0.0395\n", "line 2: expected 2 values (time_s,x_m), got 3"),
    ("--x-csv", 'time_s,x_m\n0,"0.038\n"\n1,abc\n', "line 4: 'abc' is not a number"),  # a quoted cell spans lines
    # the actual problem, with its line
    ("--x-csv", "time_s,x_m\n0,abc\n1,0.04\n", "line 2: 'abc' is not a number"),
    ("--x-csv", "time_s,x_m\n0,0.038\n1,0.04\n0.5,0.039\n", "line 4: time 0.5 s does not come after"),
    ("--x-csv", "time_s,x_m\n0,nan\n1,0.04\n", "line 2: 0,nan holds a NaN or infinite value"),
    ("--x-csv", "time_s,x_m\n0,0.038\n", "needs at least two lines of values"),
    # a series that misses part of the run is not extended
    ("--x-csv", "time_s,x_m\n0,0.038\n0.5,0.039\n", "covers t = 0-0.5 s, but the run is t = 0-1 s"),
    ("--fext-csv", "time_s,f_n\n0.2,10\n1,10\n", "covers t = 0.2-1 s, but the run is t = 0-1 s"),
])
def test_csv_inputs_are_checked_naming_the_option_and_the_file(tmp_path, option, text, needle):
    p = _csv(tmp_path, "in.csv", text)
    args = ["simulate", "ww-uni", option, p] + (["--problem", "1"] if option == "--x-csv" else [])
    line = error_line(runner.invoke(app, args))
    assert line.startswith(f"error: `{option}` {p}") and needle in line, line


def test_a_binary_file_given_as_csv_is_not_a_text_file(tmp_path):
    p = tmp_path / "img.png"
    p.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    line = error_line(runner.invoke(app, ["simulate", "ww-uni", "--problem", "1", "--x-csv", str(p)]))
    assert line.startswith(f"error: `--x-csv` {p} is not a CSV text file") and "codec" not in line


def test_csv_inputs_accept_the_documented_headers_and_the_tools_own_columns(tmp_path):
    # --fext-csv takes the documented time_s,f_n and the f_ext_n column `simulate --out` writes
    for head in ("f_n", "f_ext_n"):
        p = _csv(tmp_path, f"{head}.csv", f"time_s,{head}\n0,10\n0.5,10\n1,10\n")
        res = runner.invoke(app, ["simulate", "ww-uni", "--fext-csv", p, "--json"])
        assert res.exit_code == 0, res.stderr
        assert round(json.loads(res.stdout)["final"]["x0_m"], 5) == 0.038
    p = _csv(tmp_path, "p.csv", "time_s,p_n\n-0.1,50\n2,50\n")  # beyond the run at both ends
    assert runner.invoke(app, ["simulate", "ww-uni", "--p-csv", p]).exit_code == 0
    # a two-column file may name its value generically, as the docs once wrote it
    p = _csv(tmp_path, "v.csv", "time_s,value\n0,50\n1,50\n")
    assert runner.invoke(app, ["simulate", "ww-uni", "--p-csv", p]).exit_code == 0


def test_a_trajectory_that_simulate_wrote_drives_the_inverse_problems(tmp_path):
    """`simulate --out` writes every column: its time_s and x_m (or f_ext_n, excitation) are taken
    by name, and problem 1 finds the 50 N back from the paper case's motion."""
    traj = tmp_path / "traj.csv"
    assert runner.invoke(app, ["simulate", "ww-uni", "--out", str(traj)]).exit_code == 0
    res = runner.invoke(app, ["simulate", "ww-uni", "--problem", "1", "--x-csv", str(traj), "--json"])
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["final"]["p_n"] == pytest.approx(50.0, abs=0.05)
    res = runner.invoke(app, ["simulate", "ww-uni", "--fext-csv", str(traj), "--json"])
    assert res.exit_code == 0, res.stderr
    tt = tmp_path / "thelen.csv"
    assert runner.invoke(app, ["simulate", "thelen", "--excitation", "0.3", "--out", str(tt)]).exit_code == 0
    res = runner.invoke(app, ["simulate", "thelen", "--excitation-csv", str(tt), "--json"])
    assert res.exit_code == 0, res.stderr


@pytest.mark.parametrize("args,needle", [
    (["--p-csv", "P", "--p", "30"], "give `--p` or `--p-csv`, not both"),
    (["--fext-csv", "F", "--fext", "3"], "give `--fext` or `--fext-csv`, not both"),
])
def test_a_step_and_a_series_of_the_same_load_conflict(tmp_path, args, needle):
    files = {"P": _csv(tmp_path, "p.csv", "time_s,p_n\n0,50\n1,50\n"),
             "F": _csv(tmp_path, "f.csv", "time_s,f_n\n0,10\n1,10\n")}
    line = error_line(runner.invoke(app, ["simulate", "ww-uni"] + [files.get(a, a) for a in args]))
    assert needle in line


def test_excitation_step_and_series_conflict(tmp_path):
    u = _csv(tmp_path, "u.csv", "time_s,u\n0,0.05\n1,0.3\n")
    line = error_line(runner.invoke(app, ["simulate", "thelen", "--excitation-csv", u, "--excitation", "0.3"]))
    assert "give `--excitation` or `--excitation-csv`, not both" in line


@pytest.mark.parametrize("text", ["10,", ",10", "10,,20", ""])
def test_alpha0_with_an_empty_part_names_the_option(text):
    line = error_line(runner.invoke(app, ["simulate", "ww-bi", "--alpha0", text]))
    assert line == f"error: `--alpha0` must be DEG or A,B in degrees, got {text!r}"


@pytest.mark.parametrize("args,needle", [
    (["ww-uni", "--p", "-50"], "internal force P is negative from t = 0 s (-50 N)"),
    (["ww-uni", "--fext", "1000"], "stiffness F_ext / (x0 cos(alpha_p)) is negative from t = 0.005 s"),
    (["thelen", "--fext", "1e5"], "tendon strain reaches 4.1 (from t = 0 s): beyond FmaxTendonStrain = 0.04"),
])
def test_impossible_results_carry_a_warning(args, needle):
    res = runner.invoke(app, ["simulate", *args, "--json"])
    assert res.exit_code == 0, res.stderr
    assert any(w.startswith(needle) for w in json.loads(res.stdout)["warnings"])
    assert f"warning: {needle}" in res.stderr


def test_a_negative_p_is_warned_naming_the_option_it_came_from(tmp_path):
    res = runner.invoke(app, ["simulate", "ww-uni", "--p", "-50", "--json"])
    (w,) = [w for w in json.loads(res.stdout)["warnings"] if w.startswith("internal force P")]
    assert w.endswith("give a `--p` of 0 or more") and w in res.stderr  # the library's `p_n`
    pcsv = tmp_path / "p.csv"
    pcsv.write_text("time_s,p_n\n0,-50\n1,-50\n")
    res = runner.invoke(app, ["simulate", "ww-uni", "--p-csv", str(pcsv)])
    assert res.exit_code == 0, res.stderr
    assert "give a `--p-csv` of 0 or more" in res.stderr


@pytest.mark.parametrize("problem, extra, option", [
    ("1", ["--p", "30"], "--p"),
    ("1", ["--excitation", "0.2"], "--excitation"),
    ("2", ["--fext", "5"], "--fext"),
])
def test_an_input_that_the_problem_finds_is_refused(tmp_path, problem, extra, option):
    """Problem 1 finds P (thelen: the excitation) and problem 2 finds F_ext from the motion: a value
    given for it would be dropped without a word."""
    xcsv = tmp_path / "x.csv"
    xcsv.write_text("time_s,x_m\n0,0\n1,0.04\n")
    model = "thelen" if option == "--excitation" else "ww-uni"
    res = runner.invoke(app, ["simulate", model, "--problem", problem, "--x-csv", str(xcsv), *extra])
    assert res.exit_code == 2
    assert error_line(res).startswith(f"error: `{option}` is what problem {problem} finds")


def test_compare_refuses_p_for_thelen(tmp_path):
    res = runner.invoke(app, ["compare", str(tmp_path / "none.avi"), "--model", "thelen", "--p", "30",
                              "--out", str(tmp_path / "c.csv")])
    assert res.exit_code == 2
    assert "--p" in error_line(res) and "thelen is driven by --excitation" in error_line(res)


def test_a_trajectory_file_keeps_the_runs_warnings(tmp_path):
    # --out's summary held status, message and final, but not the warnings --json prints
    out = tmp_path / "hz.json"
    res = runner.invoke(app, ["simulate", "hill-zajac", "--out", str(out)])
    assert res.exit_code == 0, res.stderr
    summary = json.loads(out.read_text())["summary"]
    assert any(w.startswith("eq. (8)") for w in summary["warnings"])
    assert len(summary["warnings"]) == res.stderr.count("warning: ")


def test_a_bz_start_beyond_where_its_run_stops_is_refused():
    # --alpha0 89.5 stopped at once, "reached 89.4 deg", while the pennation fell away from it
    res = runner.invoke(app, ["simulate", "bz-uni", "--alpha0", "89.5"])
    assert res.exit_code == 2
    assert error_line(res).startswith("error: `--alpha0` must be below 89.43 deg")
    ok = runner.invoke(app, ["simulate", "bz-uni", "--alpha0", "89.3", "--json"])
    assert ok.exit_code == 0 and json.loads(ok.stdout)["status"] == "ok"
