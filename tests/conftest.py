"""Shared test fixtures: repository paths and the optional ../shared reference data."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
sys.path.insert(0, str(REPO / "python"))


@pytest.fixture(scope="session")
def repo() -> Path:
    """Return the repository root."""
    return REPO


@pytest.fixture(scope="session")
def shared() -> Path:
    """Return <repo>/../shared, or skip the test if it is absent (a user's clone)."""
    if not SHARED.is_dir():
        pytest.skip("reference material ../shared not available")
    return SHARED
