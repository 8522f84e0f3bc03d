"""Writers that survive a crash: whole-or-absent files, appended lines that reach the disk.

Neither follows a link at the file it writes (robopatient.files): a session or exam folder may
be handed over with links planted in it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from robopatient import files
from robopatient.errors import InputError
from robopatient.records.errors import gated

fsync_dir = files.fsync_dir
# Temporary file (created exclusively), fsync, rename, fsync the directory: the file is whole or
# absent; a link at the path is replaced, never written through.
write_atomic = files.write_atomic


def append_durable(path: Path, data: bytes, fsync: bool = True) -> None:
    """One write of whole lines to a regular file (never through a link), then fsync."""
    try:
        files.append(path, data, fsync)
    except InputError as exc:
        raise gated(exc) from exc


def json_default(o: Any) -> Any:
    """`json.dumps(default=...)` for what records hold besides plain JSON: numpy, paths, enums."""
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    if hasattr(o, "value"):  # enums
        return o.value
    raise TypeError(f"cannot write {type(o).__name__} to JSON")
