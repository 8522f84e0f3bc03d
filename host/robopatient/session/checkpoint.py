"""Session checkpoints (agents, stop rules, position) in a format that loads no code.

A session folder may come from anywhere (a USB stick), so a checkpoint is data only: torch's
zip format read back with `torch.load(weights_only=True)`, whose unpickler builds tensors and
plain containers (dict, list, tuple, str, numbers, bytes, None) and refuses any other object
instead of constructing it. Before that, bytes that are not a zip at all are classified here:
a bare pickle stream (the old checkpoint format, or a planted payload) is refused without being
read; zeros or a cut-off file are `damaged`, which lets a resume fall back to the checkpoint
before (logs.recover).
"""

from __future__ import annotations

import io
import pickle
import zipfile
from pathlib import Path
from typing import Any

SUFFIX = ".ckpt"
DAMAGED, REFUSED = "damaged", "refused"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; `kind` is DAMAGED (zeros, truncated) or REFUSED (it
    holds more than data: code or objects)."""

    def __init__(self, path: str | Path, kind: str, message: str):
        self.path, self.kind = Path(path), kind
        super().__init__(f"{path}: {message}")


def dumps(obj: Any) -> bytes:
    import torch
    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


def loads(data: bytes, path: str | Path = "<checkpoint>") -> Any:
    """The object in `data`, or CheckpointError; never runs code from it."""
    if not data.strip(b"\0"):
        raise CheckpointError(path, DAMAGED, f"damaged checkpoint: {len(data)} bytes, all zero "
                                             "(written just before a power loss?)")
    if data[:1] == b"\x80":  # a pickle protocol opcode: not our format, and not safe to read
        raise CheckpointError(path, REFUSED, "refused: a pickle stream, which can run code when "
                                             "loaded (an old-format or planted file); checkpoints "
                                             "hold data only")
    if not data.startswith(b"PK"):
        raise CheckpointError(path, DAMAGED, "damaged checkpoint: not a checkpoint archive")
    import torch
    try:
        return torch.load(io.BytesIO(data), weights_only=True, map_location="cpu")
    except pickle.UnpicklingError as exc:  # weights_only met something other than plain data
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CheckpointError(path, REFUSED, f"refused: it holds objects other than plain data "
                                             f"and tensors ({first})") from exc
    except (RuntimeError, EOFError, ValueError, OSError, zipfile.BadZipFile, KeyError) as exc:
        raise CheckpointError(path, DAMAGED, f"damaged checkpoint (truncated or corrupt: {exc})") from exc


def load(path: str | Path) -> Any:
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise CheckpointError(path, DAMAGED, f"cannot read: {exc.strerror or exc}") from exc
    return loads(data, path)
