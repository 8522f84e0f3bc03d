"""Shared fixtures: where ../shared is, and a folder for test artefacts (plots, screenshots)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("ROBOPATIENT_SHARED", REPO.parent / "shared"))
TEST_OUTPUT = REPO / "test-output"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """../shared (read-only); tests that need the study data skip on a user's fresh clone."""
    if not (SHARED / "data").is_dir():
        pytest.skip(f"the shared study data is not at {SHARED} (set ROBOPATIENT_SHARED)")
    return SHARED


@pytest.fixture(scope="session")
def study_data(shared_dir: Path) -> Path:
    return shared_dir / "data" / "robopatient-ppo-2024"


@pytest.fixture(scope="session")
def participants_dir(shared_dir: Path) -> Path:
    return shared_dir / "data" / "participants"


@pytest.fixture(scope="session")
def test_output() -> Path:
    TEST_OUTPUT.mkdir(exist_ok=True)
    return TEST_OUTPUT
