"""Session checkpoints (agents, stop rules, position) in a format that loads no code.

A session folder may come from anywhere (a USB stick), so a checkpoint is data only: an `.npz`
archive (numpy's zip of `.npy` arrays) read with `np.load(allow_pickle=False)`, holding every
array of the state plus one member, `structure`, a JSON document describing everything around
them. The JSON is plain for str-keyed dicts, lists, str, int, float, bool and None; other values
are tagged objects ({"~": tag, ...}): tuples, dicts with other keys (torch optimiser state has
int keys), bytes, numpy arrays and scalars, and tensors (by member name, with their dtype).
Tensors come back as tensors (torch is imported only then), numpy values as they were; dumping
anything else is a TypeError naming where it sits in the state.

Before reading, bytes that are not a zip at all are classified: a bare pickle stream (a planted
payload) is refused without being read; zeros or a cut-off file are `damaged`, which lets a
resume fall back to the checkpoint before (logs.recover). A zip that is not this format (a
torch checkpoint, other members, an array of Python objects) is refused.
"""

# Hand-written on purpose: torch's own format (torch.save / torch.load(weights_only=True)) needs
# torch imported (2-3 s) to write or read even a state without tensors, on whichever thread
# creates the session (the kiosk's UI thread); numpy's npz loads no code with allow_pickle=False,
# and a small typed JSON carries the containers around the arrays.

from __future__ import annotations

import io
import json
import math
import sys
import zipfile
import zlib
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from robopatient import files
from robopatient.errors import RobopatientError

SUFFIX = ".ckpt"
DAMAGED, REFUSED = "damaged", "refused"
FORMAT, VERSION = "robopatient-checkpoint", 1
STRUCTURE = "structure"  # the JSON member; arrays are members a0, a1, ...
TAG = "~"  # key of a tagged object; a str-keyed dict holding it is itself stored tagged
# Bounds checked from the zip directory and the .npy headers before anything is decompressed:
# a session's checkpoint is ~100 kB-2 MB (two small networks, optimiser state, a window of
# transitions); these are far above that and far below what would exhaust memory.
MAX_BYTES = 256 << 20  # uncompressed, all members together
MAX_MEMBERS = 20_000
MAX_RATIO = 200  # uncompressed / compressed size of the archive (np.savez stores uncompressed)


class CheckpointError(RobopatientError):
    """A checkpoint that cannot be used; `kind` is DAMAGED (zeros, truncated) or REFUSED (it
    holds more than data: code or objects, or is not a checkpoint of this program)."""

    def __init__(self, path: str | Path, kind: str, message: str):
        self.path, self.kind = Path(path), kind
        super().__init__(f"{path}: {message}")


# ---------------------------------------------------------------- writing

def _tensor_type() -> Any:
    torch = sys.modules.get("torch")  # a tensor can only exist once torch is imported
    return getattr(torch, "Tensor", None)


def _encode(obj: Any, where: str, arrays: dict[str, np.ndarray]) -> Any:
    def member(array: np.ndarray) -> str:
        if array.dtype.hasobject:  # np.savez would pickle it
            raise TypeError(f"checkpoint cannot hold an array of Python objects at {where}")
        name = f"a{len(arrays)}"
        arrays[name] = array
        return name

    kind = type(obj)
    if kind is float and not math.isfinite(obj):  # strict JSON has no nan/inf: tagged, and back exactly
        return {TAG: "float", "value": repr(obj)}
    if obj is None or kind in (str, int, float, bool):  # exact types: np.float64 is a float too
        return obj
    if kind is list:
        return [_encode(v, f"{where}[{i}]", arrays) for i, v in enumerate(obj)]
    if kind is tuple:
        return {TAG: "tuple", "items": [_encode(v, f"{where}[{i}]", arrays) for i, v in enumerate(obj)]}
    if kind in (dict, OrderedDict):  # module state dicts are OrderedDicts; they come back as dict
        if all(type(k) is str for k in obj) and TAG not in obj:
            return {k: _encode(v, f"{where}[{k!r}]", arrays) for k, v in obj.items()}
        return {TAG: "dict", "items": [[_encode(k, f"{where} key {k!r}", arrays),
                                        _encode(v, f"{where}[{k!r}]", arrays)] for k, v in obj.items()]}
    if kind is bytes:
        return {TAG: "bytes", "member": member(np.frombuffer(obj, np.uint8))}
    if kind is np.ndarray:
        return {TAG: "ndarray", "member": member(obj)}
    if isinstance(obj, np.generic):
        return {TAG: "scalar", "member": member(np.asarray(obj))}
    tensor = _tensor_type()
    if tensor is not None and isinstance(obj, tensor):  # a Parameter comes back as a plain tensor
        try:
            array = obj.detach().cpu().numpy()
        except (TypeError, RuntimeError) as exc:  # e.g. bfloat16 has no numpy dtype
            raise TypeError(f"checkpoint cannot hold this tensor at {where}: {exc}") from exc
        return {TAG: "tensor", "member": member(array), "dtype": str(obj.dtype)}
    raise TypeError(f"checkpoint cannot hold {kind.__module__}.{kind.__qualname__} at {where}")


def dumps(obj: Any) -> bytes:
    """`obj` as checkpoint bytes; TypeError naming the place of anything that is not data."""
    arrays: dict[str, np.ndarray] = {}
    doc = {"format": FORMAT, "version": VERSION, "root": _encode(obj, "state", arrays)}
    text = files.to_json(doc, strict=True, separators=(",", ":")).encode("utf-8")
    buf = io.BytesIO()
    np.savez(buf, allow_pickle=False, **{STRUCTURE: np.frombuffer(text, np.uint8)}, **arrays)
    return buf.getvalue()


# ---------------------------------------------------------------- reading

class _Foreign(Exception):
    """Not this format: refused."""


def _decode(node: Any, members: dict[str, np.ndarray], used: set[str]) -> Any:
    def member() -> np.ndarray:
        name = node.get("member")
        if not isinstance(name, str) or name not in members:
            raise _Foreign(f"a {tag} entry names no array of the archive ({name!r})")
        used.add(name)
        return members[name]

    if node is None or type(node) in (str, int, float, bool):
        return node
    if type(node) is list:
        return [_decode(v, members, used) for v in node]
    if type(node) is not dict:
        raise _Foreign(f"unexpected {type(node).__name__} in the structure")
    tag = node.get(TAG)
    if tag is None:
        return {k: _decode(v, members, used) for k, v in node.items()}
    items = node.get("items")
    if tag == "tuple" and type(items) is list:
        return tuple(_decode(v, members, used) for v in items)
    if tag == "dict" and type(items) is list and all(type(p) is list and len(p) == 2 for p in items):
        out = {}
        for k, v in items:
            try:
                out[_decode(k, members, used)] = _decode(v, members, used)
            except TypeError as exc:  # an unhashable key (a list)
                raise _Foreign(f"a dict key that cannot be one ({exc})") from exc
        return out
    if tag == "bytes":
        array = member()
        if array.dtype != np.uint8 or array.ndim != 1:
            raise _Foreign(f"bytes stored as a {array.dtype} array of shape {array.shape}")
        return array.tobytes()
    if tag == "float" and node.get("value") in ("nan", "inf", "-inf"):
        return float(node["value"])
    if tag == "ndarray":
        return member()
    if tag == "scalar":
        array = member()
        if array.ndim != 0:
            raise _Foreign(f"a scalar stored as an array of shape {array.shape}")
        return array[()]
    if tag == "tensor":
        array = member()
        import torch  # only now: a state without tensors never needs torch
        tensor = torch.from_numpy(array if array.flags.writeable else array.copy())
        if str(tensor.dtype) != node.get("dtype"):
            raise _Foreign(f"a tensor of dtype {node.get('dtype')!r} stored as {array.dtype}")
        return tensor
    raise _Foreign(f"unknown entry {tag!r}")


def _refused(path: str | Path, why: str) -> CheckpointError:
    return CheckpointError(path, REFUSED, f"refused: not a checkpoint of this program ({why}); "
                                          "checkpoints hold only arrays and a structure document")


def _check_bounds(data: bytes, path: str | Path) -> None:
    """Sizes from the zip directory and each .npy header, before np.load decompresses or
    allocates anything (a zip bomb, or a header claiming 10^12 elements)."""
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        infos = zf.infolist()
        if len(infos) > MAX_MEMBERS:
            raise _refused(path, f"{len(infos)} members, more than {MAX_MEMBERS}")
        total = sum(i.file_size for i in infos)
        if total > MAX_BYTES or total > MAX_RATIO * max(len(data), 1):
            raise _refused(path, f"{total} bytes uncompressed from {len(data)}: more than a checkpoint holds")
        for info in infos:
            if not info.filename.endswith(".npy"):
                continue
            with zf.open(info) as f:
                version = np.lib.format.read_magic(f)
                readers = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
                if version not in readers:  # np.savez writes 1.0 (2.0 for very wide dtypes)
                    raise _refused(path, f"{info.filename}: .npy version {version}")
                shape, _, dtype = readers[version](f, max_header_size=10_000)
                n = 1
                for d in shape:
                    n *= int(d)
                if n * dtype.itemsize > info.file_size:
                    raise _refused(path, f"{info.filename}: its header claims {n} x {dtype.itemsize} "
                                         f"bytes, the archive holds {info.file_size}")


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
    try:
        _check_bounds(data, path)
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            names = list(npz.files)
            if STRUCTURE not in names or any(not n.endswith(".npy") for n in npz.zip.namelist()):
                shown = ", ".join(npz.zip.namelist()[:3])
                raise _refused(path, f"a zip archive holding {shown}...: a torch or other foreign file")
            members = {n: npz[n] for n in names}
    except CheckpointError:
        raise
    except ValueError as exc:  # np.load refuses an array of Python objects (it would unpickle)
        if "allow_pickle" not in str(exc):
            raise CheckpointError(path, DAMAGED, f"damaged checkpoint (corrupt: {exc})") from exc
        raise CheckpointError(path, REFUSED, "refused: it holds an array of Python objects, which "
                                             "would run code when loaded; checkpoints hold data only") from exc
    except (EOFError, OSError, zipfile.BadZipFile, zlib.error, KeyError) as exc:
        raise CheckpointError(path, DAMAGED, f"damaged checkpoint (truncated or corrupt: {exc})") from exc
    structure = members.pop(STRUCTURE)
    try:
        if structure.dtype != np.uint8 or structure.ndim != 1:
            raise _Foreign(f"its structure is a {structure.dtype} array")
        doc = json.loads(structure.tobytes().decode("utf-8"))
        if type(doc) is not dict or doc.get("format") != FORMAT or "root" not in doc:
            raise _Foreign("its structure document is not a checkpoint's")
        if doc.get("version") != VERSION:
            raise _Foreign(f"format version {doc.get('version')!r}, this program reads {VERSION}")
        used: set[str] = set()
        state = _decode(doc["root"], members, used)
        if used != set(members):
            raise _Foreign(f"arrays no entry names: {', '.join(sorted(set(members) - used))}")
    except _Foreign as exc:
        raise _refused(path, str(exc)) from exc
    except RecursionError as exc:
        raise _refused(path, "its structure is nested too deep") from exc
    except (TypeError, RuntimeError) as exc:  # e.g. a tensor tag on a string array
        raise _refused(path, f"an entry of the wrong type: {exc}") from exc
    except ValueError as exc:  # not UTF-8 or not JSON (zip CRCs rule out damage in storage)
        raise _refused(path, f"its structure is not JSON: {exc}") from exc
    return state


def load(path: str | Path) -> Any:
    from robopatient.errors import InputError
    try:  # a regular file inside the session folder, within the size limit
        data = files.read_bytes(path, "checkpoint", no_follow=True, limit=MAX_BYTES)
    except InputError as exc:
        if "cannot read" in exc.message:
            raise CheckpointError(path, DAMAGED, exc.message) from exc
        raise CheckpointError(path, REFUSED, f"refused: {exc.message}") from exc
    return loads(data, path)
