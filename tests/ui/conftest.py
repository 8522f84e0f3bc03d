"""Offscreen Qt for every UI test (set before anything imports Qt), the screenshot folder and
pixel helpers (fixture `px`: with --import-mode=importlib test modules cannot import a helper module)."""

from __future__ import annotations

import os

os.environ["QT_QPA_PLATFORM"] = "offscreen"

import types  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402


def image_array(img) -> np.ndarray:
    """A QImage (or QPixmap) as an (h, w, 4) uint8 array (B, G, R, A)."""
    from PySide6.QtGui import QImage, QPixmap
    if isinstance(img, QPixmap):
        img = img.toImage()
    img = img.convertToFormat(QImage.Format_ARGB32)
    ptr = img.constBits()
    arr = np.frombuffer(ptr, dtype=np.uint8, count=img.sizeInBytes())
    return arr.reshape(img.height(), img.bytesPerLine() // 4, 4)[:, :img.width()].copy()


def distinct_colours(arr: np.ndarray) -> int:
    return len(np.unique(arr.reshape(-1, 4)[::7], axis=0))


def changed_fraction(a: np.ndarray, b: np.ndarray, tol: int = 24) -> float:
    """Fraction of pixels whose colour differs by more than `tol` in any channel."""
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=2) > tol).mean())


@pytest.fixture(scope="session")
def screenshots(test_output):
    folder = test_output / "ui"
    folder.mkdir(exist_ok=True)
    return folder


@pytest.fixture(scope="session")
def px():
    return types.SimpleNamespace(image_array=image_array, distinct_colours=distinct_colours,
                                 changed_fraction=changed_fraction)
