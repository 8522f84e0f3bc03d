"""A record's JSON object read through the input gate, its failures as the record's own error."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from robopatient import files
from robopatient.errors import InputError
from robopatient.records.errors import E, RecordError, gated


def read_object(path: Path, what: str, *, schema: str | None = None,
                kind: type[E] = RecordError) -> dict[str, Any]:  # type: ignore[assignment]
    """The JSON object in `path` (a regular file within the gate's limits, never through a link);
    with `schema`, its "schema" field must be that. A file that is none raises `kind(path, why)`."""
    try:
        data = files.read_json(path, what, no_follow=True)
    except InputError as exc:
        raise gated(exc, kind) from exc
    if not isinstance(data, dict) or (schema is not None and data.get("schema") != schema):
        raise kind(path, "expected a JSON object" + (f" with schema {schema!r}" if schema is not None else ""))
    return data
