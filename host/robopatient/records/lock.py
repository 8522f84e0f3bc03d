"""One writer per folder: an OS lock held while a process writes a folder (a session, say).

A `FolderLock` names the file every folder of its kind has (a session folder's session.json).
`acquire(folder)` takes an OS lock on that file (fcntl.flock on POSIX, a byte lock far past the
end of the file on Windows, so readers are never blocked) and writes who holds it to
`<stem>.owner.json`; a second taker, in this or another process, gets `FolderInUse` naming the
holder. `release(folder)` gives it back and removes the owner file.

Hand-written rather than `filelock`: that library locks a file of its own, which would add a
file to folders that a refused resume must leave exactly as they were; and an OS lock never goes
stale - the kernel drops it with a killed holder.
"""

from __future__ import annotations

import os
import platform
import sys
import threading
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import IO

from robopatient import files
from robopatient.errors import InputError, RobopatientError

_WINDOWS_OFFSET = 1 << 40  # Windows locks byte ranges; this one holds no data

_held: dict[Path, IO[bytes]] = {}
_guard = threading.Lock()


def holder(owner: dict) -> str:
    """Who holds a lock, from its owner record, for a refusal."""
    if not owner:
        return "another process"
    return (f"process {owner.get('pid', '?')} on {owner.get('host', '?')} "
            f"({owner.get('command', '?')}, since {owner.get('since', '?')})")


def owner_record() -> dict:
    """This process as a lock's owner: pid, host, command line, since when."""
    command = " ".join(["robopatient", *sys.argv[1:]]) if sys.argv[1:] else "python"
    return {"pid": os.getpid(), "host": platform.node(), "command": command,
            "since": datetime.now().isoformat(timespec="seconds")}


class FolderInUse(RobopatientError, RuntimeError):
    """The folder is open in another process (or another engine of this one)."""

    def __init__(self, folder: Path, owner: dict, what: str = "record"):
        self.folder, self.owner = folder, owner
        super().__init__(f"{folder}: {what} folder in use by {holder(owner)}; wait for it to end or stop it "
                         f"(only one program may write a {what} at a time)")


def try_lock(f: IO[bytes]) -> bool:
    """Take the OS lock on the open file `f` without waiting; False when another holds it."""
    try:
        if os.name == "nt":
            import msvcrt
            f.seek(_WINDOWS_OFFSET)
            msvcrt.locking(f.fileno(), msvcrt.LK_NBLCK, 1)  # type: ignore[attr-defined]  # Windows only
        else:
            import fcntl
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except OSError:
        return False


@dataclass(frozen=True)
class FolderLock:
    """The lock of one kind of folder: `locked` is the file each such folder has, `what` names what
    the folder holds in a refusal ("session": "session folder in use by ...")."""

    locked: str
    what: str = "record"

    @property
    def owner(self) -> str:
        """The file in the folder that says who holds the lock."""
        return f"{Path(self.locked).stem}.owner.json"

    def _owner_of(self, folder: Path) -> dict:
        try:
            owner = files.read_json(folder / self.owner, "owner", no_follow=True)
            return owner if isinstance(owner, dict) else {}
        except InputError:
            return {}

    def acquire(self, folder: str | Path) -> None:
        """Take the folder's lock, or raise FolderInUse naming who holds it."""
        folder = Path(folder).resolve()
        with _guard:
            if folder in _held:
                raise FolderInUse(folder, self._owner_of(folder), self.what)
            f = os.fdopen(files.open_regular(folder / self.locked, os.O_RDONLY), "rb")  # held for the life of the lock
            if not try_lock(f):
                f.close()
                raise FolderInUse(folder, self._owner_of(folder), self.what)
            _held[folder] = f
        # replaced, never written through: a planted link there must not overwrite a file elsewhere
        files.write_atomic(folder / self.owner, (files.to_json(owner_record()) + "\n").encode("utf-8"))

    def release(self, folder: str | Path) -> None:
        """Give the folder's lock back (no-op if this process does not hold it)."""
        folder = Path(folder).resolve()
        with _guard:
            f = _held.pop(folder, None)
            if f is None:
                return
            (folder / self.owner).unlink(missing_ok=True)
            f.close()  # closing the descriptor drops the OS lock
