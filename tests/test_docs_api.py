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
    needle = "DESIGN" + ".md"  # the shared file, by any path: docs/design.md stands in for it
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


def _sections(doc: str) -> set[str]:
    """The numpydoc section titles of a docstring (``Parameters``, ``Returns``, ...)."""
    return set(re.findall(r"^(\w+(?: \w+)?)\n-{3,}$", doc, flags=re.M))


def test_the_package_api_has_numpydoc_docstrings():
    """Every public function of `pennaview` documents Parameters, Returns and Examples; every
    class its Attributes or Parameters (an enum or the tunables' dataclass: Examples)."""
    import inspect

    import pennaview as pv

    lacking = []
    for name in pv.__all__:
        obj = getattr(pv, name)
        doc = inspect.getdoc(obj) or ""
        if inspect.isfunction(obj):
            want = {"Returns", "Examples"} | ({"Parameters"} if inspect.signature(obj).parameters else set())
            if not want <= _sections(doc):
                lacking.append(f"{name}: {sorted(want - _sections(doc))}")
        elif inspect.isclass(obj) and not _sections(doc) & {"Attributes", "Parameters", "Examples"}:
            lacking.append(f"{name}: no Attributes/Parameters")
    assert not lacking


def _returns_a_value(func) -> bool:
    """Whether ``func`` gives its caller something: by its return annotation, else by its code
    (a ``return`` with a value, or ``yield``, in its own body)."""
    import ast
    import inspect
    import textwrap

    func = inspect.unwrap(func)
    annotation = inspect.signature(func).return_annotation
    if annotation in (None, "None"):
        return False
    if annotation is not inspect.Signature.empty:
        return True
    tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    body = tree.body[0]

    def walk(node):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
                continue  # a nested function's returns are not this one's
            yield child
            yield from walk(child)

    return any(isinstance(n, (ast.Yield, ast.YieldFrom))
               or (isinstance(n, ast.Return) and n.value is not None
                   and not (isinstance(n.value, ast.Constant) and n.value.value is None))
               for n in walk(body))


def _function_lacks(func, *, method: bool = False) -> list[str]:
    import inspect

    doc = inspect.getdoc(func) or ""
    if not doc.strip():
        return ["a docstring"]
    have = _sections(doc)
    missing = []
    params = [p for p in inspect.signature(func).parameters if not (method and p in ("self", "cls"))]
    if params and "Parameters" not in have:
        missing.append("Parameters")
    if _returns_a_value(func) and not have & {"Returns", "Yields"}:
        missing.append("Returns/Yields")
    return missing


def test_every_submodule_api_has_numpydoc_docstrings():
    """Every name in a submodule's ``__all__`` has a numpydoc docstring: a function its
    Parameters (when it takes any) and Returns or Yields (unless it returns None), a class its
    Attributes or Parameters (a protocol: its Methods), and each public method of a class a
    docstring with the same sections (a property: a docstring)."""
    import importlib
    import inspect
    import pkgutil

    import pennaview

    names = [m.name for m in pkgutil.walk_packages(pennaview.__path__, "pennaview.")
             if m.name != "pennaview.__main__"]  # __main__ runs the CLI
    assert len(names) > 60
    lacking, seen, checked = [], set(), 0
    for module_name in names:
        module = importlib.import_module(module_name)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)) or id(obj) in seen:
                continue  # constants carry no docstring of their own
            seen.add(id(obj))
            where = f"{obj.__module__}.{obj.__qualname__}"
            checked += 1
            if inspect.isfunction(obj):
                if missing := _function_lacks(obj):
                    lacking.append(f"{where}: {', '.join(missing)}")
                continue
            want = {"Methods"} if getattr(obj, "_is_protocol", False) else {"Attributes", "Parameters"}
            # a base class that holds nothing (no fields, object's constructor) has nothing to list
            holds_nothing = obj.__init__ is object.__init__ and not getattr(obj, "__dataclass_fields__", None)
            if not holds_nothing and not _sections(inspect.getdoc(obj) or "") & want:
                lacking.append(f"{where}: {' or '.join(sorted(want))}")
            for attr, value in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if isinstance(value, property):
                    if not (inspect.getdoc(value) or "").strip():
                        lacking.append(f"{where}.{attr}: a docstring")
                    continue
                func = value.__func__ if isinstance(value, (classmethod, staticmethod)) else value
                if inspect.isfunction(func) and (missing := _function_lacks(func, method=True)):
                    lacking.append(f"{where}.{attr}: {', '.join(missing)}")
    assert checked > 200
    assert not lacking, "\n".join(lacking)
