"""``pennaview.io`` loads its readers on first use, so the CLI starts without them."""

from __future__ import annotations

import subprocess
import sys

import pytest

import pennaview.io as pio

HEAVY = ("cv2", "scipy", "pydicom", "tifffile", "nibabel")


def _modules_after(code: str) -> set[str]:
    # A fresh interpreter: this one has long since imported everything.
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print(' '.join(sys.modules))"],
        capture_output=True, text=True, check=True,
    )
    return set(out.stdout.split())


def test_cli_import_loads_no_reader_library():
    loaded = _modules_after("import pennaview.cli")
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))
    assert not {m for m in loaded if m.startswith("pennaview.io.")} - {"pennaview.io.atomic"}


def test_first_use_of_a_name_loads_its_reader():
    loaded = _modules_after("from pennaview.io import load_image")
    assert {"pennaview.io.reader", "pydicom", "tifffile"} <= loaded


def test_every_public_name_resolves_and_is_listed():
    for name in pio.__all__:
        value = getattr(pio, name)
        assert value is getattr(sys.modules[f"pennaview.io.{pio._HOME[name]}"], name)
    assert sorted(pio._HOME) == sorted(pio.__all__)
    assert set(pio.__all__) <= set(dir(pio))


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no_such_reader"):
        pio.no_such_reader  # noqa: B018
