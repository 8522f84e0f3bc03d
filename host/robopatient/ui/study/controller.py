"""The kiosk controller: one session engine, two windows, the inputs, the screens.

The engine runs the protocol on its own threads (acquisition, worker); the controller polls
`engine.snapshot()` at display rate and drains `engine.events()` for the operator's tables, so
no I/O or learning ever runs on the UI thread. On a VirtualClock (tests, `kiosk --speed`) a
pacer thread steps the engine at a multiple of real time instead.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, TypeVar

from PySide6.QtCore import QEventLoop, QObject, QTimer, Signal

from robopatient.answers import Answer
from robopatient.blocks import LinkState
from robopatient.config import Config, load_config
from robopatient.errors import RobopatientError
from robopatient.records import lsl
from robopatient.session.create import new_session  # at kiosk start: imported at Start, it froze the windows
from robopatient.session.machine import TRIAL_STATES, State
from robopatient.signal import make_pipeline
from robopatient.ui.kiosk.feed import ForceFeed, IdleReader, TappedPipeline
from robopatient.ui.kiosk.input import add_shortcut
from robopatient.ui.kiosk.shell import (
    LINK_BANNER,
    KioskParts,
    VirtualPacer,
    face_or_drawn,
)
from robopatient.ui.study.operator import ConsoleRow, OperatorWindow
from robopatient.ui.study.participant import ParticipantWindow
from robopatient.ui.study.view import MappingLine, ParticipantView, mapping_lines, mapping_title, participant_view

if TYPE_CHECKING:
    from robopatient.session.engine import SessionEngine

T = TypeVar("T")

# The kiosk's exit status for a deliberate stop by the operator: the autostart units restart the
# kiosk after any other exit (crash, signal, exit 0), so an unattended kiosk comes back by itself.
MAINTENANCE_EXIT = 3
CONFIRM_S = 3.0  # abort and quit act on a second press of their chord within this many seconds


def console_row(data: dict) -> ConsoleRow:
    """A ConsoleRow from the engine's "trial" event (no answer is asked on an unreached trial)."""
    flags = str(data.get("flags") or "").split(";")
    reached = "unreached" not in flags
    answer = Answer.parse(str(data.get("answer") or "")) if reached else None

    def num(key: str) -> float:
        v = data.get(key)
        return float(v) if v is not None else math.nan

    return ConsoleRow(int(data.get("seq", 0)), str(data.get("voice", "")), str(data.get("phase", "")),
                    int(data.get("trial", 0)), num("target_n"), int(data.get("track") or 0), num("amplitude"),
                    num("pitch"), reached, answer, num("latency_s"), bool(data.get("valid", True)))


def while_drawing(work: Callable[[], T]) -> T:
    """`work()` on a helper thread while the UI thread goes on with its timers and paints (input
    and signals wait until it is done); its result, or its exception raised here. Creating a
    session writes and fsyncs its folder: 50-300 ms on a busy disk, a visible freeze of both
    windows when done on the UI thread (bench ui: ui_block_ms_max_session_start)."""
    box: dict[str, Any] = {}

    def run() -> None:
        try:
            box["value"] = work()
        except BaseException as exc:  # noqa: BLE001 - re-raised on the caller's thread
            box["error"] = exc

    thread = threading.Thread(target=run, name="session-create", daemon=True)
    thread.start()
    loop = QEventLoop()
    poll = QTimer()
    poll.setInterval(2)
    poll.timeout.connect(lambda: None if thread.is_alive() else loop.quit())
    poll.start()
    if thread.is_alive():
        loop.exec(QEventLoop.ProcessEventsFlag.ExcludeUserInputEvents
                  | QEventLoop.ProcessEventsFlag.ExcludeSocketNotifiers)
    poll.stop()
    thread.join()
    if "error" in box:
        raise box["error"]
    return box["value"]


class KioskController(QObject, KioskParts):
    session_started = Signal(object)  # the engine, before its start(): attach listeners here

    def __init__(self, config: Config, source, player=None, *, clock=None, live_profile=None,
                 data_dir: str | Path | None = None, kiosk: bool = True, speed: float = 10.0,
                 autopilot_factory=None, session_overrides: dict | None = None, agent_factory=None):
        super().__init__()
        self.config = config
        self.source, self.player, self.clock = source, player, clock
        self.virtual = bool(clock is not None and clock.virtual)
        # LSL outlets, only with [records.lsl] enabled: fed by every session and, between them, the idle reader.
        self.streams = lsl.open_streams(config, source, "study", virtual=self.virtual)
        self.live_profile = live_profile  # demo: LiveProfile driven by mouse / space bar
        self.data_dir = data_dir
        self.speed = speed
        self.autopilot_factory = autopilot_factory  # (engine) -> autopilot, virtual clock only
        self.session_overrides = session_overrides or {}
        self.agent_factory = agent_factory  # None: the engine's default (learning.make_agent)
        self.feed = ForceFeed()
        self.engine: SessionEngine | None = None
        self.pacer: VirtualPacer | None = None
        self.idle: IdleReader | None = None
        self._pipeline = None
        self._faces: dict[str, object] = {}
        self.face_error = ""  # a face pack that could not load (the drawn face is shown instead)
        self.shown_sample_t: float | None = None  # host arrival time of the force last shown
        self._mappings: dict[str, tuple] = {}
        self._voice = ""
        self._ended_reported = False
        self._starting = False
        self._windowed = False
        self._closing: threading.Thread | None = None  # engine.close() of the last session
        s = config.session
        ui = config.ui
        self.participant = ParticipantWindow(ui, config.face, self._face_for(s.voices[0]), s.answer_keys,
                                             full_scale_n=max(s.targets_n))
        self.operator = OperatorWindow(config)
        if kiosk:
            self.participant.allow_close = False
            self.operator.guard_close = True
            self.operator.close_requested.connect(self._close_requested)
        self._install_input(s.answer_keys)
        self.input.answer.connect(self.answer)
        self.input.press.connect(self.press)
        self.participant.answered.connect(lambda key: self.answer(key, time.monotonic()))
        self.participant.pressed.connect(self.press)
        op = self.operator
        op.start_requested.connect(self.start_session)
        op.pause_requested.connect(self.pause)
        op.resume_requested.connect(self.resume)
        op.abort_requested.connect(self.abort)
        op.calibrate_requested.connect(self.calibrate)
        self.shortcuts = [add_shortcut(self.operator, seq, fn) for seq, fn in (
            (ui.shortcut_pause, self.pause), (ui.shortcut_resume, self.resume),
            (ui.shortcut_abort, self.confirm_abort), (ui.shortcut_quit, self.confirm_quit),
            (ui.shortcut_operator, self.raise_operator))]
        self.exit_code = 0  # MAINTENANCE_EXIT once the operator stopped the kiosk deliberately
        self._armed: dict[str, float] = {}  # chord -> when its first press asked for confirmation
        self._install_timers()
        self.kiosk = kiosk

    # ------------------------------------------------------------------ lifecycle

    def show(self, windowed: bool = False, drive_display: bool = True) -> None:
        """Show both windows (KioskParts.show), torch loading meanwhile."""
        # The agents need torch (~1-2 s to import): load it now, off the UI thread, so that
        # pressing Start does not freeze the windows.
        threading.Thread(target=importlib.import_module, args=("robopatient.learning.factory",),
                         name="warm-up", daemon=True).start()
        KioskParts.show(self, windowed, drive_display)

    def _windows(self) -> tuple:
        return self.participant, self.operator

    def _face_for(self, voice: str):
        face = self._faces.get(voice)
        if face is None:
            face, error = face_or_drawn(self.config.face, voice)
            self.face_error = error or self.face_error
            self._faces[voice] = face
        return face

    # ------------------------------------------------------------------ session control

    def start_session(self, participant_id: str, first_voice: str = "", config_path: str = "") -> bool:
        if self._starting:
            return False  # a Start while the last one is still creating its session folder
        if self.engine is not None and self.engine.state != State.END:
            self.operator.show_message("A session is running; abort it first.", error=True)
            return False
        try:
            config = load_config(config_path) if config_path else self.config
            if self.session_overrides:
                config = dataclasses.replace(config, session=dataclasses.replace(config.session,
                                                                                  **self.session_overrides))
            voices = None
            if first_voice:
                voices = [first_voice] + [v for v in config.session.voices if v != first_voice]
        except RobopatientError as exc:  # ConfigError among them
            self.operator.show_message(str(exc), error=True)
            return False
        self._stop_idle()
        tapped = TappedPipeline(make_pipeline(config, self.source), self.feed)
        pipeline = tapped if self.streams is None else lsl.TappedPipeline(tapped, self.streams.push_block)
        def create():
            return new_session(config, self.source, participant_id, data_dir=self.data_dir, player=self.player,
                               clock=self.clock, pipeline=pipeline, voices=voices, agent_factory=self.agent_factory,
                               extra_meta={"kiosk": {"demo": self.live_profile is not None}})
        self._starting = True
        try:
            # real time: the windows keep drawing while the folder is written (a virtual clock has nobody waiting)
            engine = create() if self.virtual else while_drawing(create)
        except (RobopatientError, OSError) as exc:
            self.operator.show_message(f"Cannot start: {exc}", error=True)
            self._start_idle()
            return False
        finally:
            self._starting = False
        if self._shut:  # the kiosk was closed while the session was being created
            engine.close()
            return False
        self.engine = engine
        if self.streams is not None:
            engine.add_listener(lsl.session_listener(self.streams))
        self._mappings.clear()
        self._ended_reported = False
        self.operator.clear_session()
        self.operator.set_running(True)
        self.operator.show_message(f"Session folder: {engine.folder}")
        self.session_started.emit(engine)  # before start(): listeners see every event
        if self.virtual:
            autopilot = self.autopilot_factory(engine) if self.autopilot_factory else None
            engine.start()
            if self.speed > 0:  # speed 0: the caller steps the engine (tests)
                self.pacer = VirtualPacer(engine, self.clock, self.speed, autopilot).start()
        else:
            engine.start()
        return True

    def answer(self, key: str, t: float | None = None) -> None:
        if self.engine is not None:
            # A virtual clock has its own time line: let the engine stamp the key.
            self.engine.answer(key, None if self.virtual else t)

    def press(self, held: bool) -> None:
        if self.live_profile is not None:
            self.live_profile.set_pressed(held)

    def pause(self) -> None:
        if self.engine is not None:
            self.engine.pause("paused by the operator")

    def resume(self) -> None:
        if self.engine is not None:
            self.engine.resume()

    def abort(self) -> None:
        if self.engine is not None:
            self.engine.abort()

    def _confirmed(self, what: str, chord: str) -> bool:
        """True on the second press of `chord` within CONFIRM_S; the first one asks for it."""
        now = time.monotonic()
        if now - self._armed.pop(what, -math.inf) <= CONFIRM_S:
            return True
        self._armed[what] = now
        self.operator.show_message(f"Press {chord} again within {CONFIRM_S:g} s to {what}.", error=True)
        return False

    def confirm_abort(self) -> None:
        if self.engine is not None and self.engine.state != State.END and \
                self._confirmed("abort the session", self.config.ui.shortcut_abort):
            self.abort()

    def _session_running(self) -> bool:
        if self.engine is not None and self.engine.state != State.END:
            self.operator.show_message(f"A session is running: abort it ({self.config.ui.shortcut_abort}) "
                                       "before closing.", error=True)
            return True
        return False

    def confirm_quit(self) -> None:
        """The operator's quit chord: a maintenance stop (not restarted), confirmed, between sessions."""
        if not self._session_running() and self._confirmed("stop the kiosk", self.config.ui.shortcut_quit):
            self.exit_code = MAINTENANCE_EXIT
            self.quit()

    def _close_requested(self) -> None:
        if not self._session_running():
            self.exit_code = MAINTENANCE_EXIT
            self.quit()

    def calibrate(self) -> None:
        if self.engine is not None and self.engine.state != State.END:
            self.operator.show_message("Calibrate between sessions.", error=True)
            return
        self._open_calibration()

    # ------------------------------------------------------------------ display

    def _banner(self, link: str) -> str:
        return LINK_BANNER if link not in (LinkState.CONNECTED.value, "") else ""

    def tick(self) -> None:
        """Display rate: the participant window. The force comes from the feed, the freshest
        sample (and its arrival time, for the latency benchmark); the state from the engine."""
        engine = self.engine
        latest = self.feed.latest()
        self.shown_sample_t = latest[0] if latest else None
        if engine is None:
            st = self.source.status()
            view = ParticipantView("idle", force_n=latest[1] if latest else 0.0, banner=self._banner(st.state.value))
        else:
            snap = engine.snapshot()
            if snap.voice and snap.voice != self._voice:
                self._voice = snap.voice
                self.participant.set_face(self._face_for(snap.voice))
            if snap.voice and snap.mapping:
                self._mappings[snap.voice] = snap.mapping
            view = participant_view(snap, self._banner(snap.link))
            if snap.state == State.LEARN:  # between trials: keep the last trial's screen, live force
                last = self.participant.view
                view = dataclasses.replace(last, force_n=view.force_n, banner=view.banner, countdown_s=None)
            if snap.state == State.END and self._mappings:
                view = dataclasses.replace(view, mapping=self._all_mappings())
            if latest is not None:
                view = dataclasses.replace(view, force_n=latest[1])
        self.participant.show_view(view)

    def _all_mappings(self) -> tuple:
        voices = list(self._mappings)
        out: list[MappingLine] = []
        for v in voices:
            out.extend(mapping_lines(self._mappings[v], v if len(voices) > 1 else ""))
        return tuple(out)

    def tick_slow(self) -> None:
        """A few Hz: the operator console."""
        op = self.operator
        op.show_status(self.source.status())
        engine = self.engine
        target = None
        if engine is not None:
            snap = engine.snapshot()
            for ev in engine.events():
                if ev.kind == "trial":
                    op.add_trial(console_row(ev.data))
                elif ev.kind == "error":
                    op.show_message(str(ev.data.get("message", "")), error=True)
            state = snap.state
            detail = f" - {snap.paused_reason}" if snap.paused_reason else ""
            trial = f"  {snap.voice} {'practice' if snap.familiarisation else 'trial'} {snap.trial}/" \
                    f"{snap.trials_in_phase}" if snap.trial else ""
            op.show_state(f"{state}{detail}{trial}")
            if not math.isnan(snap.target_n) and state in TRIAL_STATES:
                target = snap.target_n
            op.show_policy(snap.policy)
            ended = state == State.END
            if snap.mapping and (snap.stop_rule_met or ended):
                title = mapping_title(ended, snap.agrees_in_window, engine.prior_label,
                                      engine.config.learning.agent)
                op.show_mapping(self._all_mappings() if ended else mapping_lines(snap.mapping), title)
            op.set_running(not ended, paused=state == "paused")
            if snap.error:
                op.show_message(snap.error, error=True)
            if self.pacer is not None and self.pacer.error is not None:
                op.show_message(f"session stopped: {self.pacer.error}", error=True)
            if ended and not self._ended_reported:
                self._ended_reported = True
                self._finish_session()
        op.show_plot(self.feed.window(self.config.ui.plot_window_s), target)

    def _finish_session(self) -> None:
        engine = self.engine
        if engine is None:
            return
        if self.pacer is not None:
            self.pacer.stop()
            self.pacer = None
        for ev in engine.events():
            if ev.kind == "trial":
                self.operator.add_trial(console_row(ev.data))
        # close() joins the engine's threads and flushes its event log: not on the UI thread.
        self._closing = threading.Thread(target=engine.close, name="session-close", daemon=True)
        self._closing.start()
        self.operator.set_running(False)
        self._start_idle()

    # ------------------------------------------------------------------ shutdown

    def _end_run(self) -> None:
        if self.pacer is not None:
            self.pacer.stop()
        engine = self.engine
        if engine is not None and engine.state != State.END:  # quitting mid-session: log the abort
            engine.abort()
            if self.virtual:
                engine.step()
            else:
                engine.wait(2.0)
        if engine is not None:
            engine.close()
        if self._closing is not None:
            self._closing.join(timeout=5.0)



