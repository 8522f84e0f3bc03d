"""One kiosk per data folder: a lock on `<data folder>/kiosk.lock` held while a kiosk runs.

Two kiosks on one folder would both recover, number and write the same folders. The lock is an
OS lock (records.lock's, which the kernel drops with a killed holder, so it never goes stale);
the file says who holds it, for the refusal a second kiosk prints.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import IO

from robopatient import files
from robopatient.errors import InputError
from robopatient.records.lock import holder, owner_record, try_lock

LOCK_FILE = "kiosk.lock"


class KioskRunning(OSError):
    """Another kiosk holds the data folder; the message names it and what to do."""

    def __init__(self, folder: Path, owner: dict):
        super().__init__(f"{folder}: another kiosk is running on this data folder: {holder(owner)}; stop it first "
                         "(its quit chord, or systemctl --user stop robopatient-kiosk), or give another --data-dir")


class InstanceLock:
    """`with InstanceLock(folder):` - or acquire() / release()."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder).resolve()
        self._file: IO[bytes] | None = None

    def acquire(self) -> InstanceLock:
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / LOCK_FILE
        # never through a link, never truncating the holder's: a planted kiosk.lock link must not
        # make the kiosk overwrite a file elsewhere
        f = os.fdopen(files.open_regular(path), "r+b")
        if not try_lock(f):
            f.close()
            try:
                owner = files.read_json(path, "owner", no_follow=True)
            except InputError:  # empty (being written) or damaged: the refusal names no holder
                owner = {}
            raise KioskRunning(self.folder, owner if isinstance(owner, dict) else {})
        f.truncate(0)
        f.write((files.to_json(owner_record()) + "\n").encode())
        f.flush()
        self._file = f
        return self

    def release(self) -> None:
        if self._file is not None:
            self._file.truncate(0)
            self._file.close()  # closing the descriptor drops the OS lock
            self._file = None

    def __enter__(self) -> InstanceLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
