"""The root of every error meant for the user.

A `RobopatientError` says what is wrong with something the user gave or the program found (a
file, a folder, a setting) and names it; a command turns it into one line and exit status 2
(`robopatient.cli.main`). Any other exception is a bug in the program: exit status 1, "internal
error", and the traceback written to a file.

It derives from ValueError so that code written before this root (which catches ValueError
around a parser) keeps working; commands catch RobopatientError, never plain ValueError.
"""

from __future__ import annotations

from pathlib import Path


class RobopatientError(ValueError):
    """An error for the user; `path` (and `where`: a key or line) name what it is about, if anything."""

    path: Path | None = None
    where: str | None = None

    def detail(self) -> str:
        """The message without the path it starts with."""
        text = str(self)
        prefix = f"{self.path}: " if self.path is not None else ""
        return text[len(prefix):] if prefix and text.startswith(prefix) else text


class InputError(RobopatientError):
    """A file or folder that cannot be used as it is (not a regular file, too big, not UTF-8,
    not valid JSON/TOML, nested too deep, a link where none may be, cannot be written)."""

    def __init__(self, path: str | Path, message: str, where: str | None = None):
        self.path, self.where, self.message = Path(path), where, message
        super().__init__(f"{path}{f' ({where})' if where else ''}: {message}")

    def detail(self) -> str:
        return f"{self.where}: {self.message}" if self.where else self.message
