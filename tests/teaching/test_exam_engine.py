"""The exam engine through its API: states, inputs, snapshots, abort, the screens' extras."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.sources import open_source
from robopatient.teaching import exam_log
from robopatient.teaching.abdomen import REGIONS, AbdomenMap
from robopatient.teaching.cases import shipped_cases
from robopatient.teaching.create import new_exam
from robopatient.teaching.machine import ExamState
from robopatient.teaching.scripted_trainee import make_trainee


def make(tmp_path: Path, case: str = "appendicitis"):
    config = Config()
    clock = VirtualClock()
    src = open_source(config, "emulator", clock=clock)
    src.start()
    engine = new_exam(config, src, shipped_cases()[case], clock=clock, data_dir=tmp_path, trainee_id="api")
    return config, clock, src, engine


def run_until(engine, clock, cond, trainee=None, limit: int = 5000) -> None:
    for _ in range(limit):
        if cond():
            return
        engine.step()
        if trainee is not None:
            trainee.poll(engine)
        clock.advance(0.05)
    raise AssertionError("condition never met")


def test_states_snapshots_and_the_debrief_agree(tmp_path: Path):
    config, clock, src, engine = make(tmp_path)
    trainee = make_trainee("systematic", engine.case, AbdomenMap.from_config(config.teaching.abdomen))
    states = []
    engine.add_listener(lambda ev: states.append(ev.data["state"]) if ev.kind == "state" else None)
    engine.start()
    assert engine.snapshot().state == ExamState.READY and engine.snapshot().taring
    engine.answer("right_iliac")  # not now: ignored (logged), the exam goes on
    run_until(engine, clock, lambda: engine.state == ExamState.EXAMINING, trainee)
    run_until(engine, clock, lambda: engine.snapshot().region == "right_iliac" and engine.snapshot().pain > 20,
              trainee)
    snap = engine.snapshot()
    assert snap.cop_mm is not None and snap.body_uv[0] < 1 / 3 and snap.body_uv[1] > 2 / 3  # patient's right, low
    assert snap.level in ("mild", "moderate", "severe") and snap.case_name == "appendicitis"
    with pytest.raises(ValueError, match="not a region"):
        engine.answer("appendix")
    engine.run_virtual(trainee)
    engine.close()
    d = engine.debrief
    assert engine.state == ExamState.DEBRIEF and states == ["ready", "examining", "answering", "debrief"]
    end = engine.snapshot()
    assert end.covered_light == frozenset(d.coverage["light"]) == frozenset(REGIONS)
    assert end.covered_deep == frozenset(d.coverage["deep"])
    assert end.debrief is d
    dd = d.to_dict()
    # appendicitis, examined as taught: no item left out but the response to pain (nothing to respond to)
    assert [c["id"] for c in dd["checklist"]] == ["asked_first", "light_coverage", "deep_coverage", "away_first",
                                                  "tender_last",
                                                  "gentle", "severe_pain", "tender_repeats", "safe_force", "time",
                                                  "conclusion", "signs"]
    assert dd["verdict"] == "pass"
    assert 10 <= len(dd["path"]) <= config.teaching.debrief_points
    assert len(dd["force"]) == config.teaching.debrief_points
    assert set(dd["bands"]) == {"touch_min_n", "light_max_n", "deep_min_n", "safe_limit_n"}
    assert "PASS   score 100/100" in d.summary_text()
    events = [json.loads(x) for x in (engine.folder / exam_log.EVENTS).read_text().splitlines()]
    assert any(e["kind"] == "input" and e.get("ignored") for e in events)


def test_abort_marks_the_exam_and_keeps_its_samples(tmp_path: Path):
    config, clock, src, engine = make(tmp_path)
    trainee = make_trainee("careless", engine.case, AbdomenMap.from_config(config.teaching.abdomen))
    engine.start()
    run_until(engine, clock, lambda: engine.t_s > 2.0, trainee)
    engine.abort()
    engine.step()
    engine.close()
    assert engine.state == ExamState.ABORTED and engine.debrief is None
    mark = json.loads((engine.folder / exam_log.INTERRUPTED).read_text())
    assert mark["reason"] == "aborted" and mark["samples_kept"] > 100
    assert exam_log.list_exams(tmp_path)[0]["status"] == "interrupted"


def test_close_before_the_end_marks_the_exam(tmp_path: Path):
    _, clock, _, engine = make(tmp_path, "normal")
    engine.start()
    for _ in range(50):
        engine.step()
        clock.advance(0.05)
    engine.close()
    assert "closed before it ended" in json.loads((engine.folder / exam_log.INTERRUPTED).read_text())["reason"]


def test_begin_during_the_tare_waits_for_it(tmp_path: Path):
    _, clock, _, engine = make(tmp_path, "normal")
    engine.start()
    engine.begin()
    engine.step()
    assert engine.state == ExamState.READY and engine.taring
    run_until(engine, clock, lambda: engine.state == ExamState.EXAMINING)
    assert not engine.taring
    engine.done()
    engine.step()
    engine.answer(None)
    engine.step()
    assert engine.state == ExamState.DEBRIEF
    assert {k: engine.debrief.answer[k] for k in ("named", "answered", "correct", "kind")} == {
        "named": None, "answered": True, "correct": True, "kind": "none"}
    engine.close()


def test_a_pulled_cable_during_the_exam_is_shown_and_the_exam_goes_on(tmp_path: Path):
    config, clock, src, engine = make(tmp_path)
    trainee = make_trainee("systematic", engine.case, AbdomenMap.from_config(config.teaching.abdomen))
    engine.start()
    run_until(engine, clock, lambda: engine.t_s > 5.0, trainee)
    src.emulator.unplug(1.5)
    links = []
    run_until(engine, clock, lambda: (links.append(engine.snapshot().link) or False) or engine.t_s > 12.0, trainee)
    assert "disconnected" in links and links[-1] == "connected"  # the banner, then back by itself
    engine.run_virtual(trainee)
    engine.close()
    assert engine.state == ExamState.DEBRIEF
    d = engine.debrief.to_dict()
    assert d["answer"]["correct"] and d["pain_summary"]["count"] == len(d["pain_events"]) >= 1
    events = [json.loads(x) for x in (engine.folder / exam_log.EVENTS).read_text().splitlines()]
    states = [e["state"] for e in events if e["kind"] == "link"]
    assert "connected" in states[states.index("disconnected"):]  # lost, then back, in the exam's log
