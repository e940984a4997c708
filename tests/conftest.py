"""Shared test fixtures: repository paths and the optional ../shared reference data."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

try:  # hypothesis is a test extra; without it only the fuzz tests are skipped (importorskip)
    from hypothesis import HealthCheck, settings
except ImportError:  # pragma: no cover - exercised only where the extra is not installed
    HealthCheck = settings = None  # type: ignore[assignment,misc]

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
sys.path.insert(0, str(REPO / "python"))

# Property-based (fuzz) tests share two profiles. "default" is seeded (derandomize) and small so
# CI stays fast; "long" runs thousands of cases for a deliberate hunt: HYPOTHESIS_PROFILE=long.
# Deadlines are off: a case's time depends on the shared machine's load; speed is judged by counts.
# No example database (no .hypothesis/ folder in the work tree): a failure prints how to
# reproduce it (the seeded default reproduces by itself; the long profile prints a blob).
if settings is not None:
    settings.register_profile(
        "default",
        derandomize=True,
        max_examples=60,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow],
    )
    settings.register_profile(
        "long",
        derandomize=False,  # a fresh hunt each run; a failure prints its reproduce blob
        print_blob=True,
        max_examples=3000,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow],
    )
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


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
