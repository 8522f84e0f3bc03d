"""The kiosk shell both controllers (study, teaching) are built on: the two windows on their
screens, the idle force feed between runs, the calibration wizard, the virtual-clock pacer, the
shutdown. A controller subclasses `KioskParts` (with QObject) and provides what its docstring lists.
"""

from __future__ import annotations

import dataclasses
import threading
import time

from PySide6.QtCore import QCoreApplication, QEvent

from robopatient.config import Config
from robopatient.face import load_face
from robopatient.face.pack import FacePackError
from robopatient.records import lsl
from robopatient.signal import make_pipeline
from robopatient.sources.base import Source
from robopatient.ui.kiosk.feed import ForceFeed, IdleReader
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
    """What both kiosk controllers (study, teaching) do alike with their two windows and the idle
    force feed. The controller has config, source, feed, virtual, kiosk and _windows()."""

    config: Config
    source: Source
    feed: ForceFeed
    virtual: bool
    kiosk: bool
    idle: IdleReader | None = None
    _pipeline = None  # the idle reader's (the calibration wizard works on it)
    _windowed = False

    def _windows(self) -> tuple:
        """(participant or trainee window, operator or instructor window)."""
        raise NotImplementedError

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

    def raise_operator(self) -> None:
        operator_window = self._windows()[1]
        operator_window.show()
        operator_window.raise_()
        operator_window.activateWindow()


def open_calibration(config: Config, source, feed: ForceFeed, pipeline, parent, on_saved):
    """The plate calibration wizard over the idle reader's pipeline (both kiosks, between runs)."""
    from robopatient.ui.kiosk.calibration import CalibrationWizard
    ui = config.ui
    wizard = CalibrationWizard(source, feed, config.signal, ui.calibration_capture_s, pipeline=pipeline,
                               min_r2=ui.calibration_min_r2, parent=parent)
    wizard.saved.connect(on_saved)
    wizard.show()
    return wizard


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
