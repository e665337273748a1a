"""The batch's building blocks: result names, input expansion, statistics, provenance records."""

from __future__ import annotations

import json
import math
import os
import statistics
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pennaview.batch import assign_names, expand_inputs, safe_stem, summarise_frames
from pennaview.batch.jobs import Params
from pennaview.batch.record import (
    cine_record_path,
    cine_result_path,
    read_up_to_date_record,
    sha256_file,
    sha256_input,
)
from pennaview.batch.stats import STAT_COLUMNS


# -- names ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "given_name, expected",
    [
        ("../x.png", "x"),
        ("a b.png", "a_b"),
        ("müscle 1.avi", "müscle_1"),
        ("..", "input"),
        ("-rf .png", "rf"),
        ("loop.v2.avi", "loop_v2"),
        ("scan.nii.gz", "scan"),
        ("a\nb\tc.png", "a_b_c"),
        ("C:\\evil\\..\\x.png", "C_evil_x"),
    ],
)
def test_safe_stem_examples(given_name, expected):
    assert safe_stem(given_name) == expected


def test_unicode_is_normalised_so_equal_looking_names_collide():
    decomposed, composed = "mu\u0308scle.png", "m\u00fcscle.png"
    assert safe_stem(decomposed) == safe_stem(composed) == "m\u00fcscle"


@settings(max_examples=300, deadline=None)
@given(st.text(min_size=0, max_size=300))
def test_any_name_stays_inside_the_output_folder(text):
    out = Path("/tmp/pennaview-out")
    name = safe_stem(text)
    assert name and "/" not in name and "\\" not in name and "." not in name
    assert not name.startswith(("-", "_"))
    assert len(name.encode()) <= 120
    for suffix in (".json", ".csv", ".provenance.json"):
        target = Path(os.path.normpath(out / f"{name}{suffix}"))
        assert target.parent == out


def test_equal_names_from_different_folders_get_distinct_stable_names(tmp_path):
    a, b, c = tmp_path / "one" / "loop.avi", tmp_path / "two" / "loop.avi", tmp_path / "x.png"
    names = assign_names([a, b, c])
    assert names[2] == "x"
    assert names[0] != names[1] and all(n.startswith("loop-") for n in names[:2])
    assert assign_names([a, b, c]) == names  # deterministic
    assert assign_names([b, a, c]) == [names[1], names[0], "x"]  # tied to the path, not order


def test_names_differing_only_in_case_or_suffix_collide(tmp_path):
    names = assign_names([tmp_path / "Loop.avi", tmp_path / "loop.dcm", tmp_path / "LOOP.png"])
    assert len({n.casefold() for n in names}) == 3


def test_reserved_name_summary_is_never_used_bare(tmp_path):
    (name,) = assign_names([tmp_path / "summary.png"])
    assert name.startswith("summary-") and name != "summary"


def test_a_hashed_name_never_equals_another_inputs_natural_name(tmp_path):
    a, b = tmp_path / "p" / "x.png", tmp_path / "q" / "x.png"
    hashed = assign_names([a, b])
    # an input whose own name is the first hashed name
    c = tmp_path / f"{hashed[0]}.png"
    names = assign_names([a, b, c])
    assert len({n.casefold() for n in names}) == 3


# -- inputs ----------------------------------------------------------------------------------


def _touch(p: Path) -> Path:
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_bytes(b"x")
    return p


def test_expand_folders_patterns_and_literal_names(tmp_path):
    d = tmp_path / "data"
    a = _touch(d / "b" / "loop.avi")
    b = _touch(d / "a.png")
    _touch(d / "notes.txt")
    _touch(d / ".hidden.png")
    _touch(d / ".cache" / "c.png")
    lit = _touch(tmp_path / "[1].png")  # glob characters in a real name
    out = d / "out"
    _touch(out / "old.png")  # the output folder is never an input
    got = expand_inputs([d, str(tmp_path / "*.png"), lit, b], exclude=[out])
    assert got == [b, a, lit]
    assert expand_inputs([str(d / "**" / "*.avi")]) == [a]


def test_expanded_inputs_come_in_natural_order(tmp_path):
    """As a folder of frames is read: frame_2 before frame_10, in folders and in patterns."""
    files = [_touch(tmp_path / "d" / f"frame_{k}.png") for k in (1, 2, 10)]
    assert expand_inputs([tmp_path / "d"]) == files
    assert expand_inputs([str(tmp_path / "d" / "frame_*.png")]) == files


def test_expand_frame_folders(tmp_path):
    f1 = tmp_path / "loop1"
    _touch(f1 / "f1.png")
    _touch(f1 / "f2.png")
    assert expand_inputs([f1], frame_folders=True) == [f1]


@pytest.mark.parametrize("bad", ["missing.png", "nomatch*.avi"])
def test_expand_rejects_missing_inputs(tmp_path, bad):
    with pytest.raises(ValueError, match="INPUTS"):
        expand_inputs([str(tmp_path / bad)])


def test_expand_rejects_an_empty_folder(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"holds no image.*\(give `frame_folders` to read a folder of frames"):
        expand_inputs([tmp_path / "empty"])


# -- statistics ------------------------------------------------------------------------------


def test_summary_statistics_match_an_independent_computation():
    rows = [
        {"fascicle_angle_deg": "20.5", "pennation_angle_deg": "18.0", "thickness_px": "101",
         "fascicle_length_px": "300", "thickness_mm": "", "warning": ""},
        {"fascicle_angle_deg": "21.5", "pennation_angle_deg": "19.5", "thickness_px": "99",
         "fascicle_length_px": "310", "thickness_mm": "", "warning": "low quality"},
        {"fascicle_angle_deg": "", "pennation_angle_deg": "", "thickness_px": "100",
         "fascicle_length_px": "", "warning": "frame 2: unreadable; low quality"},
        {"fascicle_angle_deg": "23.0", "pennation_angle_deg": "nan", "thickness_px": "98",
         "fascicle_length_px": "320", "warning": ""},
    ]
    s = summarise_frames(rows, warning_key="warning")
    assert (s.frames, s.unmeasured_frames) == (4, 2)
    fa = [20.5, 21.5, 23.0]
    assert s.stats["fascicle_angle_deg_mean"] == pytest.approx(statistics.mean(fa), abs=1e-4)
    assert s.stats["fascicle_angle_deg_sd"] == pytest.approx(statistics.stdev(fa), abs=1e-4)
    assert s.stats["pennation_angle_deg_mean"] == pytest.approx(18.75, abs=1e-4)
    assert s.stats["thickness_px_sd"] == pytest.approx(statistics.stdev([101, 99, 100, 98]), abs=1e-4)
    assert s.stats["thickness_mm_mean"] is None and s.stats["thickness_mm_sd"] is None
    assert s.warnings.startswith("low quality (2 frames)") and "frame 2: unreadable" in s.warnings
    assert set(s.stats) == set(STAT_COLUMNS)


def test_a_single_frame_has_a_mean_but_no_spread():
    s = summarise_frames([{"fascicle_angle_deg": 12.0, "warnings": ["w"]}])
    assert s.stats["fascicle_angle_deg_mean"] == 12.0 and s.stats["fascicle_angle_deg_sd"] is None
    assert s.unmeasured_frames == 1 and s.warnings == "w"


# -- provenance records ----------------------------------------------------------------------


def test_folder_hash_follows_its_frames(tmp_path):
    d = tmp_path / "frames"
    d.mkdir()
    (d / "f1.png").write_bytes(b"one")
    (d / "f2.png").write_bytes(b"two")
    h = sha256_input(d)
    (d / ".DS_Store").write_bytes(b"junk")
    assert sha256_input(d) == h
    (d / "f2.png").write_bytes(b"TWO")
    assert sha256_input(d) != h
    (d / "f2.png").write_bytes(b"two")
    assert sha256_input(d) == h
    (d / "f2.png").rename(d / "f3.png")
    assert sha256_input(d) != h


def test_file_hash_is_streamed_sha256(tmp_path):
    p = tmp_path / "big.bin"
    data = os.urandom(3 * (1 << 20) + 17)
    p.write_bytes(data)
    import hashlib

    assert sha256_file(p) == sha256_input(p) == hashlib.sha256(data).hexdigest()


def test_cine_record_is_up_to_date_only_when_everything_matches(tmp_path):
    params = Params(mm_per_px=0.1).to_dict()
    csv_path = cine_result_path(tmp_path, "loop")
    csv_path.write_text("frame,time_s\n0,0.0\n")
    rec = {
        "input_sha256": "abc",
        "params": params,
        "pennaview_version": "1.0",
        "kind": "cine",
        "result": "loop.csv",
        "result_sha256": sha256_file(csv_path),
        "summary": {"frames": 1, "unmeasured_frames": 0, "stats": {}, "warnings": ""},
    }
    cine_record_path(tmp_path, "loop").write_text(json.dumps(rec))
    ok = dict(input_sha256="abc", params=params, version="1.0")
    assert read_up_to_date_record(tmp_path, "loop", **ok)["result"] == "loop.csv"
    assert read_up_to_date_record(tmp_path, "loop", **{**ok, "input_sha256": "abd"}) is None
    assert read_up_to_date_record(tmp_path, "loop", **{**ok, "version": "1.1"}) is None
    other = Params(mm_per_px=0.2).to_dict()
    assert read_up_to_date_record(tmp_path, "loop", **{**ok, "params": other}) is None
    csv_path.write_text("frame,time_s\n0,0.5\n")  # a CSV the record does not describe
    assert read_up_to_date_record(tmp_path, "loop", **ok) is None
    csv_path.unlink()
    assert read_up_to_date_record(tmp_path, "loop", **ok) is None


def test_a_truncated_record_is_not_up_to_date(tmp_path):
    (tmp_path / "x.json").write_text('{"fascicle_angle_deg": 20.0, "provenance": {"input_sha')
    assert read_up_to_date_record(tmp_path, "x", input_sha256="a", params={}, version="1") is None


def test_params_reject_bad_values():
    with pytest.raises(ValueError, match="mm_per_px"):
        Params(mm_per_px=-1.0)
    with pytest.raises(ValueError, match="fps_hz"):
        Params(fps_hz=math.inf)


def test_a_loops_own_warnings_lead_its_summary_in_full():
    """The cine CSV appends the loop's warnings to its last row; the summary lists them first, in
    full (one holds "; " of its own), not behind "and N other warnings" nor counted as a frame's."""
    from pennaview.batch.stats import summarise_frames

    run = ["`--fps` 50 Hz ignored: the video records its own timing (30 Hz)",
           "most frames look otherwise; give `--rise` left if they do"]
    rows = [{"fascicle_angle_deg": "20", "warning": f"frame warning {k}"} for k in range(5)]
    rows[-1]["warning"] += "; " + "; ".join(run)
    s = summarise_frames(rows, warning_key="warning", run_warnings=run)
    assert s.warnings.startswith("; ".join(run) + "; frame warning")
    assert s.warnings.endswith("and 2 other warnings")
    assert summarise_frames(rows[:1], warning_key="warning").warnings == "frame warning 0"
