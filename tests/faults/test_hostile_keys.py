"""Hostile keys at the participant window: operator chords do nothing there; in the operator window
abort and quit need a second press, and the deliberate stop exits with the maintenance status."""

from __future__ import annotations

import dataclasses

import pytest
from PySide6.QtCore import Qt
from PySide6.QtGui import QKeySequence
from PySide6.QtWidgets import QApplication

from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.sources import open_source
from robopatient.sources.emulator.profiles import LiveProfile
from robopatient.ui.study.controller import MAINTENANCE_EXIT, KioskController


@pytest.fixture
def controller(qtbot, tmp_path):
    from robopatient.audio import open_player
    cfg = Config()
    cfg = dataclasses.replace(cfg, audio=dataclasses.replace(cfg.audio, backend="none"))
    clock = VirtualClock()
    source = open_source(cfg, "emulator", profile=LiveProfile(), clock=clock)
    source.start()
    player = open_player(cfg.audio)
    c = KioskController(cfg, source, player, clock=clock, live_profile=LiveProfile(), data_dir=tmp_path,
                        kiosk=True, speed=0.0)
    c.show(windowed=True)
    quits = []
    QApplication.instance().aboutToQuit.connect(lambda: quits.append(1))
    c.quits = quits
    yield c
    c.dispose()
    source.close()
    player.close()


def chord(qtbot, window, sequence: str) -> None:
    window.activateWindow()
    window.raise_()
    QApplication.processEvents()
    combo = QKeySequence(sequence)[0]
    qtbot.keyClick(window, combo.key(), combo.keyboardModifiers())
    QApplication.processEvents()


@pytest.mark.slow
def test_participant_window_chords_do_nothing_and_operator_chords_need_confirmation(qtbot, controller):
    c, ui = controller, controller.config.ui
    assert c.start_session("P1")
    engine = c.engine
    for _ in range(50):
        engine.run_virtual(max_steps=1)
    for seq in (ui.shortcut_quit, ui.shortcut_abort, ui.shortcut_pause, ui.shortcut_operator):
        chord(qtbot, c.participant, seq)
    engine.run_virtual(max_steps=1)
    assert engine.snapshot().state not in ("end", "paused") and not engine.snapshot().aborted
    assert c.exit_code == 0 and not c._shut
    # In the operator window: one abort press asks, the second aborts.
    chord(qtbot, c.operator, ui.shortcut_abort)
    engine.run_virtual(max_steps=1)
    assert not engine.snapshot().aborted and "again within" in c.operator.message.text()
    chord(qtbot, c.operator, ui.shortcut_quit)  # refused while a session runs
    assert "session is running" in c.operator.message.text() and not c._shut
    chord(qtbot, c.operator, ui.shortcut_abort)
    chord(qtbot, c.operator, ui.shortcut_abort)
    for _ in range(5):
        engine.run_virtual(max_steps=1)
    assert engine.snapshot().aborted and engine.snapshot().state == "end"
    chord(qtbot, c.operator, ui.shortcut_quit)
    assert not c._shut and "again within" in c.operator.message.text()
    chord(qtbot, c.operator, ui.shortcut_quit)
    assert c._shut and c.exit_code == MAINTENANCE_EXIT


def test_key_mashing_at_the_participant_window_never_ends_or_pauses_the_session(qtbot, controller):
    import random
    c = controller
    assert c.start_session("P1")
    engine = c.engine
    rng = random.Random(3)
    keys = [Qt.Key_Q, Qt.Key_A, Qt.Key_P, Qt.Key_O, Qt.Key_R, Qt.Key_Escape, Qt.Key_F4, Qt.Key_W, Qt.Key_Tab,
            Qt.Key_Return, Qt.Key_Space, Qt.Key_1, Qt.Key_0, Qt.Key_Delete, Qt.Key_Backspace]
    mods = [Qt.NoModifier, Qt.ControlModifier, Qt.AltModifier, Qt.ControlModifier | Qt.ShiftModifier,
            Qt.ControlModifier | Qt.AltModifier, Qt.MetaModifier]
    c.participant.activateWindow()
    QApplication.processEvents()
    assert QApplication.activeWindow() is c.participant  # the participant's keyboard types here
    for i in range(300):
        qtbot.keyClick(c.participant, rng.choice(keys), rng.choice(mods))
        if i % 10 == 0:
            engine.run_virtual(max_steps=1)
    engine.run_virtual(max_steps=1)
    QApplication.processEvents()
    snap = engine.snapshot()
    assert not snap.aborted and snap.state not in ("paused", "end")
    assert not c._shut and c.exit_code == 0 and c.participant.isVisible()
