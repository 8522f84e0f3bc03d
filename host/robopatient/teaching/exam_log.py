"""The exam folder: crash-safe like a study session's (the writers of robopatient.records).

Layout of `<data_dir>/<trainee>_<case>_<YYYYmmdd-HHMMSS>/`::

    exam.json         written once at creation (schema, trainee, case, mode, config, software,
                      source, the writer's pid)
    samples.csv       the study's sample columns plus cop_x_mm, cop_y_mm, pain (before phase);
                      appended in whole lines and fsync'd every flush (about every 0.5 s)
    events.jsonl      states, pain events, inputs, link changes; one JSON object per line
    debrief.json      written atomically when the exam ends: the commit point of a finished exam
    interrupted.json  written when an exam is found (or ends) without a debrief: why, and how
                      much was kept; a torn last sample line is moved to samples.torn

A finished exam has debrief.json; an exam that was interrupted (crash, power cut, abort) is
marked by interrupted.json the next time its data folder is listed or a new exam starts in it,
so it is never silently lost.
"""

from __future__ import annotations

import json
import os
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from robopatient.records import durable
from robopatient.records.errors import RecordError
from robopatient.records.events import EVENTS, append_events  # noqa: F401 (EVENTS: part of the layout above)
from robopatient.records.folders import create_folder, safe_name
from robopatient.records.samples import SAMPLE_COLUMNS, read_samples

SCHEMA = "robopatient.exam/1"
META = "exam.json"
SAMPLES = "samples.csv"
DEBRIEF = "debrief.json"
INTERRUPTED = "interrupted.json"
TORN = "samples.torn"
EXTRA_COLUMNS = ("cop_x_mm", "cop_y_mm", "pain")
SAMPLES_HEADER = ",".join([*SAMPLE_COLUMNS[:-1], *EXTRA_COLUMNS, SAMPLE_COLUMNS[-1]]) + "\n"


def _json(data: Any) -> bytes:
    return (json.dumps(data, indent=1, default=durable.json_default) + "\n").encode("utf-8")


class ExamLog:
    def __init__(self, folder: str | Path):
        self.folder = Path(folder)

    @classmethod
    def create(cls, data_dir: str | Path, trainee_id: str, case_name: str, meta: dict[str, Any],
               when: datetime | None = None) -> "ExamLog":
        when = when or datetime.now()
        base = f"{safe_name(trainee_id or 'trainee')}_{safe_name(case_name)}_{when:%Y%m%d-%H%M%S}"
        meta = {"schema": SCHEMA, "pid": os.getpid(), "created": when.isoformat(timespec="seconds"), **meta}
        folder = create_folder(data_dir, base, {META: _json(meta), SAMPLES: SAMPLES_HEADER.encode("ascii")})
        return cls(folder)

    def append_samples(self, data: bytes) -> None:
        if data:
            durable.append_durable(self.folder / SAMPLES, data)

    def append_events(self, events: list[dict[str, Any]]) -> None:
        """As a study session's event log (same file name and format; informational, no fsync)."""
        append_events(self.folder, events)

    def write_debrief(self, debrief: dict[str, Any]) -> None:
        durable.write_atomic(self.folder / DEBRIEF, _json(debrief))

    def mark_interrupted(self, reason: str, **details: Any) -> None:
        mark_interrupted(self.folder, reason, **details)


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def read_meta(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / META
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RecordError(path, f"cannot read: {exc}") from exc
    if not isinstance(meta, dict) or meta.get("schema") != SCHEMA:
        raise RecordError(path, f"expected a JSON object with schema {SCHEMA!r}")
    return meta


def mark_interrupted(folder: str | Path, reason: str, **details: Any) -> dict[str, Any]:
    """Mark an exam without a debrief; a torn last sample line moves to samples.torn."""
    folder = Path(folder)
    samples = folder / SAMPLES
    data = samples.read_bytes() if samples.exists() else b""
    cut = data.rfind(b"\n") + 1
    if cut < len(data):
        durable.append_durable(folder / TORN, data[cut:])
        os.truncate(samples, cut)
    n = max(data[:cut].count(b"\n") - 1, 0)
    mark = {"reason": reason, "samples_kept": n, "torn_bytes": len(data) - cut,
            "marked": datetime.now().isoformat(timespec="seconds"), **details}
    durable.write_atomic(folder / INTERRUPTED, _json(mark))
    return mark


def is_exam_folder(path: Path) -> bool:
    return path.is_dir() and (path / META).is_file() and not path.name.startswith(".")


def exam_status(folder: Path) -> str:
    if (folder / DEBRIEF).is_file():
        return "finished"
    if (folder / INTERRUPTED).is_file():
        return "interrupted"
    return "running"


def recover_exams(data_dir: str | Path) -> list[Path]:
    """Mark every exam whose writer is gone and which has no debrief; returns those marked."""
    marked: list[Path] = []
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        return marked
    for folder in sorted(p for p in data_dir.iterdir() if is_exam_folder(p)):
        if exam_status(folder) != "running":
            continue
        try:
            pid = int(read_meta(folder).get("pid", -1))
        except (RecordError, TypeError, ValueError):
            pid = -1
        if pid > 0 and _pid_alive(pid):
            continue
        mark_interrupted(folder, "the program stopped during the exam (crash or power cut)")
        marked.append(folder)
    return marked


def load_debrief(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / DEBRIEF
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RecordError(path, f"cannot read: {exc}") from exc


def read_exam_samples(folder: str | Path) -> dict[str, np.ndarray]:
    return read_samples(Path(folder) / SAMPLES)


def list_exams(data_dir: str | Path, recover: bool = True) -> list[dict[str, Any]]:
    """One row per exam folder, oldest first: folder, trainee, case, mode, created, status and,
    for finished exams, score, coverage fraction, answer correctness and duration."""
    if recover:
        recover_exams(data_dir)
    data_dir = Path(data_dir)
    rows: list[dict[str, Any]] = []
    if not data_dir.is_dir():
        return rows
    for folder in sorted(p for p in data_dir.iterdir() if is_exam_folder(p)):
        try:
            meta = read_meta(folder)
        except RecordError:
            continue
        row = {"folder": str(folder), "trainee": meta.get("trainee", ""), "case": meta.get("case", {}).get("name", ""),
               "mode": meta.get("mode", ""), "created": meta.get("created", ""), "status": exam_status(folder)}
        if row["status"] == "finished":
            try:
                d = load_debrief(folder)
                row.update(score=d.get("score"), coverage=d.get("coverage", {}).get("fraction"),
                           correct=d.get("answer", {}).get("correct"), duration_s=d.get("duration_s"))
            except RecordError as exc:
                row.update(status="unreadable", error=str(exc))
        rows.append(row)
    return rows
