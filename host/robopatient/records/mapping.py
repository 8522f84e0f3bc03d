"""The learned force -> sound mapping of a voice: written by a study session at each commit of
that voice, read by the teaching mode as a voice profile. Plain JSON (never pickle)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from robopatient import files
from robopatient.errors import InputError
from robopatient.records.durable import json_default, write_atomic
from robopatient.records.errors import RecordError, gated
from robopatient.records.folders import safe_name

MAPPING_SCHEMA = "robopatient.mapping/1"
SESSION_META = "session.json"  # the study folder's description (session.logs.META)


def mapping_name(voice: str) -> str:
    return f"mapping-{safe_name(voice)}.json"


def write_mapping(folder: str | Path, voice: str, rows: Any, **info: Any) -> None:
    """The voice's learned force -> sound mapping (learning.MappingRow list) as plain JSON,
    replaced at each commit: what the teaching mode loads as a voice profile (no pickle)."""
    data = {"schema": MAPPING_SCHEMA, "voice": voice, **info, "rows": [r.to_dict() for r in rows]}
    write_atomic(Path(folder) / mapping_name(voice), (files.to_json(data, indent=1, default=json_default) + "\n")
                 .encode("utf-8"))


def read_mapping(folder: str | Path, voice: str) -> dict[str, Any]:
    path = Path(folder) / mapping_name(voice)
    if not path.is_file():
        raise RecordError(path, f"missing: the session has no learned mapping for voice {voice!r} "
                                "(it has no committed trial of that voice, or older software recorded it)")
    try:
        data = files.read_json(path, "mapping", no_follow=True)
    except InputError as exc:
        raise gated(exc) from exc
    if not isinstance(data, dict) or data.get("schema") != MAPPING_SCHEMA or not isinstance(data.get("rows"), list):
        raise RecordError(path, f"expected a JSON object with schema {MAPPING_SCHEMA!r} and rows")
    return data


def read_session_facts(folder: str | Path) -> dict[str, Any]:
    """The JSON object of the study folder's session.json beside its mappings (the reader of a
    mapping needs the participant and the face's intensity per newton from it)."""
    path = Path(folder) / SESSION_META
    if not path.is_file():
        raise RecordError(folder, f"not a session folder: no {SESSION_META}")
    try:
        meta = files.read_json(path, "meta", no_follow=True)
    except InputError as exc:
        raise gated(exc) from exc
    if not isinstance(meta, dict):
        raise RecordError(path, "expected a JSON object")
    return meta
