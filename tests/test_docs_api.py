"""docs/api.md's worked example runs as written, and the docs stand alone (docs/design.md)."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_api_md_code_runs(tmp_path, monkeypatch, capsys):
    text = (REPO / "docs" / "api.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 5
    (tmp_path / "sample_images").symlink_to(REPO / "sample_images")
    monkeypatch.chdir(tmp_path)  # files the example writes land here
    scope: dict = {"__name__": "api_md"}
    for i, code in enumerate(blocks):
        exec(compile(code, f"docs/api.md block {i + 1}", "exec"), scope)
    assert (tmp_path / "angles.xlsx").is_file()
    assert "16.92" in capsys.readouterr().out


def test_public_api_names_exist():
    import pennaview as pv

    for name in ("load_image", "measure", "analyse_cine", "simulate", "compare", "from_image",
                 "measure_series", "write_table", "run_batch", "Image", "Roi"):
        assert name in pv.__all__ and callable(getattr(pv, name)), name


def test_no_reference_to_the_shared_design_file():
    files = [REPO / "README.md", *REPO.glob("docs/*.md"), *REPO.glob("pennaview/**/*.py"),
             *REPO.glob("scripts/*.py"), *REPO.glob("tests/*.py")]
    needle = "../shared/" + "DESIGN.md"
    assert not [str(f.relative_to(REPO)) for f in files if needle in f.read_text(encoding="utf-8")]
    assert (REPO / "docs" / "design.md").is_file()
