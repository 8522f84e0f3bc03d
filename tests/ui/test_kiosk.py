"""The kiosk end to end: real engine, emulator, both windows offscreen, on a virtual clock."""

from __future__ import annotations

import csv
import dataclasses

import pytest
from PySide6.QtCore import Qt

from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.sources import open_source
from robopatient.sources.emulator.profiles import LiveProfile
from robopatient.ui.study.controller import KioskController


def short_config(**session) -> Config:
    cfg = Config()
    s = dataclasses.replace(cfg.session, familiarisation_trials=1, trials_per_voice=9, block_size=3,
                            break_after_trial=5, break_s=2.0, voice_break_s=3.0, familiarisation_intro_s=1.0,
                            **session)
    audio = dataclasses.replace(cfg.audio, backend="none")
    return dataclasses.replace(cfg, session=s, audio=audio)


@pytest.fixture
def kiosk(qtbot, tmp_path):
    made = []

    def make(config: Config, speed: float, autopilot: bool):
        from robopatient.audio import open_player
        clock = VirtualClock()
        live = None if autopilot else LiveProfile(rise_tau_s=0.1, fall_tau_s=0.05)
        source = open_source(config, "emulator", profile=live, clock=clock)
        source.start()
        player = open_player(config.audio)
        factory = None
        if autopilot:
            from robopatient.session.autopilot import Autopilot, load_participants
            participants = load_participants(["parametric"])
            factory = lambda engine: Autopilot(engine, source, participants)  # noqa: E731
        c = KioskController(config, source, player, clock=clock, live_profile=live, data_dir=tmp_path,
                            kiosk=True, speed=speed, autopilot_factory=factory)
        c.show(windowed=True)
        made.append((c, source, player))
        return c

    yield make
    for c, source, player in made:
        c.dispose()
        source.close()
        player.close()


def test_autopilot_session_of_20_trials_through_the_windows(qtbot, kiosk, screenshots, px):
    c = kiosk(short_config(), speed=25.0, autopilot=True)
    states = []

    def listen(engine) -> None:
        engine.add_listener(lambda ev: ev.kind == "state" and states.append(ev.data["state"]))
    c.session_started.connect(listen)
    seen_states = set()
    c.participant.painted.connect(lambda _t: seen_states.add(c.participant.view.state))
    assert c.start_session("P3")
    engine = c.engine
    assert len(engine.plan) == 20
    qtbot.waitUntil(lambda: c.pacer is None and engine.state.value == "end", timeout=120_000)
    assert c.pacer is None and not engine.snapshot().error
    qtbot.wait(300)  # a few more display ticks with the end screen (and the layouts settle)
    c.participant.prepare_frames()
    end = c.participant.grab().toImage()
    end.save(str(screenshots / "kiosk-autopilot-end.png"))
    c.operator.grab().save(str(screenshots / "kiosk-autopilot-end-operator.png"))
    # The long phases were on screen (short ones can fall between two display ticks at 25x);
    # the engine went through every phase.
    assert {"palpate", "trigger", "select", "end"} <= seen_states, seen_states
    assert len(seen_states) >= 7, seen_states
    assert {"tare", "familiarisation", "ready", "palpate", "trigger", "select", "learn", "break",
            "voice_switch", "end"} <= set(states)
    assert c.participant.view.state == "end" and c.participant.view.mapping
    assert {m.voice for m in c.participant.view.mapping} == {"male", "female"}
    # Complete logs: 20 valid trials, each with its samples.
    with open(engine.folder / "trials.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["valid"].lower() in ("true", "1")]
    assert len(rows) == 20
    assert {int(r["seq"]) for r in rows} == set(range(1, 21))
    for r in rows:
        assert int(r["n_samples"]) > 100, r["seq"]
        assert (engine.folder / r["samples"]).is_file()
    assert c.operator.table.rowCount() >= 20
    assert sum(1 for r in rows if r["answer"] in ("agree", "disagree")) > 5  # the autopilot answered
    assert c.operator.mapping_text.toPlainText().count("\n") >= 8  # both voices' mappings


def _step_until(engine, states: set[str], limit: int = 4000) -> None:
    for _ in range(limit):
        if engine.snapshot().state in states:
            return
        engine.run_virtual(max_steps=1)
    raise AssertionError(f"never reached {states}; at {engine.snapshot().state}")


def test_answer_keys_count_only_in_the_decision_window(qtbot, kiosk):
    cfg = short_config()
    c = kiosk(cfg, speed=0.0, autopilot=False)  # speed 0: the test steps the engine itself
    assert c.start_session("P1")
    engine = c.engine
    _step_until(engine, {"ready"})
    # A key outside the decision window: nothing.
    qtbot.keyClick(c.operator.table, "1")
    qtbot.keyClick(c.participant, "0")
    _step_until(engine, {"palpate"})
    assert engine.snapshot().answer is None
    # The demo press: Space held on the participant window pushes the emulated plate.
    qtbot.keyPress(c.participant, Qt.Key_Space)
    _step_until(engine, {"trigger"})
    qtbot.keyRelease(c.participant, Qt.Key_Space)
    assert engine.snapshot().reached
    _step_until(engine, {"select"})
    c.tick()
    assert c.participant.view.accepts_answer
    qtbot.keyClick(c.operator, "0")  # the operator window has focus: the key still counts
    engine.run_virtual(max_steps=1)
    snap = engine.snapshot()
    assert snap.state == "select" and snap.answer == "disagree"
    c.tick()
    assert c.participant.view.texts()[0] == "Disagree"
    qtbot.keyClick(c.participant, "1")  # a second key: logged, not counted
    engine.run_virtual(max_steps=1)
    assert engine.snapshot().answer == "disagree"
    engine.abort()
    _step_until(engine, {"end"})
    events = [ev for ev in engine.events() if ev.kind == "answer"]
    counted = [ev.data["answer"] for ev in events if ev.data.get("counted")]
    stray = [ev.data["key"] for ev in events if not ev.data.get("counted")]
    assert counted == ["disagree"]
    assert stray == ["1", "0", "1"]


def test_typing_in_the_participant_field_is_not_an_answer(qtbot, kiosk):
    c = kiosk(short_config(), speed=0.0, autopilot=False)
    field = c.operator.participant
    field.setFocus()
    qtbot.keyClicks(field, "P10")
    assert field.text() == "P10"


def test_lone_escape_does_not_close_the_kiosk(qtbot, kiosk):
    c = kiosk(short_config(), speed=0.0, autopilot=False)
    qtbot.keyClick(c.participant, Qt.Key_Escape)
    qtbot.keyClick(c.operator, Qt.Key_Escape)
    c.participant.close()  # Alt+F4 on the participant screen
    qtbot.wait(50)
    assert c.participant.isVisible() and c.operator.isVisible()


def test_bad_session_config_is_reported_and_loses_nothing(qtbot, kiosk, tmp_path):
    c = kiosk(short_config(), speed=0.0, autopilot=False)
    bad = tmp_path / "bad.toml"
    bad.write_text("[session]\ntrials_per_voice = 'many'\n")
    assert not c.start_session("P2", "", str(bad))
    assert "session.trials_per_voice" in c.operator.message.text()
    assert c.engine is None and not c.operator.participant.isReadOnly()
    assert not c.start_session("", "", "")  # no participant id
    assert "participant id" in c.operator.message.text()
    assert c.start_session("P2")  # then a good start still works


def test_unplugged_board_shows_a_banner_and_the_session_recovers(qtbot, kiosk, screenshots):
    c = kiosk(short_config(), speed=0.0, autopilot=False)
    assert c.start_session("P1")
    engine = c.engine
    _step_until(engine, {"palpate"})
    seq = engine.snapshot().seq
    c.source.emulator.unplug(1.5)  # the USB cable comes out for 1.5 s
    _step_until(engine, {"paused"})
    c.tick()
    assert c.participant.view.banner and engine.snapshot().link != "connected"
    c.participant.prepare_frames()
    c.participant.grab().save(str(screenshots / "participant-unplugged.png"))
    c.tick_slow()
    assert "disconnected" in c.operator.status_labels["link"].text()
    qtbot.wait(50)  # the layout follows the new texts in the event loop
    c.operator.grab().save(str(screenshots / "operator-unplugged.png"))
    _step_until(engine, {"ready"})  # plugged back: reconnected by itself, the trial is repeated
    c.tick()
    snap = engine.snapshot()
    assert snap.link == "connected" and not c.participant.view.banner and snap.seq == seq
    c.tick_slow()
    rows = [c.operator.table.item(r, 9).text() for r in range(c.operator.table.rowCount())]
    assert any("invalid" in r for r in rows)


def test_windows_survive_screens_coming_and_going(qtbot, kiosk):
    cfg = short_config()
    cfg = dataclasses.replace(cfg, ui=dataclasses.replace(cfg.ui, participant_screen=3, operator_screen=2))
    c = kiosk(cfg, speed=0.0, autopilot=False)
    from PySide6.QtGui import QGuiApplication
    app = QGuiApplication.instance()
    primary = app.primaryScreen()
    assert c.participant.screen() is primary  # screen 3 does not exist: the primary one
    app.screenRemoved.emit(primary)
    app.screenAdded.emit(primary)
    qtbot.wait(20)
    assert c.participant.isVisible() and c.operator.isVisible() and c.participant.screen() is primary
