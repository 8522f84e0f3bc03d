"""Session folders to and from the reference study's format (through robopatient.reference_format).

Export writes, per voice, `S<k>/<Voice>/S<k> Exp T<n>.txt` for the main trials and
`S<k>/<Voice>_Pilot/S<k> Exp T<n>.txt` for the familiarisation trials, with one
`T<n> S<k>.txt` trace per trial: the filtered total force of the palpation window, time from
the window's first sample. The format's traces are 1 kHz (`reference_format.TRACE_RATE_HZ`), so
samples are linearly interpolated onto a 1 kHz grid over their own span (samples already on that
grid, e.g. imported ones, come out unchanged); `rate_hz=0` keeps the native sample times. Only
valid attempts are exported; Choice is 1 Agree, 0 Disagree, n no answer (or no sound).

Import turns a reference participant folder (`S<k>` with `<Voice>` and `<Voice>_Pilot` folders,
or one voice folder) into a session folder, so the study's logs go through the same analysis
and export as new sessions. An imported folder is complete and cannot be resumed.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from robopatient import reference_format as rf
from robopatient.answers import Answer
from robopatient.config import Config, config_to_dict
from robopatient.errors import RobopatientError
from robopatient.records.durable import append_durable
from robopatient.records.samples import csv_line, read_samples, samples_csv
from robopatient.session import logs
from robopatient.session.schedule import FAMILIARISATION, MAIN, PlannedTrial


class ExportError(RobopatientError):
    """A session that cannot be exported or imported; the message names the file."""


def _voice_folder(voice: str, phase: str) -> str:
    return voice.capitalize() + ("_Pilot" if phase == FAMILIARISATION else "")


def palpation_trace(samples: dict[str, np.ndarray], rate_hz: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(time from the window's first sample, filtered force) of the palpation window of one
    attempt's samples; on a `rate_hz` grid (linear interpolation) unless rate_hz is 0."""
    window = np.isin(samples["phase"], ("palpate", "trigger"))
    t, f = samples["t_device_s"][window], samples["filtered_n"][window]
    if len(t) == 0:
        return t, f
    t = t - t[0]
    if rate_hz <= 0:
        return t, f
    n = int(np.floor(t[-1] * rate_hz + 1e-6)) + 1
    grid = np.arange(n) / rate_hz
    return grid, np.interp(grid, t, f)


def export_reference(folder: str | Path, out_dir: str | Path, rate_hz: float = rf.TRACE_RATE_HZ,
                     subject: int | None = None, force: bool = False) -> list[Path]:
    """Write the reference-format files of a session folder into `out_dir`; returns the tables.

    The export is whole or absent: it is written into a temporary sibling folder that is renamed
    into place at the end. A non-empty `out_dir` is refused unless `force`, which replaces it
    whole (so two sessions never mix in one participant folder)."""
    folder, out_dir = Path(folder), Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ExportError(f"{out_dir}: exists and is not a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not force:
        raise ExportError(f"{out_dir}: not empty (it may hold another export); "
                          "choose an empty or new folder, or give --force to replace it")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    try:
        tables = _write_reference(folder, staging, rate_hz, subject)
        _swap_into_place(staging, out_dir)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return [out_dir / p.relative_to(staging) for p in tables]


def _swap_into_place(staging: Path, out_dir: Path) -> None:
    """Rename `staging` to `out_dir`, replacing an old `out_dir` only once the new one is whole."""
    old = None
    if out_dir.exists():
        old = out_dir.with_name(f".{out_dir.name}.old-{os.getpid()}")
        os.replace(out_dir, old)
    try:
        os.replace(staging, out_dir)
    except OSError:
        if old is not None:
            os.replace(old, out_dir)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _write_reference(folder: Path, out_dir: Path, rate_hz: float, subject: int | None) -> list[Path]:
    meta = logs.read_meta(folder)
    subject = subject if subject is not None else meta.get("participant_number")
    if subject is None:
        raise ExportError(f"{folder}: participant {meta['participant']!r} has no number for the "
                          "reference file names (S<k>); give --subject")
    groups: dict[tuple[str, str], list[dict[str, str]]] = {}
    for row in logs.committed_rows(folder):
        groups.setdefault((row["voice"], row["phase"]), []).append(row)
    tables = []
    for (voice, phase), rows in groups.items():
        dest = out_dir / f"S{subject}" / _voice_folder(voice, phase)
        dest.mkdir(parents=True, exist_ok=True)
        table = []
        for row in rows:
            n = int(row["trial"])
            amplitude = float(row["amplitude"]) if row["amplitude"] else float("nan")
            pitch = float(row["pitch"]) if row["pitch"] else float("nan")
            table.append(rf.TableRow(n, float(row["target_n"]), int(row["track"]), amplitude, pitch,
                                     Answer.parse(row["answer"])))
            t, f = palpation_trace(read_samples(folder / row["samples"]), rate_hz)
            rf.write_trace(dest / rf.trace_name(n, subject), t, f)
        path = dest / rf.table_name(subject, len(table))
        rf.write_table(path, table)
        tables.append(path)
    return tables


def session_trace(path: str | Path, rate_hz: float = 0.0) -> rf.Trace:
    """The palpation window of one samples file as a reference-format Trace (for analysis)."""
    t, f = palpation_trace(read_samples(Path(path)), rate_hz)
    if len(t) == 0:
        raise logs.SessionLogError(path, "no samples in the palpation window")
    return rf.Trace(time_s=t, force_n=f)


# --------------------------------------------------------------------------- import


def _voice_folders(src: Path) -> list[Path]:
    if rf.find_table(src) is not None:
        return [src]
    found = [p for p in sorted(src.iterdir()) if p.is_dir() and rf.find_table(p) is not None]
    if not found:
        raise ExportError(f"{src}: no reference voice folders (with an 'S<k> Exp T<n>.txt' table)")
    return found


def import_reference(src: str | Path, data_dir: str | Path, config: Config | None = None) -> Path:
    """A new session folder under `data_dir` holding the reference logs in `src`."""
    src = Path(src)
    config = config or Config()
    by_voice: dict[str, dict[str, tuple[Path, int, list[rf.TableRow]]]] = {}
    subjects = set()
    for vf in _voice_folders(src):
        table = rf.find_table(vf)
        parsed = rf.parse_table_name(table.name) if table is not None else None
        if table is None or parsed is None:
            raise ExportError(f"{vf}: no 'S<k> Exp T<n>.txt' table")
        subject, n = parsed
        rows = rf.read_table(table)
        if len(rows) != n:
            raise ExportError(f"{table}: {len(rows)} rows but the name says {n} (truncated file?)")
        subjects.add(subject)
        pilot = vf.name.lower().endswith("_pilot")
        voice = vf.name[: -len("_pilot")].lower() if pilot else vf.name.lower()
        by_voice.setdefault(voice, {})[FAMILIARISATION if pilot else MAIN] = (vf, subject, rows)
    if len(subjects) != 1:
        raise ExportError(f"{src}: tables of several participants ({sorted(subjects)}); import one at a time")
    subject = subjects.pop()
    known = [v for v in config.session.voices if v in by_voice]
    order = known + sorted(v for v in by_voice if v not in known)
    plan: list[PlannedTrial] = []
    sources: list[tuple[PlannedTrial, Path, rf.TableRow]] = []
    for vi, voice in enumerate(order):
        for phase in (FAMILIARISATION, MAIN):
            if phase not in by_voice[voice]:
                continue
            vf, _, rows = by_voice[voice][phase]
            for r in rows:
                trial = PlannedTrial(len(plan) + 1, voice, vi, phase, r.trial,
                                     (r.trial - 1) // config.session.block_size + 1, r.target_n, r.track)
                plan.append(trial)
                sources.append((trial, vf / rf.trace_name(r.trial, subject), r))
    n_fam = {len([t for t in plan if t.voice == v and t.phase == FAMILIARISATION]) for v in order}
    n_main = {len([t for t in plan if t.voice == v and t.phase == MAIN]) for v in order}
    session = dataclasses.replace(config.session, voices=order, counterbalance=False,
                                  familiarisation_trials=max(n_fam), trials_per_voice=max(n_main))
    participant = f"S{subject}"
    meta: dict[str, Any] = {"schema": logs.SCHEMA, "participant": participant, "participant_number": subject,
            "voices": order, "created": datetime.now().isoformat(timespec="seconds"),
            "imported_from": str(src.resolve()), "plan": [t.to_dict() for t in plan],
            "config": config_to_dict(dataclasses.replace(config, session=session)),
            "seeds": {"entropy": []}, "note": "imported from the reference format; not resumable"}
    log = logs.SessionLog.create(data_dir, participant + "_imported", meta, {"agents": {}, "imported": True})
    space_a, space_p = list(config.learning.amplitudes), list(config.learning.pitches)
    lines = []
    for trial, trace_path, r in sources:
        trace = rf.read_trace(trace_path)
        n = len(trace.time_s)
        nan = np.full(n, np.nan)
        samples = samples_csv(np.full(n, -1), trace.time_s, nan, np.full((n, 4), np.nan), nan,
                                   trace.force_n, np.zeros((n, 4), np.uint8), ["palpate"] * n)
        row = logs.LoggedTrial(
            seq=trial.seq, attempt=1, valid=True, run=1, voice=trial.voice, phase=trial.phase,
            trial=trial.trial, block=trial.block, target_n=trial.target_n, track=trial.track,
            action=_grid_index(r.amplitude, r.pitch, space_a, space_p), amplitude=r.amplitude,
            pitch=r.pitch, answer=r.choice, samples=log.samples_name(trial.seq, 1), n_samples=n,
            flags="imported")
        (log.folder / row.samples).write_bytes(samples)  # an interrupted import is simply redone
        lines.append(csv_line(list(row.values())))
    append_durable(log.folder / logs.TRIALS, b"".join(lines))
    log.close()
    return log.folder


def _grid_index(amplitude: float, pitch: float, amplitudes: list[float], pitches: list[float]) -> int | None:
    """The discrete action of (amplitude, pitch) if both are grid values (files keep 5 digits)."""
    a = [i for i, v in enumerate(amplitudes) if abs(v - amplitude) <= 1e-4 * v]
    p = [i for i, v in enumerate(pitches) if abs(v - pitch) <= 1e-4 * v]
    return a[0] * len(pitches) + p[0] if a and p else None
