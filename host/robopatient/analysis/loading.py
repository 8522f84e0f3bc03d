"""Load session logs onto one small data model, whatever format they were written in.

A `Session` is one participant hearing one voice (main trials, or the familiarisation trials
when `pilot`). Each on-disk format has its own adapter that returns Sessions:

- `load_reference_folder`: a voice folder of the reference study (`S<k> Exp T<n>.txt` plus
  `T<n> S<k>.txt` traces), read through `robopatient.reference_format` (the one parser).
- `load_session_folder`: a folder of this project's sessions (`session.json`, `trials.csv`,
  `samples/<seq>-<attempt>.csv`), read through robopatient.session's own log reader.

`load_paths` walks the paths given on the command line and picks the adapter per folder.
With `strict=False` a missing or unreadable trace becomes a load warning (the trial is kept
without its trace) instead of an error; a broken experiment table is always an error.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from robopatient import reference_format as rf
from robopatient.answers import Answer

# Short names of the answers for the analysis' tables and counts (the members of Answer).
AGREE, DISAGREE, NO_ANSWER = Answer.AGREE, Answer.DISAGREE, Answer.NONE

SESSION_MARKER = "session.json"
SESSION_TRIALS = "trials.csv"
SESSION_PILOT_BLOCKS = {"familiarisation", "familiarization", "pilot", "practice"}


class LoadError(ValueError):
    """Input that cannot be analysed; the message names the file or folder."""

    def __init__(self, path: str | Path, message: str):
        self.path = Path(path)
        super().__init__(f"{path}: {message}")


@dataclass(frozen=True)
class Trial:
    trial: int
    target_n: float
    track: int
    amplitude: float
    pitch: float
    choice: Answer
    trace: rf.Trace | None  # None only when loaded with strict=False and the trace was bad


@dataclass(frozen=True)
class Session:
    participant: str
    voice: str  # lower case: "male", "female"
    pilot: bool
    source: Path
    trials: tuple[Trial, ...]
    load_warnings: tuple[str, ...] = field(default=())

    @property
    def id(self) -> str:
        """`S5_Male`, `S5_Male_Pilot`: the ids of ../shared/data/participants."""
        return f"{self.participant}_{self.voice.capitalize()}" + ("_Pilot" if self.pilot else "")


# --------------------------------------------------------------------------- reference format


def _voice_of_folder(name: str) -> tuple[str, bool]:
    pilot = name.lower().endswith("_pilot")
    return (name[: -len("_pilot")] if pilot else name).lower(), pilot


def _check_trial_numbers(path: Path, numbers: list[int]) -> None:
    seen: set[int] = set()
    for n in numbers:
        if n in seen:
            raise LoadError(path, f"trial {n} appears twice")
        seen.add(n)


def load_reference_folder(folder: str | Path, *, strict: bool = True) -> Session:
    """One voice folder of the reference study, e.g. `S5/Male` or `S5/Male_Pilot`."""
    folder = Path(folder)
    table = rf.find_table(folder)
    if table is None:
        raise LoadError(folder, "no 'S<k> Exp T<n>.txt' experiment table")
    subject, n_expected = rf.parse_table_name(table.name)
    rows = rf.read_table(table)
    if len(rows) != n_expected:
        raise LoadError(table, f"{len(rows)} trial rows, but the file name says {n_expected} "
                               "(truncated file?)")
    _check_trial_numbers(table, [r.trial for r in rows])
    voice, pilot = _voice_of_folder(folder.name)
    warnings: list[str] = []
    trials = []
    for r in sorted(rows, key=lambda r: r.trial):
        path = folder / rf.trace_name(r.trial, subject)
        trace = _read_or_warn(path, rf.read_trace, strict, warnings)
        trials.append(Trial(r.trial, r.target_n, r.track, r.amplitude, r.pitch, r.choice, trace))
    return Session(f"S{subject}", voice, pilot, folder, tuple(trials), tuple(warnings))


def _read_or_warn(path: Path, reader, strict: bool, warnings: list[str]) -> rf.Trace | None:
    if not path.is_file():
        if strict:
            raise LoadError(path, "trace file is missing")
        warnings.append(f"{path}: trace file is missing")
        return None
    try:
        return reader(path)
    except (rf.ReferenceFormatError, LoadError) as exc:
        if strict:
            raise
        warnings.append(str(exc))
        return None


# --------------------------------------------------------------------------- session folders


def _read_session_trace(path: Path) -> rf.Trace:
    from robopatient.session.export import session_trace
    from robopatient.session.logs import SessionLogError
    try:
        return session_trace(path)
    except SessionLogError as exc:
        raise LoadError(path, str(exc)[len(str(path)) + 2:]) from exc


def _parse_session_row(path: Path, row: dict[str, str]) -> tuple[str, bool, Trial]:
    try:
        answer = Answer.parse(row["answer"].strip().lower())
        number = lambda key: float(row[key]) if row[key] else float("nan")  # noqa: E731
        trial = Trial(int(row["trial"]), float(row["target_n"]), int(row["track"]),
                      number("amplitude"), number("pitch"), answer, None)
    except (TypeError, ValueError) as exc:
        raise LoadError(path, f"line {row['_line']}: {exc}") from exc
    pilot = row["phase"].strip().lower() in SESSION_PILOT_BLOCKS
    return row["voice"].strip().lower(), pilot, trial


def load_session_folder(folder: str | Path, *, strict: bool = True) -> list[Session]:
    """A session folder written by robopatient.session (layout: robopatient.session.logs):
    one Session per (voice, familiarisation or main) of its valid trials.

    Read through the session's own reader: attempts with valid = 0 (link lost, paused,
    repeated) are skipped and a half-written last row (a running or crashed session) is
    ignored. Each trace is the trial's palpation window, time from its first sample - what
    the reference format holds (robopatient.session.export.session_trace).
    """
    from robopatient.session.logs import SessionLogError, committed_rows
    folder = Path(folder)
    meta_path, trials_path = folder / SESSION_MARKER, folder / SESSION_TRIALS
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise LoadError(meta_path, f"cannot read: {exc}") from exc
    if not isinstance(meta, dict):
        raise LoadError(meta_path, "expected a JSON object")
    participant = str(meta.get("participant") or meta.get("participant_id") or folder.name)
    try:
        rows = committed_rows(folder)
    except SessionLogError as exc:
        raise LoadError(exc.path, str(exc)[len(str(exc.path)) + 2:]) from exc
    parsed = [(_parse_session_row(trials_path, row), row["samples"]) for row in rows]
    groups: dict[tuple[str, bool], list[tuple[Trial, str]]] = {}
    for (voice, pilot, trial), samples in parsed:
        groups.setdefault((voice, pilot), []).append((trial, samples))
    sessions = []
    for (voice, pilot), trials in groups.items():
        _check_trial_numbers(trials_path, [t.trial for t, _ in trials])
        warnings: list[str] = []
        with_traces = tuple(
            Trial(t.trial, t.target_n, t.track, t.amplitude, t.pitch, t.choice,
                  _read_or_warn(folder / samples, _read_session_trace, strict, warnings))
            for t, samples in sorted(trials, key=lambda ts: ts[0].trial))
        sessions.append(Session(participant, voice, pilot, folder, with_traces, tuple(warnings)))
    return sessions


# --------------------------------------------------------------------------- discovery


def load_paths(paths: list[str | Path], *, strict: bool = True) -> list[Session]:
    """Every session under the given folders (or experiment-table files), sorted by id."""
    sessions: list[Session] = []
    seen_folders: set[Path] = set()
    for path in map(Path, paths):
        if path.is_file() and rf.parse_table_name(path.name):
            path = path.parent
        if not path.is_dir():
            raise LoadError(path, "not a folder (or an 'S<k> Exp T<n>.txt' file)")
        found = 0
        for dirpath, dirnames, filenames in os.walk(path):
            dirnames.sort()
            here = Path(dirpath).resolve()
            is_session = SESSION_MARKER in filenames
            if is_session:
                dirnames[:] = []  # a session folder's subfolders are its own data
            elif not any(rf.parse_table_name(n) for n in filenames):
                continue
            found += 1
            if here in seen_folders:  # given twice, e.g. as S5 and as S5/Male
                continue
            seen_folders.add(here)
            sessions.extend(load_session_folder(dirpath, strict=strict) if is_session
                            else [load_reference_folder(dirpath, strict=strict)])
        if not found:
            raise LoadError(path, "no sessions found (no 'S<k> Exp T<n>.txt' and no session.json)")
    by_id: dict[str, Session] = {}
    for s in sessions:
        if s.id in by_id:
            raise LoadError(s.source, f"session {s.id} is also in {by_id[s.id].source}; "
                                      "give each session once")
        by_id[s.id] = s
    return [by_id[k] for k in sorted(by_id, key=_natural_key)]


def _natural_key(session_id: str) -> tuple:
    """S4 before S10: digits compare as numbers."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", session_id))
