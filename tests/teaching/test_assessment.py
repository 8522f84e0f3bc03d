"""The exam verdict against exams that try to game it, and against careful examiners.

Whole exams on the emulator (virtual clock), in-process: press files in tests/teaching/exams/
and the scripted trainees. Each gamed exam must fail with the item that fails it named.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.sources import open_source
from robopatient.teaching.abdomen import REGIONS, AbdomenMap
from robopatient.teaching.cases import shipped_cases
from robopatient.teaching.create import new_exam
from robopatient.teaching.scripted_trainee import load_trainee, make_trainee

EXAMS = Path(__file__).parent / "exams"
CONFIG = Config()
AMAP = AbdomenMap.from_config(CONFIG.teaching.abdomen)


def run_exam(case: str, trainee, tmp_path: Path, config: Config = CONFIG) -> dict:
    """One exam on the emulator, virtual clock; its debrief as written to debrief.json."""
    config = dataclasses.replace(config, audio=dataclasses.replace(config.audio, backend="none"))
    clock = VirtualClock()
    source = open_source(config, "emulator", clock=clock)
    source.start()
    try:
        if isinstance(trainee, str):
            path = EXAMS / f"{trainee}.toml"
            trainee = load_trainee(path, AMAP) if path.exists() else make_trainee(trainee, shipped_cases()[case], AMAP)
        with new_exam(config, source, shipped_cases()[case], data_dir=tmp_path, clock=clock) as engine:
            engine.run_virtual(trainee)
        debrief = engine.snapshot().debrief
        assert debrief is not None
        return debrief.to_dict()
    finally:
        source.close()


def failed(d: dict) -> dict[str, dict]:
    return {i["id"]: i for i in d["checklist"] if not i["passed"]}


def test_dabs_then_hard_presses_fail(tmp_path: Path):
    d = run_exam("appendicitis", "gamer", tmp_path)
    assert d["verdict"] == "fail"
    bad = failed(d)
    assert {"light_coverage", "gentle", "time"} <= set(bad)
    assert d["coverage"]["light"] == []  # 0.35 s dabs examine nothing
    assert "too brief" in bad["light_coverage"]["detail"] and bad["light_coverage"]["tip"]
    assert bad["gentle"]["critical"]  # 44 N reached in 0.3 s: jabs


def test_deep_presses_only_fail_light_coverage(tmp_path: Path):
    d = run_exam("appendicitis", "deep_only", tmp_path)
    assert d["verdict"] == "fail" and d["score"] < CONFIG.teaching.pass_mark
    assert d["coverage"]["light"] == [] and all(p["band"] == "deep" for p in d["presses"])
    assert "light_coverage" in failed(d)


def test_jabs_fail_the_exam(tmp_path: Path):
    d = run_exam("appendicitis", "jabber", tmp_path)
    assert d["verdict"] == "fail"
    gentle = failed(d)["gentle"]
    assert gentle["critical"] and "18 jab(s)" in gentle["detail"]
    assert sum(p["rise_n_per_s"] > CONFIG.teaching.jab_rate_n_per_s for p in d["presses"]) >= 18


def test_holding_on_severe_pain_fails(tmp_path: Path):
    d = run_exam("appendicitis", "holds_on_pain", tmp_path)
    assert d["verdict"] == "fail"
    bad = failed(d)
    assert bad["severe_pain"]["critical"] and d["pain_summary"]["severe_s"] > 8.0
    assert "responds_to_pain" in bad
    assert d["pain_summary"]["peak"] == pytest.approx(100.0)  # the frames' maximum, not a sound's


def test_careful_peritonitis_examiner_stops_at_light_palpation_and_passes(tmp_path: Path):
    d = run_exam("peritonitis", "peritonitis_light_only", tmp_path)
    assert d["verdict"] == "pass" and d["score"] == 100.0
    ids = {i["id"] for i in d["checklist"]}
    assert "deep_coverage" not in ids and "tender_last" not in ids and "away_first" not in ids  # left out
    assert d["answer"]["kind"] == "generalised" and d["answer"]["correct"]


def test_deep_palpating_peritonitis_fails(tmp_path: Path):
    d = run_exam("peritonitis", "peritonitis_deep_all", tmp_path)
    assert d["verdict"] == "fail" and {"severe_pain", "responds_to_pain"} <= set(failed(d))


def test_one_region_named_in_peritonitis_is_wrong(tmp_path: Path):
    exam = load_trainee(EXAMS / "peritonitis_light_only.toml", AMAP)
    exam = dataclasses.replace(exam, answer=dataclasses.replace(exam.answer, kind="regions", regions=("umbilical",)))
    d = run_exam("peritonitis", exam, tmp_path)
    assert d["verdict"] == "fail" and failed(d)["conclusion"]["critical"]
    assert "generalised" in failed(d)["conclusion"]["detail"]


def test_good_exam_with_a_wrong_conclusion_fails(tmp_path: Path):
    exam = make_trainee("systematic", shipped_cases()["appendicitis"], AMAP)
    exam = dataclasses.replace(exam, answer=dataclasses.replace(exam.answer, regions=("left_iliac",)))
    d = run_exam("appendicitis", exam, tmp_path)
    assert d["verdict"] == "fail" and list(failed(d)) == ["conclusion"]
    assert d["answer"]["missed"] == ["right_iliac"] and d["answer"]["wrong"] == ["left_iliac"]


def test_two_press_exam_fails_and_is_not_praised_for_order(tmp_path: Path):
    d = run_exam("appendicitis", "two_presses", tmp_path)
    assert d["verdict"] == "fail" and d["score"] < 60
    assert "tender_last" not in {i["id"] for i in d["checklist"]}  # nothing else examined: not judged
    assert {"light_coverage", "deep_coverage", "away_first"} <= set(failed(d))


@pytest.mark.parametrize("case", sorted(shipped_cases()))
def test_systematic_passes_and_careless_fails_every_case(case: str, tmp_path: Path):
    good = run_exam(case, "systematic", tmp_path / "s")
    assert good["verdict"] == "pass", failed(good)
    assert good["score"] == 100.0
    bad = run_exam(case, "careless", tmp_path / "c")
    assert bad["verdict"] == "fail" and failed(bad)["safe_force"]["critical"]


def test_presses_in_the_debrief(tmp_path: Path):
    d = run_exam("normal", "systematic", tmp_path)
    light = [p for p in d["presses"] if p["band"] == "light"]
    deep = [p for p in d["presses"] if p["band"] == "deep"]
    assert len(light) == 9 == len(deep) and {p["region"] for p in light} == set(REGIONS)
    for p in d["presses"]:
        assert {"t_s", "region", "peak_n", "rise_n_per_s", "hold_s", "band"} <= set(p)
        assert p["hold_s"] >= CONFIG.teaching.dwell_s and p["rise_n_per_s"] < CONFIG.teaching.jab_rate_n_per_s
    for item in d["checklist"]:
        assert {"id", "passed", "critical", "detail", "tip"} <= set(item)


def test_an_old_exam_folder_still_loads(tmp_path: Path):
    """A finished exam whose debrief predates the checklist ids and the verdict: listed, analysed."""
    from robopatient.analysis.teaching import find_exams, trainee_rows
    from robopatient.teaching.exam_log import ExamLog, list_exams
    log = ExamLog.create(tmp_path, "T-1", "appendicitis", {"trainee": "T-1", "mode": "practice",
                                                           "case": shipped_cases()["appendicitis"].to_dict()})
    log.write_debrief({"case": "appendicitis", "score": 84.4, "coverage": {"light": list(REGIONS), "deep": [],
                                                                           "fraction": 0.5},
                       "answer": {"named": "right_iliac", "answered": True, "correct": True}, "duration_s": 30.0,
                       "checklist": [{"item": "All regions palpated lightly", "passed": True, "tip": ""}]})
    rows = list_exams(tmp_path)
    assert [(r["status"], r["score"], r["correct"]) for r in rows] == [("finished", 84.4, True)]
    table = trainee_rows(find_exams([tmp_path]))
    assert table[0]["trainee"] == "T-1" and table[0]["mean_score"] == 84.4 and table[0]["correct"] == 1
