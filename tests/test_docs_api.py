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


def test_every_option_the_readme_shows_exists():
    """Each `pennaview CMD ... --option` line of the README names options CMD really has
    (the README once named an `angle --no-psf-compensation` that only a script had)."""
    from typer.testing import CliRunner

    from pennaview.cli import app

    runner = CliRunner()
    helps: dict[str, str] = {}
    missing, seen = [], set()
    for line in (REPO / "README.md").read_text(encoding="utf-8").splitlines():
        m = re.match(r"^\s{4}(?:\$ )?pennaview ([a-z0-9]+)\b(.*)$", line)
        if not m:
            continue
        cmd, rest = m.group(1), m.group(2).split("#")[0]
        if cmd not in helps:
            res = runner.invoke(app, [cmd, "-h"], terminal_width=200)
            assert res.exit_code == 0, (cmd, res.stdout)
            helps[cmd] = res.stdout
        for opt in re.findall(r"(?<![\w-])--?[a-z][a-z0-9-]*", rest):
            seen.add((cmd, opt))
            if opt not in helps[cmd]:
                missing.append(f"{cmd} {opt}")
    assert not missing
    assert {"angle", "cine", "compare", "simulate", "batch"} <= set(helps) and len(seen) > 40


def test_the_package_api_has_numpydoc_docstrings():
    """Every public function of `pennaview` documents Parameters, Returns and Examples; every
    class its Attributes or Parameters (an enum or the tunables' dataclass: Examples)."""
    import inspect

    import pennaview as pv

    def sections(doc: str) -> set[str]:
        return set(re.findall(r"^(\w+(?: \w+)?)\n-{3,}$", doc, flags=re.M))

    lacking = []
    for name in pv.__all__:
        obj = getattr(pv, name)
        doc = inspect.getdoc(obj) or ""
        if inspect.isfunction(obj):
            want = {"Returns", "Examples"} | ({"Parameters"} if inspect.signature(obj).parameters else set())
            if not want <= sections(doc):
                lacking.append(f"{name}: {sorted(want - sections(doc))}")
        elif inspect.isclass(obj) and not sections(doc) & {"Attributes", "Parameters", "Examples"}:
            lacking.append(f"{name}: no Attributes/Parameters")
    assert not lacking
