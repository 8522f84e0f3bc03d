"""The teaching kiosk end to end: the real exam engine, the emulator, the trainee screen and the
instructor console offscreen, on a virtual clock stepped by the test (or paced with a scripted trainee)."""

from __future__ import annotations

import csv
import dataclasses
import json

import pytest
from PySide6.QtCore import Qt

from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.sources import open_source
from robopatient.sources.emulator.profiles import LiveProfile
from robopatient.teaching.abdomen import REGIONS
from robopatient.teaching.machine import ExamState
from robopatient.ui.teach.controller import TeachController
from robopatient.ui.teach.debrief_paint import debrief_lines
from robopatient.ui.teach.flow import Screen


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
    assert "Where did you find the abdomen tender?" in c.trainee.texts
    tap(qtbot, c.trainee, "region:right_iliac")
    tap(qtbot, c.trainee, "confirm")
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


def systematic_factory(c_ref: list):
    from robopatient.teaching.scripted_trainee import make_trainee

    def factory(case):
        return make_trainee("systematic", case, c_ref[0].abdomen)
    return factory


def test_a_whole_scripted_exam_through_the_windows(qtbot, teach, screenshots, px, tmp_path):
    ref: list = []
    c = teach(live=False, trainee_factory=systematic_factory(ref), speed=40.0)
    ref.append(c)
    screens = set()
    c.console.set_next_exam(case="appendicitis", trainee="T-17")
    c.tick()
    qtbot.mouseClick(c.trainee, Qt.LeftButton, pos=c.trainee.centre_of("start").toPoint())
    engine = c.engine
    qtbot.waitUntil(lambda: screens.add(c.trainee.view.screen) or c.flow.screen is Screen.DEBRIEF, timeout=120_000)
    c.tick()
    c.tick_slow()
    assert not engine.snapshot().error and c.pacer is not None and c.pacer.error is None
    d = json.loads((engine.folder / "debrief.json").read_text())
    assert d["trainee"] == "T-17" and d["answer"]["correct"] and d["verdict"] == "pass"
    assert set(d["coverage"]["deep"]) == set(d["coverage"]["deep_required"]) == set(REGIONS) - {"right_iliac"}
    assert c.trainee.view.debrief["score"] == d["score"]
    assert {Screen.START, Screen.EXAM, Screen.DEBRIEF} <= screens  # on the display on the way
    row = c.console.rows[-1]
    assert (row.trainee, row.case, row.score, row.deep) == ("T-17", "Acute appendicitis", f"{d['score']:.0f} / 100", 8)
    c.console.grab().save(str(screenshots / "teach-console-after-exam.png"))
    # The table as CSV: what the instructor exports.
    out = tmp_path / "today.csv"
    assert c.console.export_csv(out)
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and rows[0]["trainee"] == "T-17" and rows[0]["folder"] == str(engine.folder)
    assert rows[0]["deep_regions"] == "8" and float(rows[0]["duration_s"]) == pytest.approx(d["duration_s"], abs=0.1)
    # A past debrief opens drawn as the trainee saw it.
    dialog = c.console.open_row(0)
    dialog.view.grab()
    assert "Debrief: Acute appendicitis" in dialog.view.texts
    assert debrief_lines(d)["force"] in dialog.view.texts
    dialog.close()


def test_assessment_hides_the_map_and_the_case_until_the_debrief(qtbot, teach):
    ref: list = []
    c = teach(live=False, trainee_factory=systematic_factory(ref), speed=0.0)
    ref.append(c)
    c.console.set_next_exam(case="cholecystitis", mode="assessment")
    c.tick()
    tap(qtbot, c.trainee, "start")
    trainee = c.trainee_factory(c.cases["cholecystitis"])
    for _ in range(200):  # through the tare into the exam
        c.engine.run_virtual(trainee, max_steps=1)
    c.tick()
    render(c.trainee)
    v = c.trainee.view
    assert v.screen is Screen.EXAM and not v.show_map and v.case_title == ""
    assert "Acute cholecystitis" not in c.trainee.texts
    c.engine.run_virtual(trainee)
    c.tick()
    render(c.trainee)
    assert c.flow.screen is Screen.DEBRIEF and "Debrief: Acute cholecystitis" in c.trainee.texts


def test_idle_returns_to_start_and_the_next_exam_starts_clean(qtbot, teach):
    wall = Wall()
    c = teach(teach_config(idle_return_s=30.0), wall=wall)
    c.tick()
    tap(qtbot, c.trainee, "case:appendicitis")
    step(c, 2.5)
    c.live_profile.set_pressed(True, *c.abdomen.region_centre_mm("epigastric"))
    step(c, 1.0)
    first = c.engine
    wall.t += 31.0  # a hand on the plate is a trainee: no return while pressing
    step(c, 0.1)
    assert c.flow.screen is Screen.EXAM
    c.live_profile.set_pressed(False)
    step(c, 1.0)
    tap(qtbot, c.trainee, "done")
    step(c, 0.2)
    tap(qtbot, c.trainee, "none")
    step(c, 0.2)
    assert c.flow.screen is Screen.DEBRIEF and c.trainee.view.idle_left_s == pytest.approx(30.0, abs=0.5)
    wall.t += 29.0
    c.tick()
    assert c.flow.screen is Screen.DEBRIEF
    wall.t += 2.0
    c.tick()
    assert c.flow.screen is Screen.START and c.engine is None  # off someone's debrief
    assert c.console.rows and c.console.rows[-1].folder == str(first.folder)
    # The next trainee: a new exam, nothing carried over.
    tap(qtbot, c.trainee, "surprise")
    assert c.engine is not None and c.engine is not first and c.engine.folder != first.folder
    step(c, 0.2)
    assert c.trainee.view.debrief is None and not c.trainee.view.map.light and not c.trainee.view.map.deep
    assert c.hidden  # a surprise case is not named


def test_an_exam_left_half_done_is_aborted_and_marked(qtbot, teach):
    from robopatient.teaching.exam_log import list_exams
    wall = Wall()
    c = teach(teach_config(idle_return_s=20.0), wall=wall)
    c.tick()
    tap(qtbot, c.trainee, "case:normal")
    step(c, 2.5)
    folder = c.engine.folder
    wall.t += 21.0
    c.tick()
    assert c.flow.screen is Screen.START and c.engine is None
    for t in c._closing:
        t.join(5.0)
    status = {r["folder"]: r["status"] for r in list_exams(folder.parent)}
    assert status[str(folder)] == "interrupted"
    assert not c.console.rows  # not a finished exam


def test_the_days_table_comes_back_after_a_restart_and_bad_debriefs_are_refused(qtbot, teach, tmp_path):
    ref: list = []
    c = teach(live=False, trainee_factory=systematic_factory(ref), speed=0.0)
    ref.append(c)
    c.console.set_next_exam(case="diverticulitis")
    c.tick()
    tap(qtbot, c.trainee, "start")
    c.engine.run_virtual(c.trainee_factory(c.cases["diverticulitis"]))
    c.tick()
    folder = c.engine.folder
    again = teach(live=False)
    assert [r.folder for r in again.console.rows] == [str(folder)]
    assert again.console.rows[0].case == "Acute diverticulitis"
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "debrief.json").write_text("{not json")
    assert again.console.open_debrief(bad) is None
    assert "cannot read" in again.console.message.text()
    (bad / "debrief.json").write_text('{"score": 3}')
    assert again.console.open_debrief(bad / "debrief.json") is None and "not a debrief" in again.console.message.text()
    assert not again.console.export_csv(tmp_path / "no" / "such" / "dir" / "x.csv")
    assert "cannot write" in again.console.message.text()


def test_an_unplugged_board_shows_a_banner_and_the_exam_goes_on(qtbot, teach, screenshots):
    c = teach()
    c.tick()
    tap(qtbot, c.trainee, "case:appendicitis")
    step(c, 2.5)
    c.source.emulator.unplug(1.0)
    for _ in range(40):
        step(c, 0.05)
        if c.engine.snapshot().link != "connected":
            break
    assert c.trainee.view.banner and c.flow.screen is Screen.EXAM
    render(c.trainee).save(str(screenshots / "teach-exam-unplugged.png"))
    step(c, 2.0)  # plugged back: connected by itself
    c.live_profile.set_pressed(True, *c.abdomen.region_centre_mm("hypogastric"))
    step(c, 1.0)
    assert not c.trainee.view.banner and c.engine.snapshot().region == "hypogastric"


def test_operator_chords_abort_the_exam_and_raise_the_console(qtbot, teach):
    c = teach()
    c.tick()
    tap(qtbot, c.trainee, "case:peritonitis")
    step(c, 2.5)
    folder = c.engine.folder
    abort = next(s for s in c.shortcuts if s.key().toString() == c.config.ui.shortcut_abort)
    abort.activated.emit()
    step(c, 0.2)
    assert c.flow.screen is Screen.START and c.engine is None
    for t in c._closing:
        t.join(5.0)
    from robopatient.teaching.exam_log import exam_status
    assert exam_status(folder) == "interrupted"
    # A lone Esc or a close on the trainee screen does nothing in the kiosk.
    qtbot.keyClick(c.trainee, Qt.Key_Escape)
    c.trainee.close()
    assert c.trainee.isVisible()


def test_calibration_opens_between_exams_only(qtbot, teach, tmp_path):
    from robopatient.audio import open_player
    from robopatient.clock import RealClock
    from robopatient.ui.kiosk.calibration import CalibrationWizard
    c = teach()  # virtual clock: the exam
    c.tick()
    tap(qtbot, c.trainee, "case:normal")
    c.console.calibrate_requested.emit()
    assert c.wizard is None and "between exams" in c.console.message.text()
    config = teach_config()
    source = open_source(config, "emulator", clock=RealClock())
    source.start()
    player = open_player(config.audio)
    idle = TeachController(config, source, player, clock=RealClock(), data_dir=tmp_path / "cal", kiosk=False)
    try:
        idle.show(windowed=True)
        idle.console.calibrate_requested.emit()
        assert isinstance(idle.wizard, CalibrationWizard) and idle.wizard.isVisible()
        qtbot.waitUntil(lambda: idle.feed.count > 10, timeout=10_000)  # the idle reader feeds it
        idle.wizard.close()
    finally:
        idle.dispose()
        source.close()
        player.close()


def test_a_restart_names_the_exams_a_crash_cut_off(qtbot, teach):
    c = teach()
    c.tick()
    tap(qtbot, c.trainee, "case:normal")
    step(c, 2.5)
    folder = c.engine.folder
    meta = json.loads((folder / "exam.json").read_text())
    meta["pid"] = 2**22 + 4321  # the writer is gone, as after a power cut
    (folder / "exam.json").write_text(json.dumps(meta))
    again = teach()
    text = again.console.message.text()
    assert "interrupted" in text and folder.name in text
    assert not again.console.rows  # an interrupted exam is not in the table of finished ones
