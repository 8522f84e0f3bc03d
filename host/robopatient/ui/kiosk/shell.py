"""The kiosk shell both controllers (study, teaching) are built on: the two windows on their
screens, the input filter and the timers, the idle force feed between runs, the calibration
wizard, the virtual-clock pacer, the shutdown. A controller subclasses `KioskParts` (with QObject)
and provides what its docstring lists.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Mapping
from typing import Any, cast

from PySide6.QtCore import QCoreApplication, QEvent, QObject, QTimer
from PySide6.QtWidgets import QApplication

from robopatient.config import Config
from robopatient.face import load_face
from robopatient.face.pack import FacePackError
from robopatient.records import lsl
from robopatient.signal import make_pipeline
from robopatient.sources.base import Source
from robopatient.ui.kiosk import collection
from robopatient.ui.kiosk.feed import ForceFeed, IdleReader
from robopatient.ui.kiosk.input import KioskInput
from robopatient.ui.kiosk.screens import gui_app, place_kiosk_windows

LINK_BANNER = "Board disconnected - reconnecting..."


def face_or_drawn(face_config, voice: str):
    """(face, error): the configured face pack, or the drawn face and why the pack did not load."""
    try:
        return load_face(face_config, voice, 512), ""
    except FacePackError as exc:  # fall back to the drawn face, say why
        return load_face(dataclasses.replace(face_config, pack=""), voice, 512), str(exc)


class VirtualPacer:
    """Steps an engine on a VirtualClock at `speed` x real time, in a thread (not the UI's), with a
    simulated participant (study) or a scripted trainee (teaching), until `finished()`."""

    def __init__(self, engine, clock, speed: float = 10.0, autopilot=None, finished=None):
        self.engine, self.clock, self.speed, self.autopilot = engine, clock, speed, autopilot
        self.finished = finished or (lambda: engine.state.value == "end")
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="virtual-pacer", daemon=True)

    def start(self) -> "VirtualPacer":
        self._thread.start()
        return self

    def _run(self) -> None:
        real0, virt0 = time.monotonic(), self.clock.now()
        try:
            while not self._stop.is_set() and not self.finished():
                self.engine.run_virtual(self.autopilot, max_steps=1)
                ahead = (self.clock.now() - virt0) / self.speed - (time.monotonic() - real0)
                if ahead > 0:
                    time.sleep(min(ahead, 0.1))
        except BaseException as exc:  # reported to the controller, shown to the operator
            self.error = exc

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)


class KioskParts:
    """What both kiosk controllers (study, teaching) do alike with their two windows, the input,
    the timers and the idle force feed. The controller (a QObject) has config, source, feed,
    virtual, kiosk, live_profile, streams, tick(), tick_slow(), _windows() and _end_run()."""

    config: Config
    source: Source
    feed: ForceFeed
    virtual: bool
    kiosk: bool
    live_profile: Any  # the demo's LiveProfile, or None
    streams: lsl.LslStreams | None
    input: KioskInput
    idle: IdleReader | None = None
    _pipeline = None  # the idle reader's (the calibration wizard works on it)
    _windowed = False
    _shut = False
    _disposed = False
    wizard: Any = None  # the calibration wizard last opened

    def _windows(self) -> tuple:
        """(participant or trainee window, operator or instructor window)."""
        raise NotImplementedError

    def tick(self) -> None:
        """Display rate: the participant's or trainee's screen."""
        raise NotImplementedError

    def tick_slow(self) -> None:
        """A few Hz: the operator's or instructor's console."""
        raise NotImplementedError

    def _end_run(self) -> None:
        """On shutdown: end the session or exam under way (logged) and wait for its writers."""
        raise NotImplementedError

    def _install_input(self, answer_keys: Mapping[str, str]) -> KioskInput:
        """The application-wide key filter over both windows (answer keys; the demo's press key)."""
        ui = self.config.ui
        self.input = KioskInput(answer_keys, ui.demo_press_key if self.live_profile is not None else "",
                                self._windows())
        gui_app().installEventFilter(self.input)
        return self.input

    def _install_timers(self) -> None:
        """The screen watch (windows re-placed when a screen comes or goes) and the two timers:
        tick() at the display rate, tick_slow() at 5 Hz. Started by show()."""
        app = gui_app()
        app.screenAdded.connect(self._screens_changed)
        app.screenRemoved.connect(self._screens_changed)
        parent = cast(QObject, self)
        self._display = QTimer(parent)
        self._display.setInterval(max(1, int(round(1000.0 / self.config.ui.display_hz))))
        self._display.timeout.connect(self.tick)
        self._slow = QTimer(parent)
        self._slow.setInterval(200)
        self._slow.timeout.connect(self.tick_slow)

    def show(self, windowed: bool = False, drive_display: bool = True) -> None:
        """Both windows on their screens, the timers running (drive_display False: the caller
        calls tick(), as the benchmark does), the idle feed reading."""
        self.place_windows(windowed)
        if drive_display:
            self._display.start()
        self._slow.start()
        self._start_idle()
        collection.start()

    def quit(self) -> None:
        self.shutdown()
        QApplication.quit()

    def shutdown(self) -> None:
        """The end of the kiosk, once: timers stopped, the run under way ended and logged, the
        idle feed and the LSL outlets closed, both windows closed."""
        if self._shut:
            return
        self._shut = True
        self._display.stop()
        self._slow.stop()
        self._end_run()
        self._stop_idle()
        if self.streams is not None:
            self.streams.close()
        close_kiosk_windows(self.input, self._screens_changed, *self._windows())

    def dispose(self) -> None:
        """Delete the windows now: Qt objects left for interpreter exit can crash it (pyqtgraph).
        Once: a second call finds nothing left to delete."""
        if self._disposed:
            return
        self._disposed = True
        self.shutdown()
        delete_windows(*self._windows())
        collection.stop()  # after the windows are gone: no worker may free a widget meanwhile

    def place_windows(self, windowed: bool | None = None) -> None:
        """(Re)place both windows on their configured screens; called again on screen changes."""
        if windowed is not None:
            self._windowed = windowed
        screen_window, operator_window = self._windows()
        place_kiosk_windows(screen_window, operator_window, self.config.ui, kiosk=self.kiosk,
                            windowed=self._windowed)

    def _screens_changed(self, _screen=None) -> None:
        self.place_windows()

    def _start_idle(self) -> None:
        """Outside a session or exam: read the source into the feed (operator plot, calibration)."""
        if self.virtual or self.idle is not None:
            return
        self._pipeline = make_pipeline(self.config, self.source)
        streams = getattr(self, "streams", None)  # [records.lsl]: the force stream between sessions too
        pipeline = self._pipeline if streams is None else lsl.TappedPipeline(self._pipeline, streams.push_block)
        self.idle = IdleReader(self.source, pipeline, self.feed).start()

    def _stop_idle(self) -> None:
        if self.idle is not None:
            self.idle.stop()
            self.idle = None

    def _recalibrated(self) -> None:
        """The board holds new scales: the idle pipeline must convert with them."""
        self._stop_idle()
        self._start_idle()

    def _open_calibration(self) -> None:
        """The plate calibration wizard over the idle reader's pipeline, on the operator's or
        instructor's window (between runs: the caller checks)."""
        from robopatient.ui.kiosk.calibration import CalibrationWizard
        ui = self.config.ui
        self._start_idle()
        self.wizard = CalibrationWizard(self.source, self.feed, self.config.signal, ui.calibration_capture_s,
                                        pipeline=self._pipeline, min_r2=ui.calibration_min_r2,
                                        parent=self._windows()[1])
        self.wizard.saved.connect(self._recalibrated)
        self.wizard.show()

    def raise_operator(self) -> None:
        operator_window = self._windows()[1]
        operator_window.show()
        operator_window.raise_()
        operator_window.activateWindow()


def close_kiosk_windows(input_filter, on_screens, screen_window, operator_window) -> None:
    """The end of a kiosk: the application-wide input filter and screen watch removed, the close
    guards lifted, both windows closed."""
    app = gui_app()
    app.removeEventFilter(input_filter)
    app.screenAdded.disconnect(on_screens)
    app.screenRemoved.disconnect(on_screens)
    screen_window.allow_close = True
    operator_window.guard_close = False
    screen_window.close()
    operator_window.close()


def delete_windows(*windows) -> None:
    """Delete windows now: Qt objects left for interpreter exit can crash it (pyqtgraph)."""
    for w in windows:
        w.deleteLater()
    QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
