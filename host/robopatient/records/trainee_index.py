"""The trainee index: every exam of a data folder by trainee, for progress over time.

The exam folders stay the record; the index (`<data_dir>/.trainee-index/`, SQLite from the
standard library) is a cache of what their `exam.json` and `debrief.json` say. `update()` reads
only folders that are new or whose files changed since the last look (by size and mtime) and drops
rows of folders that are gone; `rebuild()` throws the cache away and reads every folder again. A
damaged or foreign index file is rebuilt, never trusted, and never the only copy of anything.

A debrief of the current format carries `verdict` ("pass" | "fail"), `score` (0..100) and
`checklist: [{id, passed, critical, detail, tip}]`; an older one has no verdict and checklist
items named by `item`: its verdict is unknown (None) and its items are keyed by their text.
Folders that are symlinks are not read; exam.json and debrief.json go through the input gate
(robopatient.files: regular files only, no links, size and nesting bounded).
"""

from __future__ import annotations

import json
import os
import sqlite3
import stat
import statistics
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from robopatient import files
from robopatient.errors import InputError, RobopatientError

# In a folder of its own: SQLite's journal files come and go beside the database, and in the data
# folder itself they would change its mtime at every write (update() trusts that mtime).
INDEX_FILE = ".trainee-index/index.sqlite3"
# The exam folder's files (written by teaching.exam_log; a test checks the names agree).
META = "exam.json"
DEBRIEF = "debrief.json"
INTERRUPTED = "interrupted.json"
SCHEMA_VERSION = 1
FULL_SCAN_S = 60.0  # at least this often every folder's stamp is compared (a debrief replaced in place)
MTIME_RESOLUTION_S = 2.0  # FAT's; a folder changed more recently than this is scanned again next time

_COLUMNS = ("folder", "trainee", "case_name", "case_title", "mode", "created", "status", "verdict", "score",
            "duration_s", "missed", "stamp", "error")
_CREATE = f"""CREATE TABLE IF NOT EXISTS exams ({_COLUMNS[0]} TEXT PRIMARY KEY, {", ".join(_COLUMNS[1:])});
CREATE INDEX IF NOT EXISTS exams_by_trainee ON exams (trainee, created);
CREATE TABLE IF NOT EXISTS info (key TEXT PRIMARY KEY, value TEXT);"""


@dataclass(frozen=True)
class Miss:
    id: str
    critical: bool
    detail: str


@dataclass(frozen=True)
class ExamRecord:
    folder: str  # the folder's name inside the data folder
    trainee: str
    case: str
    case_title: str
    mode: str
    created: str  # ISO local time, as exam.json says
    status: str  # finished, interrupted, running, unreadable
    verdict: str | None  # pass, fail, or None (unknown: an older debrief, or no debrief)
    score: float | None
    duration_s: float | None
    missed: tuple[Miss, ...] = ()
    error: str = ""

    def to_dict(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "missed"}
        d["missed"] = [m.__dict__ for m in self.missed]
        return d


@dataclass(frozen=True)
class TraineeHistory:
    trainee: str
    exams: list[ExamRecord]  # oldest first
    recurring: list[tuple[Miss, int]] = field(default_factory=list)  # most often missed first

    @property
    def scores(self) -> list[float]:
        return [e.score for e in self.exams if e.score is not None]

    def to_dict(self) -> dict[str, Any]:
        finished = [e for e in self.exams if e.status == "finished"]
        return {"trainee": self.trainee, "exams": [e.to_dict() for e in self.exams],
                "finished": len(finished), "passed": sum(e.verdict == "pass" for e in finished),
                "mean_score": round(statistics.fmean(self.scores), 2) if self.scores else None,
                "recurring_misses": [{**m.__dict__, "count": n} for m, n in self.recurring]}


def _stamp(entry: os.DirEntry) -> str:
    """What changes when an exam's files change: its folder's mtime (debrief.json and
    interrupted.json arrive by rename, which updates it). One stat per folder keeps an update of
    10,000 unchanged exams fast; a file edited in place needs `rebuild()`."""
    st = entry.stat(follow_symlinks=False)
    return f"{st.st_mtime_ns}:{st.st_ino}"


def _stamp_path(folder: Path) -> str:
    st = os.stat(folder, follow_symlinks=False)
    if not stat.S_ISDIR(st.st_mode):
        raise NotADirectoryError(folder)
    return f"{st.st_mtime_ns}:{st.st_ino}"


def _read_object(path: Path) -> dict[str, Any]:
    """An exam folder's JSON object, through the input gate (regular, no link, size and nesting bounded)."""
    data = files.read_json(path, "debrief", no_follow=True)
    if not isinstance(data, dict):
        raise InputError(path, "not a JSON object")
    return data


def _misses(checklist: Any) -> tuple[Miss, ...]:
    if not isinstance(checklist, list):
        return ()
    out = []
    for item in checklist:
        if not isinstance(item, dict) or item.get("passed", True):
            continue
        key = item.get("id") or item.get("item")
        if isinstance(key, str) and key:
            detail = item.get("detail") or item.get("item") or key
            out.append(Miss(key, bool(item.get("critical", False)), str(detail)))
    return tuple(out)


def _number(value: Any) -> float | None:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def read_exam(folder: Path) -> ExamRecord:
    """One exam folder as the index keeps it (an unreadable one says why)."""
    name = folder.name
    try:
        meta = _read_object(folder / META)
    except RobopatientError as exc:  # the gate's InputError among them
        return ExamRecord(name, "", "", "", "", "", "unreadable", None, None, None, (), f"{META}: {exc.detail()}")
    case: dict[str, Any] = meta["case"] if isinstance(meta.get("case"), dict) else {}
    base: dict[str, Any] = dict(folder=name, trainee=str(meta.get("trainee") or ""), case=str(case.get("name") or ""),
                case_title=str(case.get("title") or case.get("name") or ""), mode=str(meta.get("mode") or ""),
                created=str(meta.get("created") or ""))
    if not (folder / DEBRIEF).exists():
        status = "interrupted" if (folder / INTERRUPTED).exists() else "running"
        return ExamRecord(**base, status=status, verdict=None, score=None, duration_s=None)
    try:
        d = _read_object(folder / DEBRIEF)
    except RobopatientError as exc:
        return ExamRecord(**base, status="unreadable", verdict=None, score=None, duration_s=None,
                          error=f"{DEBRIEF}: {exc.detail()}")
    verdict = d.get("verdict") if d.get("verdict") in ("pass", "fail") else None
    return ExamRecord(**base, status="finished", verdict=verdict, score=_number(d.get("score")),
                      duration_s=_number(d.get("duration_s")), missed=_misses(d.get("checklist")))


def _row(rec: ExamRecord, stamp: str) -> tuple[Any, ...]:
    return (rec.folder, rec.trainee, rec.case, rec.case_title, rec.mode, rec.created, rec.status, rec.verdict,
            rec.score, rec.duration_s, files.to_json([m.__dict__ for m in rec.missed]), stamp, rec.error)


def _record(row: tuple[Any, ...]) -> ExamRecord:
    (folder, trainee, case, title, mode, created, status, verdict, score, duration, missed, _, error) = row
    return ExamRecord(folder, trainee, case, title, mode, created, status, verdict, score, duration,
                      tuple(Miss(**m) for m in json.loads(missed)), error)


class TraineeIndex:
    """The index of one data folder. Open, `update()`, query; `close()` (or use `with`)."""

    def __init__(self, data_dir: str | Path):
        self.data_dir = Path(data_dir)
        self.path = self.data_dir / INDEX_FILE
        self._db = self._open()

    def _open(self) -> sqlite3.Connection:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.is_symlink() or (self.path.exists() and not self.path.is_file()):
            raise OSError(f"{self.path}: not a regular file; remove it (the index is rebuilt from the exam folders)")
        try:
            db = self._connect()
        except sqlite3.DatabaseError:  # damaged or foreign: a cache, so rebuilt
            self.path.unlink(missing_ok=True)
            db = self._connect()
        return db

    def _connect(self) -> sqlite3.Connection:
        db = sqlite3.connect(self.path, timeout=10.0)
        try:
            db.executescript(_CREATE)
            row = db.execute("SELECT value FROM info WHERE key = 'schema'").fetchone()
            if row is None or row[0] != str(SCHEMA_VERSION):
                with db:
                    db.execute("DELETE FROM exams")
                    db.execute("INSERT OR REPLACE INTO info VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
        except sqlite3.DatabaseError:
            db.close()
            raise
        return db

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> "TraineeIndex":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def update(self, full: bool = False) -> int:
        """Bring the index up to date; returns how many folders were (re)read.

        When the data folder itself has not changed since the last full scan (no exam folder
        added or removed: its mtime, older than MTIME_RESOLUTION_S then) and that scan is less
        than FULL_SCAN_S old, only exams that were still running are looked at again; otherwise,
        or with `full`, every folder's stamp is compared."""
        info = dict(self._db.execute("SELECT key, value FROM info").fetchall())
        dir_stamp = self._dir_stamp()
        fresh = time.time() - float(info.get("scanned") or 0) < FULL_SCAN_S
        if not full and dir_stamp and info.get("dir_stamp") == dir_stamp and fresh:
            return self._update_running()
        n = self._scan()
        with self._db:
            self._db.executemany("INSERT OR REPLACE INTO info VALUES (?, ?)",
                                 [("dir_stamp", dir_stamp), ("scanned", repr(time.time()))])
        return n

    def _dir_stamp(self) -> str:
        """The data folder's mtime, or "" while it is too recent to tell a later change apart."""
        try:
            st = os.stat(self.data_dir)
        except OSError:
            return ""
        if time.time() - st.st_mtime < MTIME_RESOLUTION_S:
            return ""
        return f"{st.st_mtime_ns}:{st.st_ino}"

    def _update_running(self) -> int:
        rows = [r[0] for r in self._db.execute("SELECT folder FROM exams WHERE stamp = ''")]
        changed, gone = [], []
        for name in rows:
            folder = self.data_dir / name
            try:
                stamp = _stamp_path(folder)
            except OSError:
                gone.append((name,))
                continue
            rec = read_exam(folder)
            changed.append(_row(rec, "" if rec.status == "running" else stamp))
        with self._db:
            self._db.executemany(f"INSERT OR REPLACE INTO exams VALUES ({', '.join('?' * len(_COLUMNS))})", changed)
            self._db.executemany("DELETE FROM exams WHERE folder = ?", gone)
        return len(changed)

    def _scan(self) -> int:
        known = dict(self._db.execute("SELECT folder, stamp FROM exams").fetchall())
        seen: set[str] = set()
        changed: list[tuple[Any, ...]] = []
        try:
            entries = list(os.scandir(self.data_dir))
        except OSError:
            entries = []
        for entry in entries:
            if entry.name.startswith(".") or not entry.is_dir(follow_symlinks=False):
                continue
            if entry.name not in known and not os.path.isfile(os.path.join(entry.path, META)):
                continue
            seen.add(entry.name)
            stamp = _stamp(entry)
            if known.get(entry.name) != stamp:
                rec = read_exam(Path(entry.path))
                # A running exam is read again every time: its debrief may land within the
                # folder's mtime resolution (2 s on FAT) of this look.
                changed.append(_row(rec, "" if rec.status == "running" else stamp))
        gone = [(f,) for f in known if f not in seen]
        with self._db:
            self._db.executemany(f"INSERT OR REPLACE INTO exams VALUES ({', '.join('?' * len(_COLUMNS))})", changed)
            self._db.executemany("DELETE FROM exams WHERE folder = ?", gone)
        return len(changed)

    def rebuild(self) -> int:
        with self._db:
            self._db.execute("DELETE FROM exams")
        return self.update(full=True)

    def trainees(self) -> list[str]:
        return [r[0] for r in self._db.execute("SELECT DISTINCT trainee FROM exams ORDER BY trainee")]

    def exams(self, trainee: str | None = None, since: str | None = None) -> list[ExamRecord]:
        """Exams oldest first; of one trainee and/or created on or after `since` (an ISO date)."""
        where, args = [], []
        if trainee is not None:
            where.append("trainee = ?")
            args.append(trainee)
        if since:
            where.append("created >= ?")
            args.append(since)
        sql = "SELECT * FROM exams" + (" WHERE " + " AND ".join(where) if where else "") + " ORDER BY created, folder"
        return [_record(r) for r in self._db.execute(sql, args)]

    def history(self, trainee: str | None = None, since: str | None = None) -> list[TraineeHistory]:
        """Per trainee (all, or one): exams in order and the checklist items missed most often."""
        by: dict[str, list[ExamRecord]] = {}
        for rec in self.exams(trainee, since):
            by.setdefault(rec.trainee, []).append(rec)
        return [TraineeHistory(t, exams, recurring_misses(exams)) for t, exams in sorted(by.items())]


def recurring_misses(exams: list[ExamRecord]) -> list[tuple[Miss, int]]:
    """Checklist items missed in more than one exam, most often first (the latest wording kept)."""
    counts: Counter[str] = Counter()
    latest: dict[str, Miss] = {}
    for e in exams:
        for m in e.missed:
            counts[m.id] += 1
            latest[m.id] = m
    return [(latest[k], n) for k, n in counts.most_common() if n > 1]


def comparison_line(history: TraineeHistory, folder: str) -> str:
    """One line for the trainee screen: this exam's score against the trainee's earlier ones."""
    names = [e.folder for e in history.exams]
    if folder not in names:
        return ""
    i = names.index(folder)
    this = history.exams[i].score
    earlier = [e.score for e in history.exams[:i] if e.score is not None]
    if this is None:
        return ""
    if not earlier:
        return "Your first recorded exam: later exams will be compared with this one."
    mean = statistics.fmean(earlier)
    diff = this - mean
    n = len(earlier)
    trend = f"{abs(diff):.0f} points {'above' if diff > 0 else 'below'}" if abs(diff) >= 0.5 else "level with"
    text = f"Score {this:.0f}: {trend} your average of {mean:.0f} over {n} earlier exam{'s' if n > 1 else ''}."
    now_missed = {m.id for m in history.exams[i].missed}
    recurring = [m for m, _ in recurring_misses(history.exams[: i + 1]) if m.id in now_missed]
    if recurring:
        text += f" Missed again: {recurring[0].detail}."
    return text
