"""Shared fixtures: where the real data lives, and a CLI runner."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
LABELLED = SHARED_DATA / "us-labelled"


@pytest.fixture(scope="session")
def labelled_dir() -> Path:
    """``../shared/data/us-labelled``; the test is skipped when it is not beside the repository."""
    if not (LABELLED / "labels.csv").is_file():
        pytest.skip("../shared/data/us-labelled is not beside the repository")
    return LABELLED
