"""Smaller kiosk parts: face frame cache, force feed, operator console, screens, input filter."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtCore import QEvent, Qt
from PySide6.QtGui import QKeyEvent
from PySide6.QtWidgets import QLineEdit, QWidget

from robopatient.answers import Answer
from robopatient.blocks import LinkState, RawBlock, SourceStatus
from robopatient.config import Config
from robopatient.face.drawn import DrawnFace
from robopatient.signal.pipeline import ForceBlock
from robopatient.ui.kiosk.face_frames import FaceFrames, level_step
from robopatient.ui.kiosk.feed import ForceFeed, TappedPipeline
from robopatient.ui.kiosk.input import KioskInput
from robopatient.ui.kiosk.screens import pick_screen
from robopatient.ui.study.controller import console_row
from robopatient.ui.study.operator import OperatorWindow


def blocks(t: np.ndarray, force: np.ndarray) -> tuple[RawBlock, ForceBlock]:
    n = len(t)
    cells = np.outer(force, np.full(4, 0.25))
    raw = RawBlock(np.arange(n), t, t + 100.0, cells * 1000, np.zeros((n, 4), np.uint8), np.full(n, np.nan))
    fb = ForceBlock(raw.seq, t, t + 100.0, cells, force, cells, force, np.zeros((n, 2)), np.zeros(n), raw.status)
    return raw, fb


# ------------------------------------------------------------------ face frames


def test_level_step_keeps_the_cache_within_budget():
    assert level_step(101, 700) == 1  # 101 x 700^2 x 4 B = 198 MB < 256 MB
    step = level_step(101, 1400)
    assert step == 3 and math.ceil(101 / step) * 1400 ** 2 * 4 <= 256 * 1024 ** 2


def test_face_frames_are_prepared_in_the_background_at_screen_size(qapp):
    frames = FaceFrames(DrawnFace("female", 64))
    assert frames.image(50) is None  # no size yet
    frames.set_side(200)
    frames.wait_ready()
    assert frames.ready() == 101
    img = frames.image(100)
    assert (img.width(), img.height()) == (200, 200)
    assert frames.image(99.9) is img and frames.image(0) is not img
    frames.set_side(120)  # a resize restarts the preparation at the new size
    frames.wait_ready()
    assert frames.image(30).width() == 120
    frames.close()


def test_face_frames_share_levels_over_the_budget(qapp):
    frames = FaceFrames(DrawnFace("male", 64), budget_bytes=20 * 100 * 100 * 4)  # room for ~20 frames
    frames.set_side(100)
    frames.wait_ready()
    assert frames.step == 6 and frames.ready() <= 20
    assert frames.image(50) is frames.image(51)  # neighbouring levels share a frame
    assert frames.image(100) is not frames.image(0)
    frames.close()


# ------------------------------------------------------------------ feed


def test_feed_ring_buffer_window_and_latest():
    feed = ForceFeed(capacity=100)
    assert feed.latest() is None and len(feed.window(5).t_device_s) == 0
    t = np.arange(250) / 50.0  # 5 s at 50 Hz: wraps the ring twice
    for i in range(0, 250, 30):
        feed.push(*blocks(t[i:i + 30], np.arange(i, min(i + 30, 250), dtype=float)))
    w = feed.window(1.0)
    assert np.all(np.diff(w.t_device_s) > 0)
    assert w.t_device_s[-1] == t[-1] and t[-1] - 1.0 - 0.02 <= w.t_device_s[0] <= t[-1] - 1.0 + 0.02
    assert w.filtered_n[-1] == 249.0 and w.cells_n.shape == (len(w.t_device_s), 4)
    assert len(feed.window(60).t_device_s) == 100  # the capacity, oldest dropped
    assert feed.latest() == (t[-1] + 100.0, 249.0)


def test_feed_capture_collects_raw_values_until_stopped():
    feed = ForceFeed()
    cap = feed.start_capture()
    with pytest.raises(ValueError, match="no samples were captured"):
        cap.mean()
    t = np.arange(10) / 10
    feed.push(*blocks(t, np.full(10, 4.0)))
    assert cap.n == 10 and cap.duration_s == pytest.approx(0.9)
    assert cap.mean() == pytest.approx(np.full(4, 1000.0))
    feed.stop_capture(cap)
    feed.push(*blocks(t + 1, np.full(10, 8.0)))
    assert cap.n == 10


def test_tapped_pipeline_copies_blocks_and_delegates():
    class Inner:
        taring = True
        def process(self, raw):  # noqa: E301
            return blocks(raw.t_device_s, raw.values.sum(axis=1) / 1000)[1]
    feed = ForceFeed()
    tapped = TappedPipeline(Inner(), feed)
    raw, _ = blocks(np.arange(5) / 10, np.full(5, 2.0))
    out = tapped.process(raw)
    assert out.filtered_n[-1] == 2.0 and feed.latest()[1] == 2.0 and tapped.taring is True


# ------------------------------------------------------------------ operator console


def test_operator_start_request_and_controls(qtbot):
    w = OperatorWindow(Config())
    qtbot.addWidget(w)
    got = []
    w.start_requested.connect(lambda *a: got.append(a))
    w.participant.setText("  P12 ")
    w.first_voice.setCurrentIndex(w.first_voice.findData("female"))
    w.config_path.setText("study.toml")
    qtbot.mouseClick(w.start_button, Qt.LeftButton)
    assert got == [("P12", "female", "study.toml")]
    w.set_running(True)
    assert not w.start_button.isEnabled() and w.pause_button.isEnabled() and not w.resume_button.isEnabled()
    assert not w.participant.isEnabled()
    w.set_running(True, paused=True)
    assert w.resume_button.isEnabled() and not w.pause_button.isEnabled()
    w.show_status(SourceStatus("serial", LinkState.DISCONNECTED, 80, 0.0, 10, seq_gaps=3,
                               faults=[False, True, False, False], message="link lost"))
    assert "disconnected" in w.status_labels["link"].text() and w.status_labels["drops"].text() == "3"
    assert w.status_labels["faults"].text() == "cell 2 fault"


def test_policy_heatmap_shows_uniform_as_mid_colour(qtbot):
    w = OperatorWindow(Config())
    qtbot.addWidget(w)
    uniform = np.full((4, 4, 4), 1 / 16)
    assert w.heatmaps.show_policy(uniform)
    assert not w.heatmaps.show_policy(uniform.copy())  # unchanged: not redrawn
    assert w.heatmaps.images[0].levels[1] == pytest.approx(2 / 16)
    peaked = uniform.copy()
    peaked[2] = 0.0
    peaked[2, 3, 1] = 1.0
    assert w.heatmaps.show_policy(peaked)
    assert w.heatmaps.images[2].image[3, 1] == 1.0


def test_console_row_from_engine_event():
    row = console_row({"seq": 7, "voice": "male", "phase": "main", "trial": 5, "target_n": 15.0, "track": 2,
                     "amplitude": 1 / 3, "pitch": 0.9, "answer": "none", "flags": "unreached", "latency_s": None,
                     "valid": True})
    assert not row.reached and row.answer is None and row.cells()[9] == "-" and math.isnan(row.reaction_s)
    row = console_row({"seq": 8, "voice": "male", "phase": "main", "trial": 6, "target_n": 15.0, "track": 2,
                     "amplitude": 1.0, "pitch": 1.1, "answer": "none", "flags": "", "latency_s": None, "valid": True})
    assert row.reached and row.answer == Answer.NONE and row.cells()[9] == "none"
    assert console_row({"seq": 9, "answer": "agree", "flags": "disconnect", "valid": False}).cells()[9] == \
        "agree (invalid)"


# ------------------------------------------------------------------ screens and input


def test_pick_screen_falls_back_to_the_primary():
    assert pick_screen(["a", "b"], 1) == "b"
    assert pick_screen(["a", "b"], 2, primary="a") == "a"  # the projector was unplugged
    assert pick_screen(["a"], -1) == "a"
    assert pick_screen([], 0) is None


def _key(kind, key, text="", auto=False, mods=Qt.NoModifier):
    return QKeyEvent(kind, key, mods, text, auto)


def test_input_filter_answers_press_and_escape(qtbot):
    win = QWidget()
    qtbot.addWidget(win)
    f = KioskInput({"1": "agree", "0": "disagree"}, "Space", (win,), clock=lambda: 12.5)
    answers, presses = [], []
    f.answer.connect(lambda k, t: answers.append((k, t)))
    f.press.connect(presses.append)
    assert f.eventFilter(win, _key(QEvent.KeyPress, Qt.Key_1, "1"))
    assert f.eventFilter(win, _key(QEvent.KeyPress, Qt.Key_1, "1", auto=True))  # held key: once
    assert f.eventFilter(win, _key(QEvent.KeyRelease, Qt.Key_1, "1"))
    assert answers == [("1", 12.5)]
    assert not f.eventFilter(win, _key(QEvent.KeyPress, Qt.Key_1, "1", mods=Qt.ControlModifier))
    f.eventFilter(win, _key(QEvent.KeyPress, Qt.Key_Space, " "))
    f.eventFilter(win, _key(QEvent.KeyPress, Qt.Key_Space, " ", auto=True))
    f.eventFilter(win, _key(QEvent.KeyRelease, Qt.Key_Space, " "))
    assert presses == [True, False]
    assert f.eventFilter(win, _key(QEvent.KeyPress, Qt.Key_Escape))  # swallowed in a kiosk window
    other = QWidget()
    qtbot.addWidget(other)
    assert not f.eventFilter(other, _key(QEvent.KeyPress, Qt.Key_Escape))  # a dialog keeps its Esc
    field = QLineEdit()
    qtbot.addWidget(field)
    assert not f.eventFilter(field, _key(QEvent.KeyPress, Qt.Key_0, "0"))  # typing into a field
    assert answers == [("1", 12.5)]


def test_mapping_title_says_when_the_agent_started_from_a_prior():
    from robopatient.ui.study.view import mapping_title
    assert mapping_title(True, 0) == "End of session"
    assert mapping_title(False, 8) == "Stop rule met (8 Agree in the window)"
    label = "population prior p.json (4 persons, sha256 0123456789ab)"
    assert mapping_title(True, 0, label) == f"End of session; the agent started from a {label}"
    assert mapping_title(True, 0, label, "bayes") == f"End of session, agent bayes; the agent started from a {label}"
