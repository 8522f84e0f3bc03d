"""Helpers for the source tests (the `emulator` fixture lives in tests/conftest.py)."""

from __future__ import annotations

import time

import pytest


@pytest.fixture
def drain():
    def drain(source, seconds: float) -> list:
        """Read every block for `seconds` of wall time."""
        blocks, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            b = source.read(timeout=0.05)
            if b is not None:
                blocks.append(b)
        return blocks
    return drain
