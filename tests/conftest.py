"""Shared fixtures: where the real data lives, and a CLI runner."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
LABELLED = SHARED_DATA / "us-labelled"
MASKS = SHARED_DATA / "us-masks"


def _data_set(folder: Path) -> Path:
    """A data set of ``../shared/data``; the test is skipped when it is not beside the repository."""
    if not (folder / "labels.csv").is_file():
        pytest.skip(f"../shared/data/{folder.name} is not beside the repository")
    return folder


@pytest.fixture(scope="session")
def labelled_dir() -> Path:
    """``../shared/data/us-labelled``: three observers' labels."""
    return _data_set(LABELLED)


@pytest.fixture(scope="session")
def masks_dir() -> Path:
    """``../shared/data/us-masks``: labels from hand-drawn masks."""
    return _data_set(MASKS)
