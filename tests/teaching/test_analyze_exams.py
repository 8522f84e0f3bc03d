"""`robopatient analyze` reads teaching exams: a per-trainee table in the report and its JSON."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from robopatient.teaching import exam_log

from .conftest import teach_json

pytestmark = pytest.mark.slow  # exams and a study session run as commands, then analysed


def analyze(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robopatient", "analyze", *args], capture_output=True, text=True,
                          timeout=300)


def test_per_trainee_table_from_exams_and_a_study_session(tmp_path: Path):
    data = tmp_path / "robopatient-data"
    scores = {}
    for trainee, style, case in (("ana", "systematic", "appendicitis"), ("ana", "careless", "normal"),
                                 ("ben", "careless", "appendicitis")):
        _, d = teach_json("--case", case, "--trainee", style, "--fast", "--trainee-id", trainee,
                          "--out", str(data / "exams"))
        scores.setdefault(trainee, []).append(d["score"])
    # an exam cut short: a folder without debrief (as a crash leaves it)
    cut, _ = teach_json("--case", "normal", "--trainee", "careless", "--fast", "--trainee-id", "ben",
                        "--out", str(data / "exams"))
    (cut / exam_log.DEBRIEF).unlink()
    cfg = tmp_path / "short.toml"
    cfg.write_text("[session]\nfamiliarisation_trials = 1\ntrials_per_voice = 6\nblock_size = 3\n"
                   "break_after_trial = 0\nvoice_break_s = 2.0\n[learning]\nagent = \"thompson\"\n")
    run = subprocess.run([sys.executable, "-m", "robopatient", "session", "run", "--config", str(cfg), "--autopilot",
                          "parametric", "--participant", "P4", "--fast", "--quiet", "--out", str(data / "sessions")],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr

    proc = analyze(str(data), "--out", str(tmp_path / "report"), "--json")
    assert proc.returncode == 0, proc.stderr
    head = json.loads(proc.stdout)
    assert head["n_sessions"] == 2  # the study session's two voices are still analysed
    t = {r["trainee"]: r for r in head["teaching"]["trainees"]}
    assert head["teaching"]["n_exams"] == 4
    assert t["ana"]["exams"] == 2 and t["ana"]["finished"] == 2 and t["ana"]["cases"] == "appendicitis, normal"
    assert t["ana"]["mean_score"] == round(sum(scores["ana"]) / 2, 2) and t["ana"]["best_score"] == max(scores["ana"])
    assert t["ben"]["exams"] == 2 and t["ben"]["finished"] == 1 and t["ben"]["interrupted"] == 1
    assert t["ben"]["last_score"] == scores["ben"][0]
    html = (tmp_path / "report" / "report.html").read_text()
    assert "Teaching exams" in html and "ana" in html and "interrupted" in html
    with open(tmp_path / "report" / "tables" / "trainees.csv") as f:
        assert [r["trainee"] for r in csv.DictReader(f)] == ["ana", "ben"]
    # analysis only reads: the cut exam is reported, not marked on disk
    assert not (cut / exam_log.INTERRUPTED).exists()


def test_a_folder_of_exams_only(tmp_path: Path):
    teach_json("--case", "normal", "--trainee", "systematic", "--fast", "--trainee-id", "cy",
               "--out", str(tmp_path / "e"))
    proc = analyze(str(tmp_path / "e"), "--out", str(tmp_path / "r"))
    assert proc.returncode == 0, proc.stderr
    assert "0 sessions" in proc.stdout and "1 teaching exams" in proc.stdout
    empty = tmp_path / "empty"
    empty.mkdir()
    proc = analyze(str(empty), "--out", str(tmp_path / "r2"))
    assert proc.returncode == 2 and "no sessions found" in proc.stderr
