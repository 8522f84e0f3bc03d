"""The error of a record that cannot be used as it is."""

from __future__ import annotations

from pathlib import Path


class RecordError(ValueError):
    """A file or folder that cannot be used as it is; the message names the file (and line)."""

    def __init__(self, path: str | Path, message: str):
        self.path = Path(path)
        super().__init__(f"{path}: {message}")
