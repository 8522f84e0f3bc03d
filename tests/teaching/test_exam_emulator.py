"""Whole exams on the emulator (virtual clock) through `robopatient teach run`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from robopatient.config import Config
from robopatient.teaching.abdomen import REGIONS, AbdomenMap
from robopatient.teaching.exam_log import list_exams, load_debrief, read_exam_samples

from .conftest import teach, teach_json

AMAP = AbdomenMap.from_config(Config().teaching.abdomen)
KEYS = {"case", "coverage", "tender_regions", "tender_examined_last", "max_force_n", "time_above_limit_s",
        "pain_events", "answer", "duration_s", "score", "verdict", "checklist", "presses", "signs", "path", "force",
        "bands"}


@pytest.fixture(scope="module")
def systematic(tmp_path_factory) -> tuple[Path, dict]:
    return teach_json("--case", "appendicitis", "--trainee", "systematic", "--fast", "--out",
                      str(tmp_path_factory.mktemp("sys")))


def test_systematic_trainee_on_appendicitis(systematic):
    folder, d = systematic
    assert KEYS <= set(d)
    assert d["tender_regions"] == ["right_iliac"]
    assert sorted(d["coverage"]["light"]) == sorted(REGIONS)
    # light palpation hurt at the right iliac fossa: not pressed deeply there (easing off is right)
    assert d["coverage"]["light_hurt"] == ["right_iliac"] and "right_iliac" not in d["coverage"]["deep"]
    assert sorted(d["coverage"]["deep"]) == sorted(d["coverage"]["deep_required"]) == sorted(
        r for r in REGIONS if r != "right_iliac")
    assert d["coverage"]["fraction"] == 1.0
    assert d["coverage"]["light"][-1] == "right_iliac" and d["coverage"]["light"][0] == "left_hypochondrium"
    assert d["tender_examined_last"] is True
    assert d["answer"]["kind"] == "regions" and d["answer"]["regions"] == ["right_iliac"] == [d["answer"]["named"]]
    assert d["answer"]["correct"] and d["answer"]["signs"] == ["percussion", "rovsing"]  # a tap: percussion
    mild = [e for e in d["pain_events"] if e["cause"] == "tenderness"]
    assert mild and all(AMAP.region_at(e["x_mm"], e["y_mm"]) == "right_iliac" == e["region"] for e in mild)
    # Rovsing's sign: pressing the left iliac fossa hurts in the right, named as the sign
    referred = [e for e in d["pain_events"] if e["cause"] == "referred"]
    assert referred and all(e["region"] == "left_iliac" and e["felt_in"] == "right_iliac" and e["sign"] == "rovsing"
                            for e in referred)
    assert d["signs"]["rovsing"] == {"elicited": True, "positive": True}
    assert d["signs"]["rebound"] == {"elicited": False, "positive": False}  # not tested: current teaching
    assert not any(e["kind"] == "rebound" for e in d["pain_events"])
    assert all(c["passed"] for c in d["checklist"])
    assert d["score"] == 100.0 and d["verdict"] == "pass"


def test_exam_folder_holds_samples_events_and_the_debrief(systematic):
    folder, d = systematic
    assert load_debrief(folder)["score"] == d["score"]
    s = read_exam_samples(folder)
    assert {"cop_x_mm", "cop_y_mm", "pain", "cell1_n", "filtered_n", "phase"} <= set(s)
    examining = s["phase"] == "examining"
    assert examining.sum() > 1000 and s["pain"].max() == pytest.approx(d["pain_summary"]["peak"], abs=0.01)
    assert abs(s["filtered_n"][examining].max() - d["max_force_n"]) < 1e-3
    kinds = [json.loads(line)["kind"] for line in (folder / "events.jsonl").read_text().splitlines()]
    assert kinds.count("pain") == len(d["pain_events"]) and "tared" in kinds
    rows = list_exams(folder.parent)
    assert [(r["status"], r["case"], r["score"]) for r in rows] == [("finished", "appendicitis", d["score"])]


@pytest.mark.slow
def test_careless_trainee_scores_clearly_lower_with_reasons(systematic, tmp_path: Path):
    _, good = systematic
    _, d = teach_json("--case", "appendicitis", "--trainee", "careless", "--fast", "--out", str(tmp_path))
    assert d["score"] <= good["score"] - 40 and d["verdict"] == "fail"
    assert d["coverage"]["light"] == [] and len(d["coverage"]["deep"]) < 9
    assert d["max_force_n"] > d["bands"]["safe_limit_n"] and d["time_above_limit_s"] > 1.0
    failed = {c["id"] for c in d["checklist"] if not c["passed"]}
    assert {"light_coverage", "deep_coverage", "away_first", "safe_force", "severe_pain"} <= failed
    assert all(c["tip"] for c in d["checklist"] if not c["passed"])
    assert d["score_parts"]["safe_force"] < 0.5 and d["score_parts"]["away_first"] == 0.0


@pytest.mark.slow
def test_normal_case_no_pain_event_under_light_palpation(tmp_path: Path):
    presses = tmp_path / "light.toml"
    presses.write_text('answer = "none"\n' + "".join(
        f'[[press]]\nregion = "{r}"\nforce_n = 10.0\n' for r in REGIONS), encoding="utf-8")
    _, d = teach_json("--case", "normal", "--trainee", str(presses), "--fast", "--out", str(tmp_path))
    assert sorted(d["coverage"]["light"]) == sorted(REGIONS) and d["coverage"]["deep"] == []
    assert d["pain_events"] == []
    assert d["answer"]["correct"] is True and d["tender_examined_last"] is None
    # the same light palpation on appendicitis does hurt at the right iliac fossa
    _, a = teach_json("--case", "appendicitis", "--trainee", str(presses), "--fast", "--out", str(tmp_path))
    assert a["pain_events"] and {e["region"] for e in a["pain_events"]} == {"right_iliac"}


def test_teach_cases_lists_every_shipped_case():
    proc = teach("cases")
    assert proc.returncode == 0
    names = [line.split()[0] for line in proc.stdout.splitlines()]
    assert {"normal", "appendicitis", "cholecystitis", "diverticulitis", "peritonitis"} <= set(names)


@pytest.mark.slow
def test_bad_inputs_to_teach_run_are_clear_errors(tmp_path: Path):
    proc = teach("run", "--case", "appendix", "--fast", "--out", str(tmp_path))
    assert proc.returncode == 2 and "no such case" in proc.stderr and "Traceback" not in proc.stderr
    proc = teach("run", "--case", "normal", "--trainee", "lazy", "--fast", "--out", str(tmp_path))
    assert proc.returncode == 2 and "unknown trainee" in proc.stderr
    proc = teach("run", "--case", "normal", "--source", "replay", "--out", str(tmp_path))
    assert proc.returncode == 2 and "--path" in proc.stderr
    assert not any(tmp_path.iterdir())  # nothing half-made
