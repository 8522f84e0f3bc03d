"""`robopatient analyze` on exam folders anyone could hand over: time linear in the number of
exams, ids that a spreadsheet would run as formulas written as text, one malformed exam skipped
and named (the report still made), ids starting with '.' kept visible."""

from __future__ import annotations

import csv
import json
import shutil
import time
from pathlib import Path

import pytest

from robopatient import cli
from robopatient.teaching import exam_log


def teach_json(*args: str) -> tuple[Path, dict]:
    """(exam folder, debrief) of `teach run ... --json`."""
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-m", "robopatient", "teach", "run", *args, "--json"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    # --json: stdout holds only the debrief; the exam folder is named on stderr.
    folder = next(line for line in proc.stderr.splitlines() if line.startswith("EXAM "))
    return Path(folder.split(" ", 1)[1]), json.loads(proc.stdout)


@pytest.fixture(scope="module")
def one_exam(tmp_path_factory) -> Path:
    folder, _ = teach_json("--case", "normal", "--trainee", "systematic", "--fast", "--trainee-id", "base",
                           "--out", str(tmp_path_factory.mktemp("one")))
    return folder


def _copies(one_exam: Path, data: Path, trainees: list[str]) -> None:
    for i, trainee in enumerate(trainees):
        folder = data / f"exam-{i:04d}"
        shutil.copytree(one_exam, folder)
        meta = json.loads((folder / exam_log.META).read_text())
        meta.update(trainee=trainee, created=f"2026-01-01T10:{i // 60 % 60:02d}:{i % 60:02d}")
        (folder / exam_log.META).write_text(json.dumps(meta))


def _analyze(data: Path, out: Path, capsys) -> tuple[int, str]:
    rc = cli.main(["analyze", str(data), "--out", str(out)])
    return rc, capsys.readouterr().err


@pytest.mark.realtime
def test_analyze_time_is_linear_in_the_number_of_exams(one_exam, tmp_path, capsys):
    times = {}
    for n in (100, 300):
        _copies(one_exam, tmp_path / f"d{n}", [f"t{i % 40}" for i in range(n)])
        best = float("inf")
        for rep in range(2):  # the faster of two: a stall of the machine is not the program
            t0 = time.perf_counter()
            rc, err = _analyze(tmp_path / f"d{n}", tmp_path / f"r{n}-{rep}", capsys)
            best = min(best, time.perf_counter() - t0)
            assert rc == 0, err
        times[n] = best
    ratio = times[300] / times[100]
    print(f"\nanalyze: 100 exams {times[100]:.2f} s, 300 exams {times[300]:.2f} s, ratio {ratio:.2f}")
    assert ratio < 4.0  # linear: 3; listing the data folder once per exam made it ~9


FORMULAS = ['=HYPERLINK("http://example.com","click")', "@SUM(A1)", "+1+2", "-2+3", "\tx"]


def test_ids_a_spreadsheet_would_run_are_written_as_text(one_exam, tmp_path, capsys):
    _copies(one_exam, tmp_path / "d", FORMULAS)
    rc, err = _analyze(tmp_path / "d", tmp_path / "r", capsys)
    assert rc == 0, err
    for table in ("exams.csv", "trainees.csv"):
        with open(tmp_path / "r" / "tables" / table, newline="") as f:
            cells = {r["trainee"] for r in csv.DictReader(f)}
        assert cells == {"'" + t for t in FORMULAS}, (table, cells)


def test_one_malformed_exam_is_skipped_and_named_and_the_report_is_made(one_exam, tmp_path, capsys):
    _copies(one_exam, tmp_path / "d", ["ana", "ben"])
    bad = tmp_path / "d" / "exam-0001" / exam_log.META
    bad.write_text(json.dumps({"schema": exam_log.SCHEMA, "pid": 1, "case": "x"}))
    rc, err = _analyze(tmp_path / "d", tmp_path / "r", capsys)
    assert rc == 0 and str(bad) in err and "Traceback" not in err, err
    with open(tmp_path / "r" / "tables" / "trainees.csv", newline="") as f:
        assert [r["trainee"] for r in csv.DictReader(f)] == ["ana"]


@pytest.mark.slow
def test_an_id_starting_with_a_dot_gives_a_visible_exam(tmp_path, capsys):
    folder, _ = teach_json("--case", "normal", "--trainee", "careless", "--fast", "--trainee-id", ".hidden",
                           "--out", str(tmp_path / "e"))
    assert not folder.name.startswith(".")
    assert [r["trainee"] for r in exam_log.list_exams(tmp_path / "e")] == [".hidden"]
    rc, err = _analyze(tmp_path / "e", tmp_path / "r", capsys)
    assert rc == 0, err
    with open(tmp_path / "r" / "tables" / "trainees.csv", newline="") as f:
        assert [r["trainee"] for r in csv.DictReader(f)] == [".hidden"]
