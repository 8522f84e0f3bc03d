"""One writer per session folder: a lock held while a process runs or resumes the session.

`acquire(folder)` takes an OS lock on the folder's session.json (fcntl.flock on POSIX, a byte
lock far past the end of the file on Windows, so readers are never blocked) and writes who holds
it to `session.owner.json`; a second taker, in this or another process, gets `SessionInUse`
naming the holder. `release(folder)` gives it back and removes the owner file.

Hand-written rather than `filelock`: that library locks a file of its own, which would add a
file to folders that a refused resume must leave exactly as they were; and an OS lock never goes
stale - the kernel drops it with a killed holder.
"""

from __future__ import annotations

import os
import platform
import sys
import threading
from datetime import datetime
from pathlib import Path
from typing import IO

from robopatient import files
from robopatient.errors import InputError, RobopatientError

LOCKED = "session.json"  # every session folder has it (logs.META)
OWNER = "session.owner.json"
_WINDOWS_OFFSET = 1 << 40  # Windows locks byte ranges; this one holds no data

_held: dict[Path, IO[bytes]] = {}
_guard = threading.Lock()


class SessionInUse(RobopatientError, RuntimeError):
    """The session folder is open in another process (or another engine of this one)."""

    def __init__(self, folder: Path, owner: dict):
        self.folder, self.owner = folder, owner
        who = (f"process {owner.get('pid', '?')} on {owner.get('host', '?')} "
               f"({owner.get('command', '?')}, since {owner.get('since', '?')})") if owner else "another process"
        super().__init__(f"{folder}: session folder in use by {who}; wait for it to end or stop it "
                         "(only one program may write a session at a time)")


def _try_lock(f: IO[bytes]) -> bool:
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


def _owner_of(folder: Path) -> dict:
    try:
        owner = files.read_json(folder / OWNER, "owner", no_follow=True)
        return owner if isinstance(owner, dict) else {}
    except InputError:
        return {}


def acquire(folder: str | Path) -> None:
    """Take the folder's lock, or raise SessionInUse naming who holds it."""
    folder = Path(folder).resolve()
    with _guard:
        if folder in _held:
            raise SessionInUse(folder, _owner_of(folder))
        f = os.fdopen(files.open_regular(folder / LOCKED, os.O_RDONLY), "rb")  # held for the life of the lock
        if not _try_lock(f):
            f.close()
            raise SessionInUse(folder, _owner_of(folder))
        _held[folder] = f
    command = " ".join(["robopatient", *sys.argv[1:]]) if sys.argv[1:] else "python"
    owner = {"pid": os.getpid(), "host": platform.node(), "command": command,
             "since": datetime.now().isoformat(timespec="seconds")}
    # replaced, never written through: a planted link there must not overwrite a file elsewhere
    files.write_atomic(folder / OWNER, (files.to_json(owner) + "\n").encode("utf-8"))


def release(folder: str | Path) -> None:
    """Give the folder's lock back (no-op if this process does not hold it)."""
    folder = Path(folder).resolve()
    with _guard:
        f = _held.pop(folder, None)
        if f is None:
            return
        (folder / OWNER).unlink(missing_ok=True)
        f.close()  # closing the descriptor drops the OS lock
