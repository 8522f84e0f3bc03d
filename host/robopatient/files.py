"""The one gate for files from users and folders, and the writers that cannot be turned outward.

Every file the program reads from a user (a case, a trainee file, a config, a prior) or from a
session or exam folder goes through `read_bytes` / `read_text` / `read_json` / `read_toml`:

- regular files only: a FIFO would block for ever, a device (/dev/zero) never ends; the file
  is opened without blocking and checked after the open (no race between a check and the open);
- inside a session or exam folder (`no_follow=True`) a symbolic link is refused, so a planted
  link cannot make recovery read, truncate or append to a file elsewhere;
- a size limit per kind of file (LIMITS), checked before the file is read;
- UTF-8 with the file named; JSON/TOML with nesting bounded (MAX_DEPTH) and RecursionError
  turned into the same one-line `InputError`.

The writers (`write_atomic`, `append`, `truncate`) never follow a link at the file they write:
the temporary file is created exclusively, the rename replaces a link rather than writing
through it, appends and truncations open with O_NOFOLLOW. `check_folder` refuses links among a
folder's own entries (samples/, discarded/ ...) before anything in it is moved.

Hand-written: the standard library has the pieces (os.open flags, fstat) but no gate that puts
them together, and no library on PyPI does this for JSON and TOML at once.
"""

from __future__ import annotations

import json
import math
import os
import stat
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import Any

from robopatient.errors import InputError

MiB = 1 << 20
# Bytes per kind of file: far above any real one (a 2-hour study session's session.json is
# ~200 kB, its largest samples file ~1 MB), far below what would exhaust memory.
LIMITS: dict[str, int] = {
    "config": 1 * MiB, "case": 1 * MiB, "trainee": 8 * MiB, "profile": 4 * MiB, "mapping": 4 * MiB,
    "prior": 64 * MiB, "participant": 64 * MiB, "meta": 16 * MiB, "debrief": 16 * MiB,
    "trials": 64 * MiB, "events": 256 * MiB, "samples": 256 * MiB, "checkpoint": 256 * MiB,
    "owner": 64 * 1024, "trace": 512 * MiB, "file": 64 * MiB, "statement": 4 * MiB,
    "sound": 64 * MiB, "image": 32 * MiB,
}
MAX_DEPTH = 64  # nesting of JSON/TOML: the program's own files nest 6 deep at most

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
_BINARY = getattr(os, "O_BINARY", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


def _refuse_link(path: Path) -> None:
    """Where O_NOFOLLOW does not exist (Windows): the check before the open."""
    if not _NOFOLLOW and os.path.islink(path):
        raise InputError(path, "is a symbolic link; links are not followed inside a session or exam folder")


def _open(path: Path, flags: int, no_follow: bool, mode: int = 0o644) -> int:
    if no_follow:
        _refuse_link(path)
        flags |= _NOFOLLOW
    try:
        return os.open(path, flags | _CLOEXEC | _BINARY, mode)
    except OSError as exc:
        if no_follow and os.path.islink(path):  # ELOOP (Linux) or EMLINK (BSD)
            raise InputError(path, "is a symbolic link; links are not followed inside a session or "
                                   "exam folder") from exc
        raise


def _regular(fd: int, path: Path) -> os.stat_result:
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        raise InputError(path, "not a regular file (a folder, FIFO or device); give a file")
    return st


def read_bytes(path: str | Path, kind: str = "file", *, no_follow: bool = False, limit: int | None = None) -> bytes:
    """The whole file, if it is a regular file within the limit for `kind`."""
    path = Path(path)
    limit = LIMITS[kind] if limit is None else limit
    try:
        fd = _open(path, os.O_RDONLY | _NONBLOCK, no_follow)
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror or exc}") from exc
    try:
        st = _regular(fd, path)
        if st.st_size > limit:
            raise InputError(path, f"{st.st_size} bytes, more than the {limit} allowed for a {kind} file")
        chunks, total = [], 0
        while total <= limit:  # the size may grow while reading
            chunk = os.read(fd, min(limit + 1 - total, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise InputError(path, f"more than the {limit} bytes allowed for a {kind} file")
        return b"".join(chunks)
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror or exc}") from exc
    finally:
        os.close(fd)


def missing(exc: InputError) -> bool:
    """The gate's error was a file that does not exist (e.g. taken by another process meanwhile)."""
    return isinstance(exc.__cause__, FileNotFoundError)


def read_head(path: str | Path, n: int = 4096, *, no_follow: bool = False) -> bytes:
    """The first `n` bytes of a regular file (to recognise its format without reading it all)."""
    path = Path(path)
    try:
        fd = _open(path, os.O_RDONLY | _NONBLOCK, no_follow)
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror or exc}") from exc
    try:
        _regular(fd, path)
        return os.read(fd, n)
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror or exc}") from exc
    finally:
        os.close(fd)


def decode(data: bytes, path: str | Path, encoding: str = "utf-8") -> str:
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputError(path, f"not {encoding.upper()} text (line {line}, byte {exc.start})") from exc


def read_text(path: str | Path, kind: str = "file", *, no_follow: bool = False, encoding: str = "utf-8") -> str:
    return decode(read_bytes(path, kind, no_follow=no_follow), path, encoding)


def _check_depth(value: Any, path: str | Path) -> None:
    """Iterative, so a deep structure cannot overflow the stack here either."""
    if type(value) not in (dict, list):
        return
    stack = [(value, 1)]
    while stack:  # only containers are visited: long arrays of numbers cost one scan each
        item, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise InputError(path, f"nested more than {MAX_DEPTH} levels deep")
        for v in (item.values() if type(item) is dict else item):
            if type(v) is dict or type(v) is list:
                stack.append((v, depth + 1))


def loads_json(text: str | bytes, path: str | Path = "<data>") -> Any:
    """JSON text parsed, nesting bounded; any failure is an InputError naming `path`."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(path, f"not valid JSON: {exc.msg}", f"line {exc.lineno} column {exc.colno}") from exc
    except UnicodeDecodeError as exc:
        raise InputError(path, "not UTF-8 text") from exc
    except RecursionError as exc:
        raise InputError(path, f"nested more than {MAX_DEPTH} levels deep") from exc
    _check_depth(value, path)
    return value


def loads_toml(text: str, path: str | Path = "<data>") -> dict[str, Any]:
    try:
        value = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, f"not valid TOML: {exc}") from exc
    except RecursionError as exc:
        raise InputError(path, f"nested more than {MAX_DEPTH} levels deep") from exc
    _check_depth(value, path)
    return value


def read_json(path: str | Path, kind: str = "file", *, no_follow: bool = False) -> Any:
    return loads_json(read_text(path, kind, no_follow=no_follow), path)


def read_toml(path: str | Path, kind: str = "file", *, no_follow: bool = False) -> dict[str, Any]:
    return loads_toml(read_text(path, kind, no_follow=no_follow), path)


def check_folder(folder: str | Path, entries: tuple[str, ...]) -> None:
    """The folder's own `entries` that exist are not links (a link to a folder elsewhere would make
    recovery move or write files there)."""
    for name in entries:
        p = Path(folder) / name
        if os.path.islink(p):
            raise InputError(p, "is a symbolic link; links are not followed inside a session or exam folder")


# --------------------------------------------------------------------------- writers


def fsync_dir(path: Path) -> None:
    if sys.platform == "win32":  # directories cannot be opened (nor need fsync) on Windows
        return
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: str | Path, data: bytes) -> None:
    """A temporary file (created exclusively beside `path`), fsync, rename, fsync the folder: the
    file is whole or as it was. A link at `path` is replaced, never written through. OSError
    (ENOSPC...) leaves the old file intact and removes the temporary one."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)


def save(path: str | Path, data: bytes) -> None:
    """write_atomic for a file a command was asked to write (an --out): failure is an InputError
    naming the path (the old file, if any, unchanged)."""
    try:
        write_atomic(path, data)
    except OSError as exc:
        raise InputError(path, f"cannot write: {exc.strerror or exc}; any earlier file there is unchanged") from exc


def open_regular(path: str | Path, flags: int = os.O_RDWR | os.O_CREAT) -> int:
    """A descriptor on a regular file inside a session or data folder (a lock file a process
    keeps open and writes), never through a link; InputError if it is a link or not regular."""
    path = Path(path)
    try:
        fd = _open(path, flags | _NONBLOCK, True)
    except OSError as exc:
        raise InputError(path, f"cannot open: {exc.strerror or exc}") from exc
    try:
        _regular(fd, path)
    except BaseException:
        os.close(fd)
        raise
    return fd


def append(path: str | Path, data: bytes, fsync: bool = True) -> None:
    """One write (whole lines) to the end of a regular file, never through a link; then fsync."""
    path = Path(path)
    fd = _open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, True)
    try:
        _regular(fd, path)
        os.write(fd, data)
        if fsync:
            os.fsync(fd)
    finally:
        os.close(fd)


def truncate(path: str | Path, size: int) -> None:
    """Cut a regular file (never through a link) to `size` bytes, durably."""
    path = Path(path)
    fd = _open(path, os.O_WRONLY, True)
    try:
        _regular(fd, path)
        os.ftruncate(fd, size)
        os.fsync(fd)
    finally:
        os.close(fd)


# --------------------------------------------------------------------------- JSON out


def finite(value: Any) -> Any:
    """`value` with every non-finite number (nan, inf; Python or numpy) replaced by None: the JSON
    the program writes is strict JSON, where a missing measure is a documented null."""
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    if hasattr(value, "dtype") and hasattr(value, "tolist"):  # numpy scalars and arrays
        return finite(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def to_json(value: Any, *, strict: bool = False, default: Any = None, **kw: Any) -> str:
    """Strict JSON text: the one writer of every JSON the program writes (files, --json outputs,
    events, statements). A non-finite number (nan, inf; Python or numpy) is written as null - a
    measure that could not be taken - or, with `strict`, refused (ValueError: a bug, for files
    whose readers need every number: priors, profiles, participant files). What `default` makes of
    other objects (numpy arrays, paths, enums) is made finite too."""
    dflt = default if default is None or strict else (lambda o: finite(default(o)))
    return json.dumps(value if strict else finite(value), allow_nan=False, default=dflt, **kw)


# --------------------------------------------------------------------------- CSV cells

_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def csv_cell(value: Any) -> Any:
    """A text cell a spreadsheet would run as a formula (leading = + - @ tab CR) gets a leading
    apostrophe, so it is shown as text (the OWASP rule); numbers are left as they are."""
    if isinstance(value, str) and value.startswith(_FORMULA_START):
        try:
            float(value)
            return value  # a negative number written as text
        except ValueError:
            return "'" + value
    return value
