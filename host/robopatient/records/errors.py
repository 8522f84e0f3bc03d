"""The error of a record that cannot be used as it is."""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

from robopatient.errors import InputError, RobopatientError


class RecordError(RobopatientError):
    """A file or folder that cannot be used as it is; the message names the file (and line)."""

    path: Path

    def __init__(self, path: str | Path, message: str):
        self.path = Path(path)
        super().__init__(f"{path}: {message}")


E = TypeVar("E", bound=RecordError)


def gated(exc: InputError, kind: type[E] = RecordError) -> E:  # type: ignore[assignment]
    """The input gate's error (robopatient.files) as a record's own: callers catch RecordError."""
    detail = exc.detail()
    return kind(exc.path or "", detail if detail.startswith("cannot") else f"cannot read: {detail}")
