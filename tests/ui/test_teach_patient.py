"""Asking the patient on the exam screen (where does it hurt, breathe in, cough: buttons and keys),
the history and the captions, and the console's bands from an examiner's exams."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from PySide6.QtCore import Qt

from robopatient.teaching.abdomen import AbdomenMap
from robopatient.teaching.calibration import calibrate
from robopatient.teaching.scripted_trainee import load_trainee
from robopatient.ui.teach.controller import today_rows
from robopatient.ui.teach.flow import Screen

from ..teaching.test_calibration import examiner_file, play
from .test_teach_kiosk import render, step, tap, teach, teach_config  # noqa: F401  (teach: the kiosk fixture)


def test_the_trainee_asks_breathes_and_coughs_by_button_and_key(qtbot, teach, screenshots):  # noqa: F811
    c = teach()
    c.tick()
    tap(qtbot, c.trainee, "case:cholecystitis")
    assert c.flow.screen is Screen.EXAM
    step(c, 2.5)  # the tare
    c.tick()
    render(c.trainee)
    assert any("46-year-old female" in t for t in c.trainee.texts)  # the history, at the start
    tap(qtbot, c.trainee, "ask")
    step(c, 0.3)
    snap = c.engine.snapshot()
    assert c.engine.asks and snap.pointing == ("right_hypochondrium",)
    assert c.trainee.view.map.tender == frozenset({"right_hypochondrium"})  # the map highlights it
    render(c.trainee)
    assert any("under my ribs on the right" in t for t in c.trainee.texts)
    render(c.trainee).save(str(screenshots / "teach-exam-asked.png"))
    # hold the hand under the right costal margin (the demo surface) and breathe in by key
    x, y = AbdomenMap.from_config(c.config.teaching.abdomen).landmark_mm("right_costal_mcl")
    c.live_profile.set_pressed(True, x, y)
    step(c, 0.8)
    qtbot.keyClick(c.trainee, Qt.Key_B)
    step(c, 2.5)
    snap = c.engine.snapshot()
    murphy = [r for r in c.engine.sign_records if r["sign"] == "murphy"]
    assert murphy and murphy[0]["site"] == "gallbladder"
    c.live_profile.set_pressed(False)
    step(c, 0.5)
    tap(qtbot, c.trainee, "cough")
    step(c, 0.5)
    coughs = [r for r in c.engine.sign_records if r["sign"] == "cough"]
    assert len(coughs) == 1 and not coughs[0]["positive"]  # no cough tenderness in this case
    render(c.trainee)
    assert "The patient coughs: no pain" in c.trainee.texts
    qtbot.keyClick(c.trainee, Qt.Key_C)
    step(c, 0.3)
    assert len([r for r in c.engine.sign_records if r["sign"] == "cough"]) == 2


def test_history_hidden_in_assessment_when_the_instructor_says_so(qtbot, teach):  # noqa: F811
    cfg = teach_config()
    cfg = dataclasses.replace(cfg, teaching=dataclasses.replace(cfg.teaching, history_in_assessment=False))
    c = teach(cfg)
    c.console.set_next_exam(case="appendicitis", mode="assessment")
    c.tick()
    tap(qtbot, c.trainee, "start")
    step(c, 2.5)
    c.tick()
    render(c.trainee)
    assert c.flow.screen is Screen.EXAM and c._history() == ""
    assert not any("22-year-old" in t for t in c.trainee.texts)


def test_console_calibrates_the_bands_from_the_selected_exams(qtbot, teach, tmp_path: Path):  # noqa: F811
    c = teach()
    engine = play(c.config, c.data_dir, "normal", load_trainee(examiner_file(tmp_path, 1.5), AbdomenMap()))
    c.console.set_exams(today_rows(c.data_dir, time.strftime("%Y-%m-%d")))
    c.console.table.selectAll()
    assert c.console.selected_folders() == [str(engine.folder)]
    c.console.bands_button.click()
    expected = calibrate([engine.folder])
    t = c.config.teaching
    assert (t.light_max_n, t.safe_limit_n) == (round(expected.light_max_n, 3), round(expected.safe_limit_n, 3))
    assert c.bands.safe_limit_n == t.safe_limit_n and (c.data_dir / "phantom-bands.toml").is_file()
    assert "Bands calibrated" in c.console.message.text()
    c.console.table.clearSelection()
    c.console.bands_button.click()
    assert "Select the examiner's exams" in c.console.message.text()
