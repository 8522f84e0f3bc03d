"""Record folders: safe names, creation that a crash cannot leave half done, fresh sub-folders."""

from __future__ import annotations

import os
import re
from pathlib import Path

from robopatient.records.durable import fsync_dir, write_atomic

STAGING_PREFIX = ".creating-"  # a folder being created (renamed into place when whole)


def safe_name(text: str) -> str:
    """A file-name part of an id; never starting with '.' (a hidden folder would be skipped by
    listings) nor '-' (read as an option)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).lstrip("._-").rstrip("_") or "participant"


def create_folder(data_dir: str | Path, base: str, files: dict[str, bytes], dirs: tuple[str, ...] = ()) -> Path:
    """A new folder `<data_dir>/<base>` (or `<base>-2`, ...) holding `files`, all fsync'd.

    Built under a hidden name and renamed when complete: a crash while creating leaves no half
    folder to resume or list."""
    data_dir = Path(data_dir)
    data_dir.mkdir(parents=True, exist_ok=True)
    staging = data_dir / f"{STAGING_PREFIX}{base}-{os.getpid()}"
    staging.mkdir()
    for d in dirs:
        (staging / d).mkdir()
    for name, data in files.items():
        write_atomic(staging / name, data)
    folder, n = data_dir / base, 1
    while True:
        try:
            os.rename(staging, folder)  # fails if folder exists and is not empty
            break
        except OSError:
            if not folder.exists():
                raise
            n += 1  # two folders in one second: never share one
            folder = data_dir / f"{base}-{n}"
    fsync_dir(data_dir)
    return folder


def fresh_dir(path: Path) -> Path:
    """A new folder at path (or path-2, -3...): files moved there never overwrite earlier ones."""
    candidate, n = path, 1
    while candidate.exists():
        n += 1
        candidate = path.with_name(f"{path.name}-{n}")
    candidate.mkdir(parents=True)
    return candidate
