"""The teaching kiosk end to end: the real exam engine, the emulator, the trainee screen and the
instructor console offscreen, on a virtual clock stepped by the test (or paced with a scripted trainee)."""

from __future__ import annotations

import csv
import dataclasses
import json

import pytest
from PySide6.QtCore import QPoint, Qt

from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.sources import open_source
from robopatient.sources.profiles import LiveProfile
from robopatient.teaching.abdomen import REGIONS
from robopatient.teaching.exam import ExamState
from robopatient.ui.debrief_paint import debrief_lines
from robopatient.ui.teach_console import SURPRISE
from robopatient.ui.teach_controller import TeachController
from robopatient.ui.trainee_flow import Screen


def teach_config(**kiosk) -> Config:
    cfg = Config()
    return dataclasses.replace(cfg, audio=dataclasses.replace(cfg.audio, backend="none"),
                               kiosk=dataclasses.replace(cfg.kiosk, **kiosk))


class Wall:
    """The idle timer's clock, moved by the test."""

    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def teach(qtbot, tmp_path):
    made = []

    def make(config: Config | None = None, *, live: bool = True, trainee_factory=None, speed: float = 0.0,
             wall=None) -> TeachController:
        from robopatient.audio import open_player
        config = config or teach_config()
        clock = VirtualClock()
        profile = LiveProfile(press_target_n=30.0, rise_tau_s=0.1, fall_tau_s=0.05,
                              cell_positions_mm=config.plate.cell_positions_mm) if live else None
        source = open_source(config, "emulator", profile=profile, clock=clock)
        source.start()
        player = open_player(config.audio)
        c = TeachController(config, source, player, clock=clock, live_profile=profile, data_dir=tmp_path / "exams",
                            kiosk=True, speed=speed, trainee_factory=trainee_factory, wall=wall or Wall())
        c.show(windowed=True)
        made.append((c, source, player))
        return c

    yield make
    for c, source, player in made:
        c.dispose()
        source.close()
        player.close()


def step(c: TeachController, seconds: float) -> None:
    """Run the exam engine for `seconds` of virtual time, then one display tick."""
    n = int(round(seconds / c.config.teaching.virtual_step_s))
    for _ in range(n):
        if c.engine is None or c.engine.state in (ExamState.DEBRIEF, ExamState.ABORTED):
            break
        c.engine.run_virtual(max_steps=1)
    c.tick()


def tap(qtbot, window, key: str) -> None:
    pos = window.centre_of(key).toPoint()
    qtbot.mousePress(window, Qt.LeftButton, pos=pos)
    qtbot.mouseRelease(window, Qt.LeftButton, pos=pos)


def render(window):
    window.prepare_frames()
    window.repaint()
    return window.grab().toImage()


def test_a_demo_exam_played_with_the_mouse_on_the_map(qtbot, teach, screenshots, px):
    c = teach()
    c.tick()
    start = render(c.trainee)
    start.save(str(screenshots / "teach-start.png"))
    assert c.flow.screen is Screen.START and "Surprise me" in c.trainee.texts
    tap(qtbot, c.trainee, "case:appendicitis")
    assert c.flow.screen is Screen.EXAM and c.engine is not None
    step(c, 2.5)  # the tare
    pressed = ("left_iliac", "umbilical", "right_iliac")
    for region in pressed:
        c.tick()
        pos = c.trainee.centre_of(f"region:{region}").toPoint()
        qtbot.mousePress(c.trainee, Qt.LeftButton, pos=pos)
        step(c, 1.2)
        snap = c.engine.snapshot()
        assert snap.region == region, (region, snap.region, snap.cop_mm)
        assert c.trainee.view.map.hand_uv is not None
        qtbot.mouseRelease(c.trainee, Qt.LeftButton, pos=pos)
        step(c, 0.6)
    exam = render(c.trainee)
    exam.save(str(screenshots / "teach-exam.png"))
    covered = c.engine.snapshot().covered_light | c.engine.snapshot().covered_deep
    assert set(pressed) <= covered
    tap(qtbot, c.trainee, "done")
    step(c, 0.2)
    assert c.flow.screen is Screen.ANSWER
    answer = render(c.trainee)
    answer.save(str(screenshots / "teach-answer.png"))
    assert "Where does it hurt?" in c.trainee.texts
    tap(qtbot, c.trainee, "region:right_iliac")
    step(c, 0.2)
    assert c.flow.screen is Screen.DEBRIEF
    d = c.engine.snapshot().debrief.to_dict()
    assert d["answer"]["named"] == "right_iliac" and d["answer"]["correct"]
    c.tick()
    debrief = render(c.trainee)
    debrief.save(str(screenshots / "teach-debrief.png"))
    on_disk = json.loads((c.engine.folder / "debrief.json").read_text())
    for line in debrief_lines(on_disk).values():  # the screen says what the engine wrote
        assert line in c.trainee.texts, line
    c.tick_slow()
    assert c.console.table.rowCount() == 1
    c.console.grab().save(str(screenshots / "teach-console.png"))
    arrays = [px.image_array(i) for i in (start, exam, answer, debrief)]
    for a in arrays:
        assert px.distinct_colours(a) > 30
    for i in range(len(arrays)):
        for j in range(i + 1, len(arrays)):
            assert px.changed_fraction(arrays[i], arrays[j]) > 0.05, (i, j)
