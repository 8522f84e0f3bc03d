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

import os
import platform
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from robopatient import files
from robopatient.errors import InputError
from robopatient.records import durable
from robopatient.records.errors import RecordError, gated
from robopatient.records.events import EVENTS, append_events
from robopatient.records.folders import STAGING_PREFIX, create_folder, safe_name
from robopatient.records.reading import read_object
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
    # strict JSON: a non-finite measure is written as null (files.finite)
    return (files.to_json(data, indent=1, default=durable.json_default) + "\n").encode("utf-8")


class ExamLog:
    def __init__(self, folder: str | Path):
        self.folder = Path(folder)

    @classmethod
    def create(cls, data_dir: str | Path, trainee_id: str, case_name: str, meta: dict[str, Any],
               when: datetime | None = None) -> "ExamLog":
        when = when or datetime.now()
        base = f"{safe_name(trainee_id or 'trainee')}_{safe_name(case_name)}_{when:%Y%m%d-%H%M%S}"
        meta = {"schema": SCHEMA, **writer_identity(), "created": when.isoformat(timespec="seconds"), **meta}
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


def writer_identity() -> dict[str, Any]:
    """Who writes the exam: pid, host, boot time and the process' start time, so that recovery
    can tell a live writer from a pid that was reused (another process, or after a reboot)."""
    import psutil
    return {"pid": os.getpid(), "writer": {"host": platform.node(), "boot": psutil.boot_time(),
                                           "started": psutil.Process().create_time()}}


def _writer_alive(meta: dict[str, Any], path: Path) -> bool:
    """Whether the exam's writer still runs. An exam written on another host is left to that
    host (True). Exams from before the writer's identity was recorded: by pid alone."""
    import psutil
    pid, writer = meta.get("pid"), meta.get("writer")
    if pid is None:
        return False  # no writer recorded: nobody can be writing it
    if writer is not None and writer["host"] != platform.node():
        return True
    if pid == os.getpid() and (writer is None or abs(writer["started"] - psutil.Process().create_time()) < 1):
        return True
    try:
        started = psutil.Process(pid).create_time()
    except psutil.NoSuchProcess:
        return False
    except (psutil.Error, OSError):
        return True  # cannot tell: keep it as running
    if writer is None:
        return True
    # boot times drift by a fraction of a second between calls on some systems
    return abs(writer["boot"] - psutil.boot_time()) < 2 and abs(writer["started"] - started) < 1


def read_meta(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / META
    meta = read_object(path, "meta", schema=SCHEMA)
    for key, kind in (("trainee", str), ("mode", str), ("created", str), ("case", dict)):
        if key in meta and not isinstance(meta[key], kind):
            raise RecordError(path, f"{key}: expected a {kind.__name__}")
    if "name" in meta.get("case", {}) and not isinstance(meta["case"]["name"], str):
        raise RecordError(path, "case.name: expected a str")
    pid, writer = meta.get("pid"), meta.get("writer")
    if pid is not None and (type(pid) is not int or not 0 < pid < 1 << 31):
        raise RecordError(path, f"pid: {str(pid)[:40]} is not a process id")
    if writer is not None and not (isinstance(writer, dict) and isinstance(writer.get("host"), str)
                                   and all(type(writer.get(k)) in (int, float) for k in ("boot", "started"))):
        raise RecordError(path, "writer: expected host, boot and started")
    return meta


def mark_interrupted(folder: str | Path, reason: str, **details: Any) -> dict[str, Any]:
    """Mark an exam without a debrief; a torn last sample line moves to samples.torn."""
    folder = Path(folder)
    samples = folder / SAMPLES
    # never through a link, never a FIFO or device (a folder may be planted)
    try:
        data = files.read_bytes(samples, "samples", no_follow=True) if os.path.lexists(samples) else b""
    except InputError as exc:
        raise gated(exc) from exc
    cut = data.rfind(b"\n") + 1
    if cut < len(data):
        durable.append_durable(folder / TORN, data[cut:])
        try:
            files.truncate(samples, cut)
        except InputError as exc:
            raise gated(exc) from exc
    n = max(data[:cut].count(b"\n") - 1, 0)
    mark = {"reason": reason, "samples_kept": n, "torn_bytes": len(data) - cut,
            "marked": datetime.now().isoformat(timespec="seconds"), **details}
    durable.write_atomic(folder / INTERRUPTED, _json(mark))
    return mark


def is_exam_folder(path: Path) -> bool:
    """A folder holding exam.json; folders still being created (.creating-...) are not exams yet."""
    return (path.is_dir() and not path.is_symlink() and os.path.lexists(path / META)
            and not path.name.startswith(STAGING_PREFIX))


def exam_status(folder: Path) -> str:
    if (folder / DEBRIEF).is_file():
        return "finished"
    if (folder / INTERRUPTED).is_file():
        return "interrupted"
    return "running"


def recover_exams(data_dir: str | Path, skipped: list[str] | None = None) -> list[Path]:
    """Mark every exam whose writer is gone and which has no debrief; returns those marked.
    A folder that cannot be judged or marked (malformed exam.json, links, a FIFO) is left as it
    is and reported in `skipped` (one line naming the file): it never stops the caller."""
    marked: list[Path] = []
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        return marked
    for folder in sorted(p for p in data_dir.iterdir() if is_exam_folder(p)):
        try:
            files.check_folder(folder, (META, SAMPLES, TORN, EVENTS, DEBRIEF, INTERRUPTED))
            if exam_status(folder) != "running":
                continue
            meta = read_meta(folder)
            if _writer_alive(meta, folder / META):
                continue
            mark_interrupted(folder, "the program stopped during the exam (crash or power cut)")
        except (RecordError, InputError, OSError) as exc:
            if skipped is not None:
                skipped.append(f"exam folder skipped: {exc}")
            continue
        marked.append(folder)
    return marked


def load_debrief(folder: str | Path) -> dict[str, Any]:
    return read_object(Path(folder) / DEBRIEF, "debrief")


def read_exam_samples(folder: str | Path) -> dict[str, np.ndarray]:
    return read_samples(Path(folder) / SAMPLES)


def list_exams(data_dir: str | Path, recover: bool = True, skipped: list[str] | None = None) -> list[dict[str, Any]]:
    """One row per exam folder, oldest first: folder, trainee, case, mode, created, status and,
    for finished exams, score, coverage fraction, answer correctness and duration."""
    if recover:
        recover_exams(data_dir, skipped)
    data_dir = Path(data_dir)
    rows: list[dict[str, Any]] = []
    if not data_dir.is_dir():
        return rows
    for folder in sorted(p for p in data_dir.iterdir() if is_exam_folder(p)):
        try:
            meta = read_meta(folder)
        except RecordError as exc:
            if skipped is not None:
                skipped.append(f"exam folder skipped: {exc}")
            continue
        row = {"folder": str(folder), "trainee": meta.get("trainee", ""), "case": meta.get("case", {}).get("name", ""),
               "mode": meta.get("mode", ""), "created": meta.get("created", ""), "status": exam_status(folder)}
        if row["status"] == "finished":
            try:
                d = load_debrief(folder)
                row.update(score=d.get("score"), coverage=d.get("coverage", {}).get("fraction"),
                           correct=d.get("answer", {}).get("correct"), duration_s=d.get("duration_s"))
            except (RecordError, AttributeError) as exc:
                row.update(status="unreadable", error=str(exc))
        rows.append(row)
    return rows
