"""Writers that survive a crash: whole-or-absent files, appended lines that reach the disk."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np


def fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, data: bytes) -> None:
    """Temporary file, fsync, rename, fsync the directory: the file is whole or absent."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fsync_dir(path.parent)


def append_durable(path: Path, data: bytes, fsync: bool = True) -> None:
    """One write of whole lines, then fsync."""
    with open(path, "ab") as f:
        f.write(data)
        f.flush()
        if fsync:
            os.fsync(f.fileno())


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
