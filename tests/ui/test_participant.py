"""The participant window, rendered offscreen for every state and checked pixel by pixel."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from PySide6.QtCore import QPointF, Qt

from robopatient.config import Config
from robopatient.face import load_face
from robopatient.ui.study.participant import BACKGROUND, ParticipantWindow
from robopatient.ui.study.view import MappingLine, ParticipantView

SIZE = (1280, 800)
MAPPING = tuple(MappingLine(f, a, p, q) for f, a, p, q in
                ((5, 1 / 27, 0.7, 0.81), (10, 1 / 9, 0.9, 0.74), (15, 1 / 3, 1.1, 0.69), (20, 1.0, 1.3, 0.9)))
STATES = {
    "ready": (ParticipantView("ready", trial_text="Trial 7 / 120", force_n=1.0, target_n=10.0), None),
    "palpate-below": (ParticipantView("palpate", trial_text="Trial 7 / 120", force_n=6.0, target_n=15.0), None),
    "palpate-at-target": (ParticipantView("trigger", trial_text="Trial 7 / 120", force_n=15.6, target_n=15.0,
                                          reached=True), None),
    "select": (ParticipantView("select", trial_text="Trial 7 / 120", force_n=1.0, target_n=15.0, reached=True,
                               countdown_s=2.4), None),
    "answered": (ParticipantView("select", trial_text="Trial 7 / 120", force_n=1.0, target_n=15.0, reached=True,
                                 countdown_s=1.2, answer="agree"), None),
    "break": (ParticipantView("break", trial_text="", countdown_s=75.0), None),
    "calibration": (ParticipantView("tare"), None),
    "end": (ParticipantView("end", mapping=MAPPING), None),
    "link-lost": (ParticipantView("paused", banner="Board disconnected - reconnecting..."), None),
}


def make_window(qtbot, **ui_changes) -> ParticipantWindow:
    cfg = Config()
    ui = dataclasses.replace(cfg.ui, **ui_changes)
    w = ParticipantWindow(ui, cfg.face, load_face(cfg.face, "male"), cfg.session.answer_keys)
    qtbot.addWidget(w)
    w.resize(*SIZE)
    w.show()
    w.prepare_frames()
    return w


def render(w: ParticipantWindow, view: ParticipantView, intensity: float | None = None):
    w.show_view(view)
    w.set_intensity_now(intensity if intensity is not None else 5 * view.force_n)
    return w.grab().toImage()


def region(px, img, rect) -> np.ndarray:
    a = px.image_array(img)
    r = rect.toRect()
    return a[max(r.top(), 0):r.bottom(), max(r.left(), 0):r.right()]


def text_fraction(px, img, rect) -> float:
    """Share of the region's pixels that are not background (i.e. drawn text)."""
    a = region(px, img, rect).astype(int)
    bg = np.array([BACKGROUND.blue(), BACKGROUND.green(), BACKGROUND.red()])
    return float((np.abs(a[..., :3] - bg).max(axis=2) > 40).mean())


def is_green(c) -> bool:
    return c.green() > 150 and c.red() < 120


def is_red(c) -> bool:
    return c.red() > 180 and c.green() < 120


def test_every_state_renders_and_is_checked(qtbot, px, screenshots):
    w = make_window(qtbot)
    images = {}
    for name, (view, intensity) in STATES.items():
        img = render(w, view, intensity)
        assert img.width() == SIZE[0] and img.height() == SIZE[1]
        assert img.save(str(screenshots / f"participant-{name}.png"))
        images[name] = img
        a = px.image_array(img)
        assert px.distinct_colours(a) > 12, f"{name}: looks blank"
        assert text_fraction(px, img, w.region_in_window("prompt")) > 0.02, f"{name}: no prompt text"
    # Bar: green below the target, red once reached.
    assert is_green(w.bar_colour_at(images["palpate-below"], 6.0))
    assert is_red(w.bar_colour_at(images["palpate-at-target"], 15.6))
    # Different prompts give different prompt pixels.
    prompt = w.region_in_window("prompt")
    for a, b in (("ready", "palpate-below"), ("select", "answered"), ("break", "calibration")):
        assert px.changed_fraction(region(px, images[a], prompt), region(px, images[b], prompt)) > 0.01, (a, b)
    # The touch buttons only in the decision window; the mapping table only at the end.
    agree = w.region_in_window("agree")
    assert text_fraction(px, images["select"], agree) > 0.5
    assert text_fraction(px, images["answered"], agree) < 0.05
    assert text_fraction(px, images["palpate-below"], agree) < 0.05
    face = w.face_rect_in_window()
    assert px.changed_fraction(region(px, images["end"], face), region(px, images["ready"], face)) > 0.2
    # The banner.
    banner = w.region_in_window("banner")
    assert text_fraction(px, images["link-lost"], banner) > 0.9
    assert text_fraction(px, images["ready"], banner) < 0.1


def test_prompt_texts_follow_the_state():
    assert ParticipantView("ready").texts()[0] == "Ready"
    assert ParticipantView("palpate").texts()[0] == "Palpate"
    assert ParticipantView("select").texts()[0] == "Select"
    assert ParticipantView("select", answer="disagree").texts()[0] == "Disagree"
    assert ParticipantView("tare").texts()[0] == "Calibration"
    assert ParticipantView("break", countdown_s=75.0).texts() == ("Break", "Please relax   1:15")
    assert ParticipantView("select").accepts_answer and not ParticipantView("select", answer="agree").accepts_answer
    assert not ParticipantView("palpate").accepts_answer


def test_face_differs_between_intensity_0_and_100(qtbot, px, screenshots):
    w = make_window(qtbot)
    view = ParticipantView("palpate", force_n=0.0, target_n=20.0)
    low = render(w, view, 0.0)
    high = render(w, view, 100.0)
    low.save(str(screenshots / "participant-face-0.png"))
    high.save(str(screenshots / "participant-face-100.png"))
    face = w.face_rect_in_window()
    assert px.changed_fraction(region(px, low, face), region(px, high, face)) > 0.03
    # Outside the face (the prompt) nothing changed.
    prompt = w.region_in_window("prompt")
    assert px.changed_fraction(region(px, low, prompt), region(px, high, prompt)) == 0.0


def test_face_intensity_follows_force_smoothly(qtbot):
    t = [0.0]
    cfg = Config()
    w = ParticipantWindow(cfg.ui, cfg.face, load_face(cfg.face, "male"), clock=lambda: t[0])
    qtbot.addWidget(w)
    w.show_view(ParticipantView("palpate", force_n=1.0))
    seen = []
    for _ in range(30):  # half a second at 60 Hz with the force at 20 N
        t[0] += 1 / 60
        w.show_view(ParticipantView("palpate", force_n=20.0))
        seen.append(w.intensity)
    assert seen[0] < 50 < seen[-1]
    assert all(b >= a for a, b in zip(seen, seen[1:])) and seen[-1] <= 100.0
    assert seen[-1] > 99


def test_rotated_mirrored_window_keeps_bar_and_buttons(qtbot, px, screenshots):
    w = make_window(qtbot, rotation_deg=-90, mirror=True)
    img = render(w, STATES["palpate-at-target"][0])
    img.save(str(screenshots / "participant-rotated-mirrored.png"))
    assert is_red(w.bar_colour_at(img, 15.6))
    # Rotated by -90: the logical content is portrait, so the face box is taller than the window is wide.
    face = w.face_rect_in_window()
    assert face.width() == pytest.approx(face.height(), rel=0.01)
    render(w, STATES["select"][0])
    keys = []
    w.answered.connect(keys.append)
    centre = w.region_in_window("agree").center()
    qtbot.mouseClick(w, Qt.LeftButton, pos=centre.toPoint())
    assert keys == [w.agree_key]


def test_touch_buttons_answer_only_in_the_decision_window(qtbot):
    w = make_window(qtbot)
    keys, presses = [], []
    w.answered.connect(keys.append)
    w.pressed.connect(presses.append)
    render(w, STATES["palpate-below"][0])
    agree = w.region_in_window("agree").center().toPoint()
    disagree = w.region_in_window("disagree").center().toPoint()
    qtbot.mouseClick(w, Qt.LeftButton, pos=agree)
    assert keys == [] and presses == [True, False]  # outside the window: a demo press, no answer
    render(w, STATES["select"][0])
    qtbot.mouseClick(w, Qt.LeftButton, pos=disagree)
    qtbot.mouseClick(w, Qt.LeftButton, pos=agree)
    assert keys == ["0", "1"]
    assert w.button_at(QPointF(5, 5)) is None


def test_kiosk_window_ignores_close_until_allowed(qtbot):
    w = make_window(qtbot)
    w.allow_close = False
    w.close()
    assert w.isVisible()
    w.allow_close = True
    w.close()
    assert not w.isVisible()
