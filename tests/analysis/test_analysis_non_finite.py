"""Non-finite numbers in analysis input are findings that exclude the trial, never data."""

from __future__ import annotations

import numpy as np

from robopatient.analysis.loading import load_paths
from robopatient.analysis.summary import summarise
from robopatient.config import Config


def _trace_line(path, line: int, force: str) -> None:
    """Replace the force of line `line` (1-based, header = line 1) of a trace file."""
    lines = path.read_text().splitlines(keepends=True)
    time = lines[line - 1][:12]
    lines[line - 1] = f"{time}{force:>13}\n"
    path.write_text("".join(lines))


def test_inf_in_a_trace_excludes_the_trial_instead_of_moving_its_trigger_time(study):
    _trace_line(study / "S1" / "Male" / "T6 S1.txt", 1001, "inf")  # 1.000 s, before the crossing
    male = {s.id: s for s in load_paths([study])}["S1_Male"]
    assert 6 not in [t.trial for t in male.trials] and len(male.trials) == 9
    assert len(male.excluded) == 1
    assert "T6 S1.txt: line 1001: inf is not a finite number" in male.excluded[0]
    assert "trial 6 excluded" in male.excluded[0]
    summary = summarise(load_paths([study]), Config())
    assert all(np.isfinite(r.max_force_n) for r in summary.records if r.has_trace)
    assert any("1 trials excluded" in f for f in summary.findings)
    assert any("T6 S1.txt: line 1001" in w.message for w in summary.warnings)


def test_nan_in_a_trace_and_in_a_table_are_named_and_counted(study):
    _trace_line(study / "S1" / "Male" / "T2 S1.txt", 50, "nan")
    table = study / "S1" / "Female" / "S1 Exp T10.txt"
    lines = table.read_text().splitlines(keepends=True)
    parts = lines[3].split()  # trial 3
    parts[3] = "nan"
    lines[3] = "".join(f"{p:>{12 if i == 0 else 13}}" for i, p in enumerate(parts)) + "\n"
    table.write_text("".join(lines))
    sessions = {s.id: s for s in load_paths([study])}
    assert [t.trial for t in sessions["S1_Female"].trials] == [1, 2, 4, 5, 6, 7, 8, 9, 10]
    assert "S1 Exp T10.txt: line 4: Amp is nan; trial 3 excluded" in sessions["S1_Female"].excluded[0]
    assert "T2 S1.txt: line 50: nan" in sessions["S1_Male"].excluded[0]
    summary = summarise(list(sessions.values()), Config())
    assert not any(r.session == "S1_Male" and r.trial == 2 for r in summary.records)
    assert any("2 trials excluded" in f for f in summary.findings)


def test_non_finite_force_in_a_session_folder_is_excluded(tmp_path, synth):
    rows = [dict(trial=i, voice="male", block=1, target_n=5, track=1, amplitude=1.0, pitch=0.7,
                 answer="agree") for i in (1, 2)]
    forces = {1: synth.ramp(200, 10, 9), 2: synth.ramp(200, 10, 9)}
    forces[2][40] = np.inf
    folder = synth.write_session_folder(tmp_path / "sess", "P1", rows, forces)
    (session,) = load_paths([folder])
    assert [t.trial for t in session.trials] == [1]
    assert "palpation sample 40" in session.excluded[0] and "inf" in session.excluded[0]


def test_traces_without_a_table_are_named_as_skipped(study, tmp_path):
    orphan = study / "S1" / "Male_copy"
    orphan.mkdir()
    for p in (study / "S1" / "Male").glob("T* S1.txt"):
        (orphan / p.name).write_bytes(p.read_bytes())
    skipped: list[str] = []
    sessions = load_paths([study], skipped=skipped)
    assert len(sessions) == 3
    assert len(skipped) == 1 and "Male_copy: skipped: 10 trial traces" in skipped[0]
    assert "experiment table" in skipped[0]
    summary = summarise(sessions, Config(), skipped)
    assert any("1 folders skipped" in f for f in summary.findings)
