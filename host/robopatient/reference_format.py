"""The reference study's file format: the one reader and writer (replay, export, import, analysis).

Layout of a participant folder (as in ../shared/data/robopatient-ppo-2024)::

    S<k>/<Voice>/S<k> Exp T120.txt      experiment table, one row per trial
    S<k>/<Voice>/T<n> S<k>.txt          force trace of trial n, 1 kHz
    S<k>/<Voice>_Pilot/S<k> Exp T6.txt  familiarisation trials (same formats)

Experiment table: a header line `Trial_No F_Thresh Pain_Sound Amp Pitch Choice`, then
whitespace-separated rows; the widths below reproduce the MATLAB output exactly (12 then 13
characters per column, numbers as `%g` with 5 significant digits). Choice is `1` Agree,
`0` Disagree, `n` no answer: the only place these spellings exist (`TableRow.choice` is an
`Answer`). Trace: header `Time   Palpation Force`, then `%12.4f%13.2f` rows.
"""

from __future__ import annotations

import io
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robopatient import files
from robopatient.answers import Answer
from robopatient.errors import InputError, RobopatientError

TABLE_COLUMNS = ("Trial_No", "F_Thresh", "Pain_Sound", "Amp", "Pitch", "Choice")
TRACE_COLUMNS = ("Time", "Palpation Force")
_CHOICE_OF = {Answer.AGREE: "1", Answer.DISAGREE: "0", Answer.NONE: "n"}
_ANSWER_OF = {v: k for k, v in _CHOICE_OF.items()}
TRACE_RATE_HZ = 1000.0


class ReferenceFormatError(RobopatientError):
    """A reference-format file that cannot be read; the message names the file and line."""

    def __init__(self, path: str | Path, message: str):
        self.path = Path(path)
        super().__init__(f"{path}: {message}")


def parse_choice(text: str) -> Answer:
    """The answer of a Choice cell (`1`, `0`, `n`); ValueError for anything else."""
    try:
        return _ANSWER_OF[text]
    except KeyError:
        raise ValueError(f"Choice {text!r} is not one of 1, 0, n") from None


def choice_of(answer: Answer) -> str:
    """The Choice cell of an answer."""
    return _CHOICE_OF[Answer(answer)]


@dataclass(frozen=True)
class TableRow:
    """One row of an experiment table `S<k> Exp T<n>.txt`."""

    trial: int
    target_n: float
    track: int  # Pain_Sound, 1-based
    amplitude: float
    pitch: float
    choice: Answer


@dataclass(frozen=True)
class Trace:
    time_s: np.ndarray
    force_n: np.ndarray


# --------------------------------------------------------------------------- naming


def table_name(subject: int, n_trials: int) -> str:
    return f"S{subject} Exp T{n_trials}.txt"


def trace_name(trial: int, subject: int) -> str:
    return f"T{trial} S{subject}.txt"


_TABLE_RE = re.compile(r"^S(\d+) Exp T(\d+)\.txt$")
_TRACE_RE = re.compile(r"^T(\d+) S(\d+)\.txt$")


def parse_trace_name(name: str) -> tuple[int, int] | None:
    """(trial, subject) from `T<n> S<k>.txt`, else None."""
    m = _TRACE_RE.match(name)
    return (int(m.group(1)), int(m.group(2))) if m else None


def parse_table_name(name: str) -> tuple[int, int] | None:
    """(subject, number of trials) from `S<k> Exp T<n>.txt`, else None."""
    m = _TABLE_RE.match(name)
    return (int(m.group(1)), int(m.group(2))) if m else None


def find_table(folder: str | Path) -> Path | None:
    """The `S<k> Exp T<n>.txt` table in a voice folder, if any."""
    for p in sorted(Path(folder).iterdir()):
        if _TABLE_RE.match(p.name):
            return p
    return None


# --------------------------------------------------------------------------- reading


def _fmt_g(x: float) -> str:
    return f"{x:.5g}"


def read_table(path: str | Path) -> list[TableRow]:
    path = Path(path)
    try:
        lines = files.read_text(path, "trace", encoding="ascii").splitlines()
    except InputError as exc:
        raise ReferenceFormatError(path, f"cannot read: {exc.detail()}") from exc
    if not lines or tuple(lines[0].split()) != TABLE_COLUMNS:
        raise ReferenceFormatError(path, f"line 1: expected header {' '.join(TABLE_COLUMNS)}")
    rows = []
    for i, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        parts = line.split()
        if len(parts) != len(TABLE_COLUMNS):
            raise ReferenceFormatError(path, f"line {i}: expected {len(TABLE_COLUMNS)} columns, "
                                             f"got {len(parts)} (truncated file?)")
        try:
            row = TableRow(int(parts[0]), float(parts[1]), int(parts[2]),
                           float(parts[3]), float(parts[4]), parse_choice(parts[5]))
        except ValueError as exc:
            raise ReferenceFormatError(path, f"line {i}: {exc}") from exc
        rows.append(row)
    return rows


def read_trace(path: str | Path) -> Trace:
    path = Path(path)
    try:  # through the input gate: a regular file within the size limit (not a FIFO or device)
        f = io.StringIO(files.read_text(path, "trace", encoding="ascii"))
    except InputError as exc:
        raise ReferenceFormatError(path, f"cannot parse trace: {exc.detail()}") from exc
    try:
        header = f.readline()
        if header.split() != ["Time", "Palpation", "Force"]:
            raise ReferenceFormatError(path, "line 1: expected header 'Time   Palpation Force'")
        # numpy's C parser is ~20x faster than a Python loop over 3000-line files.
        data = np.loadtxt(f, dtype=np.float64, ndmin=2)
    except ReferenceFormatError:
        raise
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ReferenceFormatError(path, f"cannot parse trace: {exc}") from exc
    if data.size == 0:
        raise ReferenceFormatError(path, "no samples")
    if data.shape[1] != 2:
        raise ReferenceFormatError(path, f"expected 2 columns, got {data.shape[1]}")
    return Trace(time_s=data[:, 0].copy(), force_n=data[:, 1].copy())


# --------------------------------------------------------------------------- writing


def format_table(rows: list[TableRow]) -> str:
    out = ["".join(f"{c:>{12 if i == 0 else 13}}" for i, c in enumerate(TABLE_COLUMNS))]
    for r in rows:
        out.append(f"{r.trial:>12d}{_fmt_g(r.target_n):>13}{r.track:>13d}"
                   f"{_fmt_g(r.amplitude):>13}{_fmt_g(r.pitch):>13}{choice_of(r.choice):>13}")
    return "\n".join(out) + "\n"


def format_trace(time_s: np.ndarray, force_n: np.ndarray) -> str:
    lines = [f"{'Time':>12}{'Palpation Force':>18}"]
    lines.extend(f"{t:12.4f}{f:13.2f}" for t, f in zip(time_s, force_n))
    return "\n".join(lines) + "\n"


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="ascii", newline="\n") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_table(path: str | Path, rows: list[TableRow]) -> None:
    _write_atomic(Path(path), format_table(rows))


def write_trace(path: str | Path, time_s: np.ndarray, force_n: np.ndarray) -> None:
    _write_atomic(Path(path), format_trace(np.asarray(time_s), np.asarray(force_n)))
