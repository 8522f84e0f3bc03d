"""The learned force -> sound mapping of a voice: written by a study session at each commit of
that voice, read by the teaching mode as a voice profile. Plain JSON (never pickle)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from robopatient import files
from robopatient.records.durable import json_default, write_atomic
from robopatient.records.errors import RecordError
from robopatient.records.folders import safe_name
from robopatient.records.reading import read_object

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
    data = read_object(path, "mapping", schema=MAPPING_SCHEMA)
    if not isinstance(data.get("rows"), list):
        raise RecordError(path, "rows: expected a list")
    return data


def read_session_facts(folder: str | Path) -> dict[str, Any]:
    """The JSON object of the study folder's session.json beside its mappings (the reader of a
    mapping needs the participant and the face's intensity per newton from it)."""
    path = Path(folder) / SESSION_META
    if not path.is_file():
        raise RecordError(folder, f"not a session folder: no {SESSION_META}")
    return read_object(path, "meta")
