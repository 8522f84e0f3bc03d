"""The trainee screen's pictures and touches, from views made by hand and a real exam's debrief."""

from __future__ import annotations

import dataclasses

import pytest
from PySide6.QtCore import Qt
from PySide6.QtGui import QColor

from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.face import load_face
from robopatient.sources import open_source
from robopatient.teaching.abdomen import REGIONS, AbdomenMap
from robopatient.teaching.cases import shipped_cases
from robopatient.teaching.conclusion import Conclusion
from robopatient.teaching.create import new_exam
from robopatient.teaching.scripted_trainee import make_trainee
from robopatient.ui.kiosk.painted import BACKGROUND
from robopatient.ui.teach.abdomen_paint import DEEP, LIGHT, UNCOVERED, MapView
from robopatient.ui.teach.debrief_paint import debrief_lines
from robopatient.ui.teach.flow import Screen
from robopatient.ui.teach.gauge_paint import Bands
from robopatient.ui.teach.trainee_window import TraineeView, TraineeWindow

BANDS = Bands(15.0, 20.0, 45.0)


def headless_debrief(tmp_path, trainee: str, case: str = "appendicitis") -> dict:
    """A real exam: the engine on the emulator, a scripted trainee, a virtual clock."""
    config = Config()
    clock = VirtualClock()
    source = open_source(config, "emulator", clock=clock)
    source.start()
    c = shipped_cases()[case]
    amap = AbdomenMap.from_config(config.teaching.abdomen)
    engine = new_exam(config, source, c, data_dir=tmp_path, clock=clock)
    try:
        engine.run_virtual(make_trainee(trainee, c, amap))
        return engine.snapshot().debrief.to_dict()
    finally:
        engine.close()
        source.close()


@pytest.fixture(scope="module")
def careless(tmp_path_factory):
    return headless_debrief(tmp_path_factory.mktemp("careless"), "careless")


def window(qtbot, **ui) -> TraineeWindow:
    cfg = Config()
    w = TraineeWindow(dataclasses.replace(cfg.ui, hide_cursor=False, **ui),
                      AbdomenMap.from_config(cfg.teaching.abdomen), load_face(cfg.face, "female", 512))
    qtbot.addWidget(w)
    w.resize(1280, 800)
    w.show()
    return w


def grab(w: TraineeWindow):
    w.prepare_frames()
    w.repaint()
    return w.grab().toImage()


def colour_at(img, w: TraineeWindow, name: str, part: str = "outer") -> QColor:
    """The colour of a region's ring (light palpation) or square (deep), away from its centre
    (where presses, pain dots and the path are drawn)."""
    u0, v0, u1, v1 = w.geo.abdomen.region_box(name)
    f = 0.12 if part == "outer" else 0.36
    pt = w.map_point(u0 + f * (u1 - u0), v0 + f * (v1 - v0))
    return img.pixelColor(int(pt.x()), int(pt.y()))


def same(a: QColor, b: QColor, tol: int = 12) -> bool:
    return max(abs(a.red() - b.red()), abs(a.green() - b.green()), abs(a.blue() - b.blue())) <= tol


def test_the_debrief_colours_exactly_the_covered_regions_and_says_the_json_numbers(qtbot, careless, screenshots):
    w = window(qtbot)
    w.show_view(TraineeView(Screen.DEBRIEF, debrief=careless, bands=BANDS))
    img = grab(w)
    img.save(str(screenshots / "teach-debrief-careless.png"))
    light, deep = set(careless["coverage"]["light"]), set(careless["coverage"]["deep"])
    assert deep and len(deep | light) < len(REGIONS)  # the careless trainee skipped regions
    for name in REGIONS:
        ring, square = colour_at(img, w, name, "outer"), colour_at(img, w, name, "inner")
        assert same(ring, LIGHT if name in light else UNCOVERED), (name, ring.name())
        assert same(square, DEEP if name in deep else UNCOVERED), (name, square.name())
    lines = debrief_lines(careless)
    for text in lines.values():
        assert text in w.texts, text
    assert f"{careless['max_force_n']:.1f} N" in lines["force"] and f"{careless['score']:.0f} / 100" in lines["score"]
    assert f"{careless['time_above_limit_s']:.1f} s above" in lines["force"]
    assert lines["score"].startswith("NOT PASSED") and careless["verdict"] == "fail"
    for item in careless["checklist"]:
        critical = item["critical"] and not item["passed"]
        assert (item["item"] + (" (critical: fails the exam)" if critical else "")) in w.texts
        if not item["passed"] and item["tip"]:
            assert item["tip"] in w.texts
    assert ("\u2718" in w.texts) and careless["time_above_limit_s"] > 0  # 60 N presses: a cross for the force


def test_practice_shows_the_live_map_and_assessment_hides_it(qtbot, screenshots, px):
    w = window(qtbot)
    cover = MapView(light=frozenset({"epigastric"}), deep=frozenset({"umbilical"}), hand_uv=(0.5, 0.5), pressing=True)
    w.show_view(TraineeView(Screen.EXAM, map=cover, show_map=True, bands=BANDS, force_n=12.0, pain=40.0,
                            case_title="Acute appendicitis", examining=True))
    practice = grab(w)
    assert same(colour_at(practice, w, "epigastric"), LIGHT)
    assert same(colour_at(practice, w, "umbilical", "inner"), DEEP)
    assert same(colour_at(practice, w, "umbilical"), UNCOVERED)  # deep only: no light ring
    assert same(colour_at(practice, w, "left_iliac"), UNCOVERED) and same(colour_at(practice, w, "left_iliac", "inner"),
                                                                          UNCOVERED)
    probe = [w.map_point(u, v) for u in (0.2, 0.5, 0.8) for v in (0.2, 0.5, 0.8)]
    w.show_view(dataclasses.replace(w.view, show_map=False, mode="assessment", case_title=""))
    hidden = grab(w)
    hidden.save(str(screenshots / "teach-exam-assessment.png"))
    for pt in probe:  # where the map was: the background, no region colour, no hand
        assert same(hidden.pixelColor(int(pt.x()), int(pt.y())), BACKGROUND, 2)
    assert "Acute appendicitis" not in w.texts and "Assessment" in w.texts
    assert px.changed_fraction(px.image_array(practice), px.image_array(hidden)) > 0.05


@pytest.mark.parametrize("rotation, mirror", [(0, False), (90, True), (180, False)])
def test_taps_on_regions_mark_them_and_the_buttons_conclude(qtbot, rotation, mirror, screenshots):
    w = window(qtbot, rotation_deg=rotation, mirror=mirror)
    w.show_view(TraineeView(Screen.ANSWER, bands=BANDS))
    got = []
    w.answered.connect(got.append)
    qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of("confirm").toPoint())
    assert got == []  # nothing marked: nothing to confirm
    for name in REGIONS:  # each tap marks a region; a second tap unmarks it
        qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of(f"region:{name}").toPoint())
    assert w.picked == set(REGIONS)
    for name in REGIONS[1:]:
        qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of(f"region:{name}").toPoint())
    qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of(f"region:{REGIONS[-1]}").toPoint())
    qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of("sign:rovsing").toPoint())
    img = grab(w)
    if rotation == 0 and not mirror:
        img.save(str(screenshots / "teach-answer-marked.png"))
    assert "Where did you find the abdomen tender?" in w.texts
    qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of("confirm").toPoint())
    qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of("generalised").toPoint())
    qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of("sign:rovsing").toPoint())  # unmarked again
    qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of("none").toPoint())
    assert got == [Conclusion("regions", (REGIONS[0], REGIONS[-1]), ("rovsing",)),
                   Conclusion("generalised", (), ("rovsing",)), Conclusion("none")]


def test_start_screen_offers_every_case_and_the_surprise(qtbot):
    w = window(qtbot)
    cases = tuple((n, c.title) for n, c in shipped_cases().items())
    w.show_view(TraineeView(Screen.START, choices=cases))
    chosen = []
    w.chosen.connect(chosen.append)
    for name, title in cases:
        qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of(f"case:{name}").toPoint())
    qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of("surprise").toPoint())
    assert chosen == [n for n, _ in cases] + [""]
    grab(w)
    assert all(title in w.texts for _, title in cases)
    # The instructor chose (a hidden case): one Start button, no case names.
    w.show_view(TraineeView(Screen.START, preset=""))
    grab(w)
    assert "Start the exam" in w.texts and not any(title in w.texts for _, title in cases)


def test_the_demo_map_presses_where_it_is_touched(qtbot):
    w = window(qtbot)
    w.show_view(TraineeView(Screen.EXAM, surface=True, show_map=True, bands=BANDS))
    presses = []
    w.surface.connect(lambda pressed, x, y: presses.append((pressed, x, y)))
    amap = w.geo.abdomen
    pos = w.centre_of("region:right_iliac").toPoint()
    qtbot.mousePress(w, Qt.LeftButton, pos=pos)
    qtbot.mouseRelease(w, Qt.LeftButton, pos=pos)
    (down, x, y), (up, _, _) = presses
    assert down and not up and amap.region_at(x, y) == "right_iliac"
    x0, y0 = amap.region_centre_mm("right_iliac")
    assert abs(x - x0) < 3 and abs(y - y0) < 3  # within a few mm of where it was touched
    presses.clear()
    qtbot.mouseClick(w, Qt.LeftButton, pos=w.centre_of("done").toPoint())  # a button is not a press
    assert presses == []


# A debrief.json as exams finished before the checklist had ids and a verdict wrote it.
OLD_DEBRIEF = {
    "case": "appendicitis", "case_title": "Acute appendicitis",
    "coverage": {"light": list(REGIONS), "deep": ["epigastric"], "fraction": 0.5556},
    "tender_regions": ["right_iliac"], "tender_examined_last": True, "max_force_n": 28.5, "time_above_limit_s": 0.0,
    "pain_events": [{"t_s": 3.0, "kind": "level", "level": "mild", "pain": 24.0, "region": "right_iliac",
                     "felt_in": "right_iliac", "x_mm": -60.0, "y_mm": -60.0}],
    "pain_summary": {"count": 1, "peak": 24.0, "by_region": {"right_iliac": 1}},
    "answer": {"named": "right_iliac", "answered": True, "correct": True}, "duration_s": 30.0, "score": 84.4,
    "score_parts": {"light": 1.0}, "checklist": [{"item": "All regions palpated lightly", "passed": True, "tip": ""},
                                                 {"item": "All regions palpated deeply", "passed": False,
                                                  "tip": "Also palpate deeply: Umbilical"}],
    "path": [[0.0, -60.0, -60.0], [0.1, -59.0, -60.0]], "force": [[0.0, 1.0], [0.1, 9.0]],
    "bands": {"touch_min_n": 3.0, "light_max_n": 15.0, "deep_min_n": 20.0, "safe_limit_n": 45.0},
}


def test_an_old_debrief_still_draws_and_fills_the_instructors_table(qtbot, tmp_path):
    from robopatient.ui.teach.console import exam_row, write_exams_csv
    w = window(qtbot)
    w.show_view(TraineeView(Screen.DEBRIEF, debrief=OLD_DEBRIEF, bands=BANDS))
    grab(w)
    lines = debrief_lines(OLD_DEBRIEF)
    assert lines["score"] == "Score 84 / 100"  # no verdict: none claimed
    assert "You named: Right iliac fossa - correct" in w.texts and "All regions palpated deeply" in w.texts
    assert "Also palpate deeply: Umbilical" in w.texts
    row = exam_row(tmp_path / "old", OLD_DEBRIEF)
    assert row.verdict == "" and row.correct is True and row.pain_events == 1
    assert row.cells()[4] == "-" and row.cells()[6] == "right"
    write_exams_csv(tmp_path / "t.csv", [row])
    assert "84.4" in (tmp_path / "t.csv").read_text() or "84 / 100" in (tmp_path / "t.csv").read_text()
