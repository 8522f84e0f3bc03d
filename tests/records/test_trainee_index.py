"""The trainee index over real exam folders (`teach run --fast`) and hand-made debriefs of both formats."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from robopatient import files
from robopatient import progress as progress_mod
from robopatient.records import trainee_index as ti
from robopatient.teaching import exam_log


def _robopatient(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robopatient", *args], capture_output=True, text=True, timeout=300)


def _exam(data: Path, name: str, trainee: str, case: str, created: str, debrief: dict | None) -> Path:
    folder = data / name
    folder.mkdir(parents=True)
    (folder / ti.META).write_text(json.dumps({"schema": exam_log.SCHEMA, "trainee": trainee, "mode": "practice",
                                              "case": {"name": case, "title": case.title()}, "created": created}))
    if debrief is not None:
        (folder / ti.DEBRIEF).write_text(json.dumps(debrief))
    return folder


NEW = {"score": 55.0, "verdict": "fail", "duration_s": 80.0, "checklist": [
    {"id": "force_safe", "passed": False, "critical": True, "detail": "Force within the safe limit", "tip": "t"},
    {"id": "tender_last", "passed": False, "critical": False, "detail": "Tender area last", "tip": "t"},
    {"id": "light_coverage", "passed": True, "critical": False, "detail": "All regions light", "tip": ""}]}
OLD = {"score": 70.0, "duration_s": 60.0, "checklist": [
    {"item": "All regions palpated deeply", "passed": False, "tip": "Also palpate deeply: Epigastrium"},
    {"item": "Tender region named", "passed": True, "tip": ""}]}


def test_file_names_are_the_exam_folders():
    assert (ti.META, ti.DEBRIEF, ti.INTERRUPTED) == (exam_log.META, exam_log.DEBRIEF, exam_log.INTERRUPTED)


def test_both_debrief_formats(tmp_path):
    _exam(tmp_path, "a1", "alice", "appendicitis", "2026-03-01T10:00:00", NEW)
    _exam(tmp_path, "a2", "alice", "normal", "2026-03-02T10:00:00", OLD)
    _exam(tmp_path, "a3", "alice", "appendicitis", "2026-03-03T10:00:00", {**NEW, "score": 80.0, "verdict": "pass"})
    with ti.TraineeIndex(tmp_path) as index:
        assert index.update() == 3
        (h,) = index.history("alice")
    new, old, third = h.exams
    assert (new.verdict, new.score, [m.id for m in new.missed]) == ("fail", 55.0, ["force_safe", "tender_last"])
    assert new.missed[0].critical and not new.missed[1].critical
    assert old.verdict is None and old.score == 70.0  # an older debrief: verdict unknown
    assert [m.id for m in old.missed] == ["All regions palpated deeply"]
    assert [(m.id, n) for m, n in h.recurring] == [("force_safe", 2), ("tender_last", 2)]
    line = ti.comparison_line(h, "a3")
    assert line.startswith("Score 80: 18 points above your average of 62 over 2 earlier exams."), line
    assert "Missed again: Force within the safe limit" in line
    assert ti.comparison_line(h, "a1").startswith("Your first recorded exam")


def test_incremental_update_and_rebuild(tmp_path):
    _exam(tmp_path, "a1", "alice", "normal", "2026-03-01T10:00:00", NEW)
    running = _exam(tmp_path, "b1", "bob", "normal", "2026-03-01T11:00:00", None)
    with ti.TraineeIndex(tmp_path) as index:
        assert index.update() == 2
        assert index.update() == 1  # only the running exam is looked at again
        assert [e.status for e in index.exams()] == ["finished", "running"]
        (running / ti.DEBRIEF).write_text(json.dumps(OLD))
        assert index.update() == 1
        assert index.exams("bob")[0].status == "finished"
        assert index.update() == 0
        shutil.rmtree(tmp_path / "a1")
        index.update()
        assert [e.trainee for e in index.exams()] == ["bob"]
        assert index.rebuild() == 1


def test_an_unchanged_data_folder_is_not_scanned_again(tmp_path, monkeypatch):
    monkeypatch.setattr(ti, "MTIME_RESOLUTION_S", 0.0)
    _exam(tmp_path, "a1", "alice", "normal", "2026-03-01T10:00:00", NEW)
    running = _exam(tmp_path, "b1", "bob", "normal", "2026-03-01T11:00:00", None)
    with ti.TraineeIndex(tmp_path) as index:
        index.update()
        old = tmp_path / "a1" / ti.DEBRIEF
        (tmp_path / "a1" / "new.json").write_text(json.dumps({**NEW, "score": 99.0}))
        os.replace(tmp_path / "a1" / "new.json", old)  # a finished exam's debrief replaced in place
        (running / ti.DEBRIEF).write_text(json.dumps(OLD))
        assert index.update() == 1  # the data folder is unchanged: only the running exam is read
        assert index.exams("bob")[0].status == "finished" and index.exams("alice")[0].score == 55.0
        assert index.update(full=True) == 1 and index.exams("alice")[0].score == 99.0
        _exam(tmp_path, "c1", "carol", "normal", "2026-03-02T10:00:00", NEW)  # a new folder: a full scan
        assert index.update() == 1 and index.exams("carol")


def test_bad_folders_and_files(tmp_path, monkeypatch):
    _exam(tmp_path, "a1", "alice", "normal", "2026-03-01T10:00:00", NEW)
    (_exam(tmp_path, "a2", "alice", "normal", "2026-03-02T10:00:00", None) / ti.DEBRIEF).write_text("{torn")
    _exam(tmp_path, "a3", "alice", "normal", "2026-03-03T10:00:00", {**NEW, "pad": "x" * 5000})
    outside = _exam(tmp_path / "elsewhere", "x1", "mallory", "normal", "2026-03-04T10:00:00", NEW)
    os.symlink(outside, tmp_path / "link")
    (tmp_path / "fifo-dir").mkdir()
    os.mkfifo(tmp_path / "fifo-dir" / ti.META)
    monkeypatch.setitem(files.LIMITS, "debrief", 4000)  # the input gate's limit for exam files
    with ti.TraineeIndex(tmp_path) as index:
        index.update()
        rows = {e.folder: e for e in index.exams()}
    assert "link" not in rows and "mallory" not in {e.trainee for e in rows.values()}  # a symlink is not followed
    assert rows["a2"].status == "unreadable" and "debrief.json" in rows["a2"].error
    assert rows["a3"].status == "unreadable" and "more than the 4000" in rows["a3"].error
    assert "fifo-dir" not in rows  # a FIFO in place of exam.json is not read (it would block)
    assert rows["a1"].status == "finished"


def test_a_damaged_index_is_rebuilt(tmp_path):
    _exam(tmp_path, "a1", "alice", "normal", "2026-03-01T10:00:00", NEW)
    (tmp_path / ti.INDEX_FILE).parent.mkdir()
    (tmp_path / ti.INDEX_FILE).write_bytes(b"this is not a database" * 100)
    with ti.TraineeIndex(tmp_path) as index:
        assert index.update() == 1
        assert index.exams()[0].trainee == "alice"


@pytest.mark.slow
def test_teach_history_over_real_exams(tmp_path):
    for trainee, who in (("alice", "systematic"), ("alice", "careless"), ("bob", "systematic")):
        proc = _robopatient("teach", "run", "--case", "appendicitis", "--trainee", who, "--fast", "--out",
                            str(tmp_path), "--trainee-id", trainee)
        assert proc.returncode == 0, proc.stderr
    proc = _robopatient("teach", "history", "--data-dir", str(tmp_path), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert [t["trainee"] for t in out["trainees"]] == ["alice", "bob"]
    alice = out["trainees"][0]
    assert len(alice["exams"]) == 2 and alice["exams"][0]["created"] <= alice["exams"][1]["created"]
    careless = alice["exams"][1]
    assert careless["score"] < alice["exams"][0]["score"] and careless["missed"]
    one = _robopatient("teach", "history", "--data-dir", str(tmp_path), "--trainee", "bob")
    assert one.returncode == 0 and "bob: 1 exams" in one.stdout and "alice" not in one.stdout
    none = _robopatient("teach", "history", "--data-dir", str(tmp_path), "--since", "2999-01-01", "--json")
    assert json.loads(none.stdout)["trainees"] == []
    bad = _robopatient("teach", "history", "--data-dir", str(tmp_path), "--since", "yesterday")
    assert bad.returncode == 2 and "yesterday" in bad.stderr


def test_progress_is_plain_lines_off_a_terminal(monkeypatch):
    out = io.StringIO()
    list(progress_mod.progress(range(5), total=5, desc="quick", file=out))
    assert out.getvalue() == ""  # done within DELAY_S: nothing shown
    monkeypatch.setattr(progress_mod, "DELAY_S", 0.0)
    assert list(progress_mod.progress(range(5), total=5, desc="work", file=out)) == list(range(5))
    lines = out.getvalue().splitlines()
    assert lines and "\r" not in out.getvalue() and lines[-1].startswith("work: 100%") and "5/5" in lines[-1]
    monkeypatch.setenv("ROBOPATIENT_PROGRESS", "0")
    out = io.StringIO()
    list(progress_mod.progress(range(5), total=5, desc="work", file=out))
    assert out.getvalue() == ""


@pytest.mark.realtime
def test_bench_history_measures():
    proc = _robopatient("bench", "history", "--exams", "60", "--trainees", "3", "--added", "3", "--repeats", "2",
                        "--json")
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r["rows"] == 60 and r["exams_per_trainee"] == 21 and r["query_trainee_s_median"] < 5.0
