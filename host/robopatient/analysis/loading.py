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

A non-finite number (nan, inf) in a table row or a trace is not data: that trial is left out of
the Session and listed in `Session.excluded`, naming the file and line, so the report says how
many trials were excluded and why. A folder with trial traces but no experiment table is skipped
and named in `load_paths(..., skipped=[...])`.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robopatient import files
from robopatient import reference_format as rf
from robopatient.answers import Answer
from robopatient.errors import InputError, RobopatientError
from robopatient.progress import progress_bar

# Short names of the answers for the analysis' tables and counts (the members of Answer).
AGREE, DISAGREE, NO_ANSWER = Answer.AGREE, Answer.DISAGREE, Answer.NONE

SESSION_MARKER = "session.json"
SESSION_TRIALS = "trials.csv"
SESSION_PILOT_BLOCKS = {"familiarisation", "familiarization", "pilot", "practice"}


class LoadError(RobopatientError):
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
    excluded: tuple[str, ...] = field(default=())  # one message per trial left out (non-finite data)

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


def _non_finite_fields(values: dict[str, float]) -> str:
    """'Amp is nan, Pitch is inf' for the fields that are not finite numbers ('' if all are)."""
    return ", ".join(f"{k} is {v}" for k, v in values.items() if not math.isfinite(v))


def _trace_problem(trace: rf.Trace, where) -> str:
    """'' for a finite trace, else where the first non-finite sample is and how many there are;
    `where(i)` names sample i (a file line, or a time)."""
    bad = np.flatnonzero(~(np.isfinite(trace.time_s) & np.isfinite(trace.force_n)))
    if not bad.size:
        return ""
    i = int(bad[0])
    value = trace.force_n[i] if not math.isfinite(trace.force_n[i]) else trace.time_s[i]
    more = f" ({bad.size} non-finite samples)" if bad.size > 1 else ""
    return f"{where(i)}: {value} is not a finite number{more}"


def load_reference_folder(folder: str | Path, *, strict: bool = True) -> Session:
    """One voice folder of the reference study, e.g. `S5/Male` or `S5/Male_Pilot`."""
    folder = Path(folder)
    table = rf.find_table(folder)
    if table is None:
        raise LoadError(folder, "no 'S<k> Exp T<n>.txt' experiment table")
    parsed = rf.parse_table_name(table.name)
    if parsed is None:  # find_table matched the same pattern; kept for the type
        raise LoadError(table, "not an 'S<k> Exp T<n>.txt' experiment table")
    subject, n_expected = parsed
    rows = rf.read_table(table)
    if len(rows) != n_expected:
        raise LoadError(table, f"{len(rows)} trial rows, but the file name says {n_expected} "
                               "(truncated file?)")
    _check_trial_numbers(table, [r.trial for r in rows])
    voice, pilot = _voice_of_folder(folder.name)
    warnings: list[str] = []
    excluded: list[str] = []
    trials = []
    line_of = {id(r): i for i, r in enumerate(rows, start=2)}  # rows follow the header line
    for r in sorted(rows, key=lambda r: r.trial):
        bad = _non_finite_fields({"F_Thresh": r.target_n, "Amp": r.amplitude, "Pitch": r.pitch})
        if bad:
            excluded.append(f"{table}: line {line_of[id(r)]}: {bad}; trial {r.trial} excluded")
            continue
        path = folder / rf.trace_name(r.trial, subject)
        trace = _read_or_warn(path, rf.read_trace, strict, warnings)
        problem = trace and _trace_problem(trace, lambda i: f"{path}: line {i + 2}")
        if problem:
            excluded.append(f"{problem}; trial {r.trial} excluded")
            continue
        trials.append(Trial(r.trial, r.target_n, r.track, r.amplitude, r.pitch,
                            r.choice, trace))
    return Session(f"S{subject}", voice, pilot, folder, tuple(trials), tuple(warnings),
                   tuple(excluded))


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
    from robopatient.records.errors import RecordError
    from robopatient.session.export import session_trace
    try:
        return session_trace(path)
    except RecordError as exc:
        raise LoadError(path, str(exc)[len(str(path)) + 2:]) from exc


def _parse_session_row(path: Path, row: dict[str, str]) -> tuple[str, bool, Trial, str]:
    """(voice, pilot, trial, why it is excluded or '')."""
    try:
        answer = Answer.parse(row["answer"].strip().lower())
        number = lambda key: float(row[key]) if row[key] else float("nan")  # noqa: E731
        trial = Trial(int(row["trial"]), float(row["target_n"]), int(row["track"]),
                      number("amplitude"), number("pitch"), answer, None)
    except (TypeError, ValueError) as exc:
        raise LoadError(path, f"line {row['_line']}: {exc}") from exc
    pilot = row["phase"].strip().lower() in SESSION_PILOT_BLOCKS
    # An empty amplitude is "no action" (nan above); a written nan or inf is bad data.
    bad = _non_finite_fields({k: float(row[k]) for k in ("target_n", "amplitude", "pitch") if row[k]})
    why = f"{path}: line {row['_line']}: {bad}; trial {trial.trial} excluded" if bad else ""
    return row["voice"].strip().lower(), pilot, trial, why


def load_session_folder(folder: str | Path, *, strict: bool = True) -> list[Session]:
    """A session folder written by robopatient.session (layout: robopatient.session.logs):
    one Session per (voice, familiarisation or main) of its valid trials.

    Read through the session's own reader: attempts with valid = 0 (link lost, paused,
    repeated) are skipped and a half-written last row (a running or crashed session) is
    ignored. Each trace is the trial's palpation window, time from its first sample - what
    the reference format holds (robopatient.session.export.session_trace).
    """
    from robopatient.records.errors import RecordError
    from robopatient.session.logs import committed_rows
    folder = Path(folder)
    meta_path, trials_path = folder / SESSION_MARKER, folder / SESSION_TRIALS
    try:  # through the input gate: regular file, no link, size and nesting bounded
        meta = files.read_json(meta_path, "meta", no_follow=True)
    except InputError as exc:
        detail = exc.detail()
        raise LoadError(meta_path, detail if detail.startswith("cannot") else f"cannot read: {detail}") from exc
    if not isinstance(meta, dict):
        raise LoadError(meta_path, "expected a JSON object")
    participant = str(meta.get("participant") or meta.get("participant_id") or folder.name)
    try:
        rows = committed_rows(folder)
    except RecordError as exc:
        raise LoadError(exc.path, str(exc)[len(str(exc.path)) + 2:]) from exc
    parsed = [(_parse_session_row(trials_path, row), row["samples"]) for row in rows]
    groups: dict[tuple[str, bool], list[tuple[Trial, str, str]]] = {}
    for (voice, pilot, trial, why), samples in parsed:
        groups.setdefault((voice, pilot), []).append((trial, samples, why))
    sessions = []
    for (voice, pilot), trials in groups.items():
        _check_trial_numbers(trials_path, [t.trial for t, _, _ in trials])
        warnings: list[str] = []
        excluded: list[str] = []
        kept = []
        for t, samples, why in sorted(trials, key=lambda ts: ts[0].trial):
            trace = None if why else _read_or_warn(folder / samples, _read_session_trace, strict,
                                                   warnings)
            if not why and trace is not None:
                read = trace
                why = _trace_problem(read, lambda i: f"{folder / samples}: palpation sample {i} "
                                                     f"(t = {read.time_s[i]:.3f} s)")
            if why:
                excluded.append(why if why.endswith("excluded") else f"{why}; trial {t.trial} excluded")
                continue
            kept.append(Trial(t.trial, t.target_n, t.track, t.amplitude, t.pitch, t.choice, trace))
        sessions.append(Session(participant, voice, pilot, folder, tuple(kept), tuple(warnings),
                                tuple(excluded)))
    return sessions


# --------------------------------------------------------------------------- discovery


def load_paths(paths: list[str | Path], *, strict: bool = True,
               skipped: list[str] | None = None) -> list[Session]:
    """Every session under the given folders (or experiment-table files), sorted by id.

    Folders holding trial traces but no experiment table cannot be analysed; each is named,
    with the reason, in `skipped` (when given)."""
    skipped = [] if skipped is None else skipped
    sessions: list[Session] = []
    seen_folders: set[Path] = set()
    bar = progress_bar(desc="loading sessions", unit="session")  # closed when done (or collected on an error)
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
                traces = sum(rf.parse_trace_name(n) is not None for n in filenames)
                if traces:
                    skipped.append(f"{dirpath}: skipped: {traces} trial traces (T<n> S<k>.txt) but "
                                   "no 'S<k> Exp T<n>.txt' experiment table to say what the "
                                   "trials were")
                continue
            found += 1
            if here in seen_folders:  # given twice, e.g. as S5 and as S5/Male
                continue
            seen_folders.add(here)
            sessions.extend(load_session_folder(dirpath, strict=strict) if is_session
                            else [load_reference_folder(dirpath, strict=strict)])
            bar.update(1)
        if not found:
            raise LoadError(path, "no sessions found (no 'S<k> Exp T<n>.txt' and no session.json)"
                            + "".join(f"; {s}" for s in skipped if s.startswith(str(path))))
    bar.close()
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
