"""A trainee's progress in the teaching kiosk: the one line on the debrief screen, the instructor's
trainee page (score over time, recurring misses, past debriefs), and the exam's xAPI statements in
the outbox while the LRS cannot be reached (offscreen windows, emulator on a virtual clock)."""

from __future__ import annotations

import dataclasses
import json

import pytest
from PySide6.QtCore import Qt

from robopatient.clock import VirtualClock
from robopatient.config import Config, XapiConfig
from robopatient.records.outbox import Outbox
from robopatient.sources import open_source
from robopatient.teaching.scripted_trainee import make_trainee
from robopatient.ui.teach.controller import TeachController
from robopatient.ui.teach.flow import Screen


def _past_exam(data, name: str, score: float, missed_force: bool) -> None:
    folder = data / name
    folder.mkdir(parents=True)
    (folder / "exam.json").write_text(json.dumps({
        "schema": "robopatient.exam/1", "trainee": "T-17", "mode": "practice",
        "created": f"2026-01-0{name[-1]}T09:00:00", "case": {"name": "normal", "title": "Normal abdomen"},
        "host": {"node": "kiosk"}}))
    (folder / "debrief.json").write_text(json.dumps({
        "score": score, "verdict": "fail" if missed_force else "pass", "duration_s": 60.0,
        "checklist": [{"id": "force_safe", "passed": not missed_force, "critical": True,
                       "detail": "Force within the safe limit", "tip": "press no harder than needed"}]}))


# Real time (the pacer at 40x, the xAPI sender's retries), and on two workers it hung twice: the
# sender thread's garbage collection freed Qt objects while the UI thread deleted widgets.
@pytest.mark.realtime
def test_progress_line_trainee_page_and_outbox(qtbot, tmp_path, screenshots, monkeypatch):
    from robopatient.audio import open_player

    data = tmp_path / "exams"
    _past_exam(data, "past1", 40.0, True)
    _past_exam(data, "past2", 50.0, True)
    _past_exam(data, "past3", 60.0, False)
    monkeypatch.setenv("ROBOPATIENT_XAPI_PASSWORD", "kiosk-secret")
    cfg = Config()
    config = dataclasses.replace(cfg, audio=dataclasses.replace(cfg.audio, backend="none"), records=dataclasses.replace(
        cfg.records, xapi=XapiConfig(endpoint="http://127.0.0.1:9/xAPI/", username="kiosk", timeout_s=1.0)))
    clock = VirtualClock()
    source = open_source(config, "emulator", clock=clock)
    source.start()
    player = open_player(config.audio)
    ref: list = []
    c = TeachController(config, source, player, clock=clock, data_dir=data, kiosk=True, speed=40.0,
                        trainee_factory=lambda case: make_trainee("systematic", case, ref[0].abdomen))
    ref.append(c)
    try:
        c.show(windowed=True)
        assert c.xapi_sender is not None and c.streams is None  # xAPI configured, LSL not
        c.console.set_next_exam(case="appendicitis", trainee="T-17")
        c.tick()
        qtbot.mouseClick(c.trainee, Qt.LeftButton, pos=c.trainee.centre_of("start").toPoint())
        engine = c.engine
        qtbot.waitUntil(lambda: c.tick() or c.flow.screen is Screen.DEBRIEF, timeout=120_000)
        qtbot.waitUntil(lambda: bool(c.progress_line), timeout=30_000)
        c.tick()
        score = json.loads((engine.folder / "debrief.json").read_text())["score"]
        line = c.trainee.view.progress
        assert line.startswith(f"Score {score:.0f}: ") and "your average of 50 over 3 earlier exams" in line
        c.trainee.prepare_frames()
        c.trainee.repaint()
        c.trainee.grab().save(str(screenshots / "teach-debrief-progress.png"))

        page = c.console.open_trainee("T-17")
        assert page is not None and [y for _, y in page.points] == [40.0, 50.0, 60.0, score]
        assert "Force within the safe limit (2 of 4) - critical" in page.recurring.text()
        page.grab().save(str(screenshots / "teach-trainee-page.png"))
        dialog = page.open_exam(3)  # the exam just taken: its debrief, one click away
        assert dialog is not None and "Debrief: Acute appendicitis" in (dialog.view.grab() and dialog.view.texts)
        assert page.open_exam(0) is None  # a hand-made debrief without the drawing's fields: refused, shown
        assert "not a debrief" in c.console.message.text()
        assert c.console.open_trainee("nobody") is None and "No exams" in c.console.message.text()

        # The LRS is not there: every ended exam's statements wait in the outbox.
        qtbot.waitUntil(lambda: len(Outbox(data).waiting()) == 8, timeout=30_000)
        assert c.xapi_sender.last is not None and c.xapi_sender.last.waiting == 8 and c.xapi_sender.last.error
    finally:
        c.dispose()
        source.close()
        player.close()
    assert not c.xapi_sender._thread.is_alive()
