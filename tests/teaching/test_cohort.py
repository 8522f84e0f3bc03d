"""The simulated cohort and the psychometrics of the verdict."""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest

from robopatient.config import Config
from robopatient.teaching.abdomen import AbdomenMap
from robopatient.teaching.cases import shipped_cases
from robopatient.teaching.cohort import Planned, SimulatedExam, draw_skills, sit_exam
from robopatient.teaching.psychometrics import auc, cronbach_alpha
from robopatient.teaching.scripted_trainee import systematic

from .conftest import teach
from .test_assessment import run_exam

CONFIG = Config()
AMAP = AbdomenMap.from_config(CONFIG.teaching.abdomen)


def test_cronbach_alpha_and_auc_on_known_data():
    rng = np.random.default_rng(0)
    skill = rng.normal(size=500)
    items = np.column_stack([skill + rng.normal(scale=0.5, size=500) for _ in range(6)])
    # six parallel items of reliability 1/(1+0.25): alpha = 6 r / (1 + 5 r) with r = 0.8
    assert cronbach_alpha(items) == pytest.approx(6 * 0.8 / (1 + 5 * 0.8), abs=0.03)
    assert abs(cronbach_alpha(rng.normal(size=(5000, 6)))) < 0.1  # unrelated items
    assert auc([3, 4, 5], [0, 1, 2]) == 1.0 and auc([1, 2], [1, 2]) == 0.5 and auc([0], [1]) == 0.0


@pytest.mark.parametrize("case", ["appendicitis", "cholecystitis", "peritonitis"])
def test_the_simulated_exam_judges_a_trainee_as_the_kiosk_does(case: str, tmp_path: Path):
    """The systematic trainee's presses through the simulator and through the emulator exam:
    the same checklist, the same verdict, scores within a point."""
    trainee = systematic(shipped_cases()[case], AMAP, gentle=False)  # presses only: the simulator has no cough
    kiosk = run_exam(case, trainee, tmp_path)
    exam = SimulatedExam(CONFIG, shipped_cases()[case], AMAP)
    exam.ask()  # the systematic trainee asks first
    presses = trainee.presses
    for p, nxt in zip(presses, [*presses[1:], None]):
        region = AMAP.region_at(p.x_mm, p.y_mm)
        gap = (nxt.start_s - p.end_s) if nxt else 0.5
        exam.press(Planned(region, p.force_n, p.rise_s, p.hold_s, p.release_s), None, gap)
    sim = exam.debrief(trainee.answer).to_dict()
    assert [(i["id"], i["passed"]) for i in sim["checklist"]] == [(i["id"], i["passed"]) for i in kiosk["checklist"]]
    assert sim["verdict"] == kiosk["verdict"] and abs(sim["score"] - kiosk["score"]) <= 1.0
    assert len(sim["presses"]) == len(kiosk["presses"])


def test_novices_and_experts_differ_as_drawn():
    rng = np.random.default_rng(1)
    case = shipped_cases()["appendicitis"]
    scores = {g: [sit_exam(CONFIG, case, AMAP, draw_skills(g, rng), random.Random(i)).score for i in range(12)]
              for g in ("novice", "expert")}
    assert np.mean(scores["expert"]) > np.mean(scores["novice"]) + 15
    assert auc(scores["expert"], scores["novice"]) > 0.85


@pytest.mark.slow
def test_teach_cohort_then_bench_teach_cohort(tmp_path: Path):
    out = tmp_path / "cohort"
    proc = teach("cohort", "--novices", "4", "--experts", "4", "--seed", "3", "--out", str(out),
                 "--cases", "appendicitis,normal")
    assert proc.returncode == 0, proc.stderr
    meta = json.loads((out / "cohort.json").read_text())
    rows = [json.loads(line) for line in (out / "exams.jsonl").read_text().splitlines()]
    assert meta["exams"] == len(rows) == 16 and meta["cases"] == ["appendicitis", "normal"]
    assert {r["group"] for r in rows} == {"novice", "expert"} and all(r["verdict"] in ("pass", "fail") for r in rows)
    again = teach("cohort", "--novices", "4", "--experts", "4", "--seed", "3", "--out", str(out))
    assert again.returncode == 2 and "already holds a cohort" in again.stderr  # never overwritten
    import subprocess
    import sys
    bench = subprocess.run([sys.executable, "-m", "robopatient", "bench", "teach", "--cohort", str(out), "--json"],
                           capture_output=True, text=True, timeout=120)
    assert bench.returncode == 0, bench.stderr
    r = json.loads(bench.stdout)
    assert set(r["pass_rate"]) == {"novice", "expert"} and 0.0 <= r["auc_trainee"] <= 1.0
    assert {i["id"] for i in r["items"]} >= {"light_coverage", "conclusion"}
    assert {v["key"] for v in r["verdicts"]} == {"auc_trainee", "cronbach_alpha", "cohort_minutes"}
    (out / "exams.jsonl").write_text("{not json\n")
    bad = subprocess.run([sys.executable, "-m", "robopatient", "bench", "teach", "--cohort", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "not a readable cohort folder" in bad.stderr
