"""The session folder: what is written, in which order, and how a resume reads it back.

Layout of `<data_dir>/<participant>_<YYYYmmdd-HHMMSS>/`::

    session.json                 written once at creation: schema, participant, voice order,
                                 seeds, the plan, config, software versions, source/device info,
                                 calibration, audio, autopilot (if any)
    trials.csv                   one row per attempt (LoggedTrial, built by `logged_trial`),
                                 appended and fsync'd; the row is the commit point of its attempt
    samples/<seq>-<attempt>.csv  the attempt's force samples (SAMPLE_COLUMNS), ready..select
    checkpoints/start.ckpt       agents and stop rules before the first trial (session.checkpoint:
                                 data only, never code)
    checkpoints/<seq>-<attempt>.ckpt  the same after the attempt (after the agent's update)
    events.jsonl                 everything that happened (states, triggers, answers, cues, link,
                                 runs), one JSON object per line
    discarded/<run>/             what a resume found half-written (never deleted)
    mapping-<voice>.json         the voice's learned force -> sound mapping, replaced (atomically)
                                 at each commit of that voice (the teaching mode's voice profile)

Commit order of one attempt: samples file and checkpoint (each written to a temporary file,
fsync'd, renamed, directory fsync'd), then the trials.csv row in one write + fsync. A crash at
any moment leaves either a committed attempt (row present: everything it names exists) or
leftovers without a row, which `recover` moves to discarded/ together with a half-written last
row (a last line without its newline). A damaged last checkpoint (zeros or cut off, as a power
loss can leave it) is handled the same way: the session goes back to the last intact checkpoint
and the trials after it move to discarded/ and are run again. Anything else that does not parse
is corruption, and a checkpoint holding more than data is refused: `SessionLogError` names the
file and line and nothing is changed.

Rows with valid = 0 are attempts that must not count (link lost, paused, aborted, or unreached
with repeat): the same trial follows as attempt + 1.
"""

from __future__ import annotations

import csv
import json
import shutil
from dataclasses import astuple, dataclass, field, fields
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robopatient import files
from robopatient.answers import Answer
from robopatient.errors import InputError
from robopatient.records import errors as record_errors
from robopatient.records import lock
from robopatient.records.durable import append_durable, fsync_dir, json_default, write_atomic
from robopatient.records.errors import RecordError
from robopatient.records.events import EVENTS, append_events
from robopatient.records.folders import create_folder, fresh_dir, safe_name
from robopatient.records.reading import read_object
from robopatient.records.samples import csv_line
from robopatient.session import checkpoint

if TYPE_CHECKING:  # the machine's record is only read here; logs stay light to import
    from robopatient.session.machine import Attempt

SCHEMA = "robopatient.session/1"
META = "session.json"
TRIALS = "trials.csv"
SAMPLES_DIR = "samples"
CHECKPOINTS_DIR = "checkpoints"
DISCARDED_DIR = "discarded"
START_CHECKPOINT = "start" + checkpoint.SUFFIX
# One writer per session: an OS lock on session.json, its holder in session.owner.json.
FOLDER_LOCK = lock.FolderLock(META, "session")



@dataclass(frozen=True)
class LoggedTrial:
    """One row of trials.csv: an attempt as committed. The fields are the columns, in order.

    Times are host-clock seconds (the session's clock); None is an empty cell (e.g. no trigger
    on an unreached trial, no reward on a familiarisation trial).
    """

    seq: int  # 1-based position in the plan
    attempt: int
    valid: bool  # False: link lost, paused, aborted, or unreached and repeated
    run: int  # which process wrote it (1, then +1 per resume)
    voice: str
    phase: str  # schedule.MAIN or schedule.FAMILIARISATION
    trial: int  # within the voice's phase
    block: int
    target_n: float
    track: int  # 1-based
    action: int | None = None  # the agent's discrete action
    amplitude: float | None = None
    pitch: float | None = None
    probs: str = ""  # the policy's probabilities over all actions, ';'-separated
    t_ready_s: float | None = None
    t_palpation_s: float | None = None
    trigger_frame: int | None = None  # device sequence number of the crossing frame
    t_trigger_device_s: float | None = None
    t_trigger_host_s: float | None = None
    t_sound_call_s: float | None = None  # when player.trigger was called
    onset_s: float | None = None  # sound onset (NaN: the player did not report one)
    onset_delay_s: float | None = None  # onset - trigger
    force_at_trigger_n: float | None = None
    peak_n: float | None = None  # over the palpation window
    answer: Answer = Answer.NONE  # the counted answer
    answer_key: str = ""
    t_answer_s: float | None = None
    latency_s: float | None = None  # answer - onset
    reward: float | None = None
    learned: bool | None = None  # the agent was given the reward
    updated: bool | None = None  # the agent's policy changed
    stop_met: bool | None = None  # the voice's stop rule, after this attempt
    other_keys: str = ""  # early and later key presses, "key@t;..."
    flags: str = ""  # ';'-separated: unreached, repeated, disconnect, paused, aborted, no_onset, ...
    samples: str = ""  # the samples file, relative to the folder
    n_samples: int = 0
    checkpoint: str = ""  # the checkpoint file, relative to the folder
    wall_time: str = ""  # ISO local time of the commit

    def values(self) -> tuple[Any, ...]:
        return astuple(self)


TRIAL_COLUMNS = tuple(f.name for f in fields(LoggedTrial))


class SessionLogError(RecordError):
    """A session folder that cannot be used as it is; the message names the file (and line)."""


def gated(exc: InputError) -> SessionLogError:
    """The input gate's error as the session folder's own (callers catch SessionLogError)."""
    return record_errors.gated(exc, SessionLogError)


def _read_events(path: Path) -> bytes:
    try:
        return files.read_bytes(path, "events", no_follow=True)
    except InputError as exc:
        raise gated(exc) from exc


# --------------------------------------------------------------------------- writing


def _probs_text(decision: Any) -> str:
    probs = getattr(decision, "probs", None)
    return "" if probs is None else ";".join(f"{p:.5f}" for p in np.asarray(probs).ravel())


def peak_force(a: Attempt) -> float | None:
    """The highest filtered force of the attempt's palpation window (None if it has no samples)."""
    peaks = [float(b.filtered_n[i:j].max()) for b, i, j, ph in a.samples if ph in ("palpate", "trigger") and j > i]
    return max(peaks) if peaks else None


def logged_trial(a: Attempt, *, run: int, t_sound_call_s: float | None, onset_s: float,
                 reward: float | None, updated: bool, stop_met: bool, n_samples: int,
                 wall_time: str) -> LoggedTrial:
    """The trials.csv row of a finished attempt, from the machine's record and what the engine
    measured (sound call and onset times) and decided (reward, the agent's update)."""
    trial, c, ans = a.trial, a.crossing, a.answer
    flags = list(a.flags) + (["no_onset"] if c is not None and not np.isfinite(onset_s) else [])
    t_answer = ans.t if ans is not None else None
    return LoggedTrial(
        seq=trial.seq, attempt=a.attempt, valid=a.valid, run=run, voice=trial.voice, phase=trial.phase,
        trial=trial.trial, block=trial.block, target_n=trial.target_n, track=trial.track,
        action=getattr(a.decision, "action", None), amplitude=a.amplitude, pitch=a.pitch,
        probs=_probs_text(a.decision), t_ready_s=a.t_ready, t_palpation_s=a.t_palpate,
        trigger_frame=c.seq if c else None, t_trigger_device_s=c.t_device_s if c else None,
        t_trigger_host_s=c.t_host_s if c else None, t_sound_call_s=t_sound_call_s, onset_s=onset_s,
        onset_delay_s=onset_s - c.t_host_s if c else None, force_at_trigger_n=c.force_n if c else None,
        peak_n=peak_force(a), answer=a.counted_answer,
        answer_key=ans.key if ans else "", t_answer_s=t_answer,
        latency_s=(t_answer - onset_s) if t_answer is not None and np.isfinite(onset_s) else None,
        reward=reward, learned=a.learns, updated=updated, stop_met=stop_met,
        other_keys=";".join(f"{x.key}@{x.t:.3f}" for x in a.early_answers + a.later_answers),
        flags=";".join(flags), samples=SessionLog.samples_name(trial.seq, a.attempt), n_samples=n_samples,
        checkpoint=SessionLog.checkpoint_name(trial.seq, a.attempt), wall_time=wall_time)


# --------------------------------------------------------------------------- the folder


class SessionLog:
    """Writer of one session folder (creation, per-attempt commits, events)."""

    def __init__(self, folder: str | Path, run: int = 1):
        self.folder = Path(folder)
        self.run = run

    @classmethod
    def create(cls, data_dir: str | Path, participant_id: str, meta: dict[str, Any],
               start_state: dict[str, Any], when: datetime | None = None) -> "SessionLog":
        when = when or datetime.now()
        folder = create_folder(data_dir, f"{safe_name(participant_id)}_{when:%Y%m%d-%H%M%S}", {
            f"{CHECKPOINTS_DIR}/{START_CHECKPOINT}": checkpoint.dumps(start_state),
            TRIALS: csv_line(list(TRIAL_COLUMNS)),
            META: (files.to_json(meta, indent=1, default=json_default) + "\n").encode("utf-8"),
        }, dirs=(SAMPLES_DIR, CHECKPOINTS_DIR))
        FOLDER_LOCK.acquire(folder)  # after the rename: Windows cannot rename a folder with an open file
        return cls(folder)

    @staticmethod
    def samples_name(seq: int, attempt: int) -> str:
        return f"{SAMPLES_DIR}/{seq:03d}-{attempt}.csv"

    @staticmethod
    def checkpoint_name(seq: int, attempt: int) -> str:
        return f"{CHECKPOINTS_DIR}/{seq:03d}-{attempt}{checkpoint.SUFFIX}"

    def commit(self, row: LoggedTrial, samples: bytes, state: dict[str, Any]) -> None:
        """Write one attempt durably; the trials.csv row goes last (see the module docstring)."""
        write_atomic(self.folder / row.samples, samples)
        write_atomic(self.folder / row.checkpoint, checkpoint.dumps(state))
        append_durable(self.folder / TRIALS, csv_line(list(row.values())))

    def close(self) -> None:
        """Release the folder for other processes (the files are written as they go)."""
        FOLDER_LOCK.release(self.folder)

    def append_events(self, events: list[dict[str, Any]]) -> None:
        """The event log (informational, no fsync: the trials are what must survive)."""
        append_events(self.folder, events)


# --------------------------------------------------------------------------- reading


def read_meta(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / META
    if not path.is_file():
        raise SessionLogError(folder, f"not a session folder: no {META}")
    meta = read_object(path, "meta", schema=SCHEMA, kind=SessionLogError)
    for key in ("participant", "plan", "config"):
        if key not in meta:
            raise SessionLogError(path, f"field {key!r} is missing")
    return meta


@dataclass
class TrialsFile:
    rows: list[dict[str, str]]
    partial: bytes  # a half-written last line (no newline), b"" if none
    complete_bytes: int  # length of the file without the partial line


def read_trials(folder: str | Path) -> TrialsFile:
    """trials.csv as string dicts; a half-written last line is returned apart, never parsed.
    A complete line that does not parse is corruption (SessionLogError with the line)."""
    path = Path(folder) / TRIALS
    try:
        data = files.read_bytes(path, "trials", no_follow=True)
    except InputError as exc:
        raise gated(exc) from exc
    end = data.rfind(b"\n") + 1
    complete, partial = data[:end], data[end:]
    try:
        lines = complete.decode("utf-8").splitlines()
    except UnicodeDecodeError as exc:
        raise SessionLogError(path, f"not UTF-8 text: {exc}") from exc
    if not lines:
        if partial:  # the header itself was cut: this file was never a valid log
            raise SessionLogError(path, "line 1: the header is incomplete (truncated file)")
        raise SessionLogError(path, "empty file (no header)")
    header = next(csv.reader([lines[0]]))
    if tuple(header) != TRIAL_COLUMNS:
        raise SessionLogError(path, f"line 1: expected the header {','.join(TRIAL_COLUMNS)}")
    rows = []
    for number, values in enumerate(csv.reader(lines[1:]), start=2):
        if len(values) != len(TRIAL_COLUMNS):
            raise SessionLogError(path, f"line {number}: {len(values)} fields, expected "
                                        f"{len(TRIAL_COLUMNS)} (corrupt or truncated log)")
        row = dict(zip(TRIAL_COLUMNS, values))
        try:
            int(row["seq"]), int(row["attempt"]), int(row["run"]), int(row["n_samples"])
            if row["valid"] not in ("0", "1"):
                raise ValueError(f"valid {row['valid']!r} is not 0 or 1")
        except ValueError as exc:
            raise SessionLogError(path, f"line {number}: {exc}") from exc
        row["_line"] = str(number)
        rows.append(row)
    return TrialsFile(rows, partial, len(complete))


class DamagedCheckpoint(SessionLogError):
    """A checkpoint cut off or zero-filled: a resume may fall back to the one before."""


def load_checkpoint(path: Path) -> dict[str, Any]:
    """A checkpoint's state; DamagedCheckpoint if cut off or zeroed, SessionLogError if refused."""
    try:
        state = checkpoint.load(path)
    except checkpoint.CheckpointError as exc:
        error = DamagedCheckpoint if exc.kind == checkpoint.DAMAGED else SessionLogError
        raise error(path, str(exc)[len(str(path)) + 2:]) from exc
    if not isinstance(state, dict) or not isinstance(state.get("agents"), dict):
        raise SessionLogError(path, "not a session checkpoint")
    return state


def _count_lines(path: Path) -> int:
    try:
        data = files.read_bytes(path, "samples", no_follow=True)
    except InputError as exc:
        raise gated(exc) from exc
    if data and not data.endswith(b"\n"):
        return -1
    return data.count(b"\n")


@dataclass
class ResumePoint:
    meta: dict[str, Any]
    rows: list[dict[str, str]]
    next_position: tuple[int, int] | None  # (plan index, attempt); None: the session is complete
    state: dict[str, Any]  # the last checkpoint
    run: int  # the number of the run that resumes
    discarded: list[str] = field(default_factory=list)  # what was moved to discarded/
    checkpoint: str = ""  # the file `state` was read from, relative to the folder


def check_rows(folder: Path, rows: list[dict[str, str]], plan: list[dict[str, Any]]) -> tuple[int, int] | None:
    """Check every row against the plan and its files; return the next (index, attempt)."""
    path = folder / TRIALS
    index, attempt = 0, 1
    for row in rows:
        line = row["_line"]
        if index >= len(plan):
            raise SessionLogError(path, f"line {line}: a row after the last planned trial")
        want = plan[index]
        got = (int(row["seq"]), int(row["attempt"]))
        if got != (want["seq"], attempt):
            raise SessionLogError(path, f"line {line}: expected trial {want['seq']} attempt {attempt}, "
                                        f"got trial {got[0]} attempt {got[1]} (trials out of order or twice)")
        for key in ("voice", "phase", "trial", "track"):
            if row[key] != str(want[key]):
                raise SessionLogError(path, f"line {line}: {key} {row[key]!r} differs from the plan "
                                            f"({want[key]!r}) in session.json")
        if float(row["target_n"]) != float(want["target_n"]):
            raise SessionLogError(path, f"line {line}: target_n {row['target_n']} differs from the plan")
        samples = folder / row["samples"]
        if not samples.is_file():
            raise SessionLogError(samples, f"missing: trials.csv line {line} names it (corrupt log)")
        if _count_lines(samples) != int(row["n_samples"]) + 1:
            raise SessionLogError(samples, f"truncated or corrupt: trials.csv line {line} says "
                                           f"{row['n_samples']} samples")
        if not (folder / row["checkpoint"]).is_file():
            raise SessionLogError(folder / row["checkpoint"], f"missing: trials.csv line {line} names it")
        if row["valid"] == "1":
            index, attempt = index + 1, 1
        else:
            attempt += 1
    return (index, attempt) if index < len(plan) else None


def recover(folder: str | Path) -> ResumePoint:
    """Check a session folder and make it resumable: leftovers of an attempt that did not
    commit (and a half-written last row) move to discarded/<run>/. Corruption raises
    SessionLogError before anything is moved.

    Takes the folder's lock first (FOLDER_LOCK; lock.FolderInUse if another process has the session open) and
    keeps it for the SessionLog that continues the session (released by SessionLog.close)."""
    folder = Path(folder)
    meta = read_meta(folder)
    FOLDER_LOCK.acquire(folder)
    try:
        return _recover(folder, meta)
    except BaseException:
        FOLDER_LOCK.release(folder)
        raise


def _recover(folder: Path, meta: dict[str, Any]) -> ResumePoint:
    if "imported_from" in meta:
        raise SessionLogError(folder, "an imported session is complete as it is and cannot be resumed")
    try:  # a link among them would make the resume move, write or truncate files elsewhere
        files.check_folder(folder, (TRIALS, EVENTS, SAMPLES_DIR, CHECKPOINTS_DIR, DISCARDED_DIR, FOLDER_LOCK.owner))
    except InputError as exc:
        raise gated(exc) from exc
    trials = read_trials(folder)
    next_pos = check_rows(folder, trials.rows, meta["plan"])
    state, kept = _last_intact_checkpoint(folder, trials.rows)
    run = max([int(r["run"]) for r in trials.rows] + [_last_run(folder)]) + 1
    discarded: list[str] = []
    if kept < len(trials.rows):  # trials after the intact checkpoint are run again
        next_pos = check_rows(folder, trials.rows[:kept], meta["plan"])
        trials = _drop_rows_after(folder, trials, kept, run, discarded)

    referenced = {r["samples"] for r in trials.rows} | {r["checkpoint"] for r in trials.rows}
    referenced.add(f"{CHECKPOINTS_DIR}/{START_CHECKPOINT}")
    leftovers = [p for sub in (SAMPLES_DIR, CHECKPOINTS_DIR) for p in sorted((folder / sub).glob("*"))
                 if f"{sub}/{p.name}" not in referenced]
    leftovers += [p for p in folder.glob("*.tmp")]
    if leftovers or trials.partial:
        target = fresh_dir(folder / DISCARDED_DIR / f"run{run}")
        for p in leftovers:
            dest = target / (p.parent.name + "-" + p.name if p.parent != folder else p.name)
            shutil.move(str(p), dest)
            discarded.append(str(dest.relative_to(folder)))
        if trials.partial:
            write_atomic(target / "trials-partial-line.txt", trials.partial)
            files.truncate(folder / TRIALS, trials.complete_bytes)
            discarded.append(str((target / "trials-partial-line.txt").relative_to(folder)))
        fsync_dir(folder)
    _repair_events(folder, run, discarded)
    return ResumePoint(meta, trials.rows, next_pos, state, run, discarded,
                       trials.rows[kept - 1]["checkpoint"] if kept else f"{CHECKPOINTS_DIR}/{START_CHECKPOINT}")


def _last_intact_checkpoint(folder: Path, rows: list[dict[str, str]]) -> tuple[dict[str, Any], int]:
    """(state, number of rows it follows) of the newest checkpoint that loads. Damaged ones
    (a power loss after the rename, before the data reached the disk) are skipped backwards;
    a refused one (code, objects) stops the resume."""
    for kept in range(len(rows), -1, -1):
        path = folder / (rows[kept - 1]["checkpoint"] if kept else f"{CHECKPOINTS_DIR}/{START_CHECKPOINT}")
        if not path.is_file():
            raise SessionLogError(path, "missing: the session cannot continue without it")
        try:
            return load_checkpoint(path), kept
        except DamagedCheckpoint:
            if kept == 0:
                raise
    raise AssertionError("unreachable")


def _drop_rows_after(folder: Path, trials: TrialsFile, kept: int, run: int,
                     discarded: list[str]) -> TrialsFile:
    """Move the trials.csv rows after `kept` to discarded/run<k>/ (their files follow as
    leftovers), so that their trials are run again from the intact checkpoint."""
    data = files.read_bytes(folder / TRIALS, "trials", no_follow=True)[: trials.complete_bytes]
    lines = data.splitlines(keepends=True)
    cut = sum(len(line) for line in lines[: kept + 1])  # the header, then one line per row
    target = fresh_dir(folder / DISCARDED_DIR / f"run{run}-after-damaged-checkpoint")
    write_atomic(target / "trials-rows.csv", lines[0] + data[cut:])
    discarded.append(str((target / "trials-rows.csv").relative_to(folder)))
    files.truncate(folder / TRIALS, cut)
    return TrialsFile(trials.rows[:kept], trials.partial, cut)


def _last_run(folder: Path) -> int:
    """The highest run number in the event log (a run may have ended before its first commit)."""
    path = folder / EVENTS
    if not path.is_file():
        return 1
    best = 1
    for line in _read_events(path).splitlines():
        try:
            best = max(best, int(json.loads(line).get("run", 1)))
        except (ValueError, AttributeError, TypeError, RecursionError, OverflowError):
            continue  # a half-written line; _repair_events moves it away
    return best


def _repair_events(folder: Path, run: int, discarded: list[str]) -> None:
    """The event log is informational: a half-written last line is moved away like a row."""
    path = folder / EVENTS
    if not path.is_file():
        return
    data = _read_events(path)
    end = data.rfind(b"\n") + 1
    if end < len(data):
        target = fresh_dir(folder / DISCARDED_DIR / f"run{run}-events")
        write_atomic(target / "events-partial-line.txt", data[end:])
        files.truncate(path, end)
        discarded.append(str((target / "events-partial-line.txt").relative_to(folder)))


def committed_rows(folder: str | Path, valid_only: bool = True) -> list[dict[str, str]]:
    """Read-only view of the committed rows (a half-written last row is ignored), e.g. for
    export and analysis while a session may still be running."""
    rows = read_trials(folder).rows
    return [r for r in rows if r["valid"] == "1"] if valid_only else rows
