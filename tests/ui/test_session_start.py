"""Start pressed: the session folder is written (and fsync'd) off the UI thread, so both windows keep
drawing while it is created; the session then starts as before."""

from __future__ import annotations

import threading
import time

import pytest
from PySide6.QtCore import Qt, QTimer

from robopatient.clock import RealClock
from robopatient.config import Config
from robopatient.sources import open_source
from robopatient.sources.emulator.profiles import LiveProfile
from robopatient.ui.study import controller as ctl


def _beats_during(work) -> tuple[list[float], object]:
    """Run `work()` with a 2 ms timer on this (the UI) thread; the times it fired, and work's result."""
    beats: list[float] = []
    timer = QTimer()
    timer.setTimerType(Qt.TimerType.PreciseTimer)
    timer.setInterval(2)
    timer.timeout.connect(lambda: beats.append(time.perf_counter()))
    timer.start()
    try:
        result = work()
    finally:
        timer.stop()
    return beats, result


@pytest.mark.realtime
def test_work_runs_beside_the_ui_thread_and_its_error_comes_back(qapp):
    beats, result = _beats_during(lambda: ctl.while_drawing(lambda: time.sleep(0.3) or threading.current_thread().name))
    assert result == "session-create"
    assert len(beats) >= 20  # the UI thread's timers kept firing during the 0.3 s
    with pytest.raises(OSError, match="disk full"):
        ctl.while_drawing(lambda: (_ for _ in ()).throw(OSError("disk full")))


@pytest.fixture
def live_kiosk(qtbot, tmp_path):
    from robopatient.audio import open_player
    config = Config()
    source = open_source(config, "emulator", profile=LiveProfile(), clock=RealClock())
    source.start()
    player = open_player(ctl.dataclasses.replace(config.audio, backend="none"))
    c = ctl.KioskController(config, source, player, clock=RealClock(), live_profile=LiveProfile(),
                            data_dir=tmp_path, kiosk=False)
    c.show(windowed=True, drive_display=False)
    yield c
    c.dispose()
    source.close()
    player.close()


@pytest.mark.realtime
def test_start_writes_the_session_while_the_windows_keep_drawing(live_kiosk, monkeypatch):
    made_on = []
    real = ctl.new_session

    def slow_disk(*args, **kwargs):  # a busy disk: the folder's fsyncs take 0.4 s
        made_on.append(threading.current_thread().name)
        time.sleep(0.4)
        return real(*args, **kwargs)

    monkeypatch.setattr(ctl, "new_session", slow_disk)
    beats, started = _beats_during(lambda: live_kiosk.start_session("P1"))
    assert started and live_kiosk.engine is not None and live_kiosk.engine.folder.is_dir()
    assert made_on == ["session-create"]
    assert len(beats) >= 25 and max(b - a for a, b in zip(beats, beats[1:])) < 0.3  # no 0.4 s freeze
    assert live_kiosk.start_session("P2") is False  # one session at a time, as before
