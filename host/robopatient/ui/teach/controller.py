"""The teaching kiosk's controller: the trainee screen and the instructor console around one exam
engine at a time, exam after exam, unattended.

The exam engine (robopatient.teaching.engine) runs on its own thread and triggers the sounds; the
controller polls `engine.snapshot()` at display rate for the trainee screen and a few times a
second for the console, drives the trainee flow (flow) from the trainee's touches, the
engine's state and the idle timer, and starts a fresh engine for each exam. Outside an exam an
IdleReader keeps the live force (console plot, activity) flowing, as in the study kiosk. On a
VirtualClock (tests, `kiosk --trainee`) a pacer thread steps the engine with a scripted trainee.
"""

from __future__ import annotations

import dataclasses
import random
import threading
import time
from pathlib import Path

from PySide6.QtCore import QObject, Signal

from robopatient.blocks import LinkState
from robopatient.config import Config, ConfigError, with_calibration
from robopatient.errors import RobopatientError
from robopatient.records import lsl
from robopatient.records.durable import write_atomic
from robopatient.records.outbox import BackgroundSender
from robopatient.records.trainee_index import TraineeIndex, comparison_line
from robopatient.signal import make_pipeline
from robopatient.teaching.abdomen import REGION_TITLES, AbdomenMap
from robopatient.teaching.calibration import CalibrationError, calibrate, calibration_toml
from robopatient.teaching.cases import shipped_cases
from robopatient.teaching.create import new_exam
from robopatient.teaching.engine import ExamEngine
from robopatient.teaching.exam_log import list_exams, load_debrief, recover_exams
from robopatient.teaching.machine import TERMINAL, ExamState
from robopatient.ui.kiosk.feed import ForceFeed, TappedPipeline
from robopatient.ui.kiosk.input import add_shortcut
from robopatient.ui.kiosk.shell import (
    LINK_BANNER,
    KioskParts,
    VirtualPacer,
    face_or_drawn,
)
from robopatient.ui.teach.abdomen_paint import MapView
from robopatient.ui.teach.console import CHOOSE, SURPRISE, InstructorConsole, exam_row
from robopatient.ui.teach.flow import FlowEvent, IdleTimer, Screen, TraineeFlow
from robopatient.ui.teach.gauge_paint import Bands
from robopatient.ui.teach.trainee_window import TraineeView, TraineeWindow

ENGINE_EVENTS = {ExamState.ANSWERING: FlowEvent.ENGINE_ANSWERING, ExamState.DEBRIEF: FlowEvent.ENGINE_DEBRIEF,
                 ExamState.ABORTED: FlowEvent.ENGINE_ABORTED}


def today_rows(data_dir: str | Path, day: str) -> list:
    """The instructor's table at start-up: the finished exams of `day` (YYYY-MM-DD) in data_dir
    (after a restart the day's table is back; a folder that cannot be read is left out)."""
    rows = []
    for info in list_exams(data_dir, recover=False):
        created = str(info.get("created", "")).replace("T", " ")
        if info.get("status") != "finished" or not created.startswith(day):
            continue
        try:
            debrief = load_debrief(info["folder"])
        except RobopatientError:
            continue
        rows.append(exam_row(info["folder"], debrief, created[:19], str(info.get("trainee", "")),
                             str(info.get("mode", ""))))
    return rows


CAPTION_S = 4.0  # a caption of what the patient did stays this long on the exam screen


class TeachController(QObject, KioskParts):
    exam_started = Signal(object)  # the engine, before its start(): attach listeners here

    def __init__(self, config: Config, source, player=None, *, clock=None, live_profile=None,
                 data_dir: str | Path | None = None, kiosk: bool = True, speed: float = 10.0,
                 trainee_factory=None, seed: int | None = None, wall=time.monotonic):
        super().__init__()
        self.config = config
        self.source, self.player, self.clock = source, player, clock
        self.virtual = bool(clock is not None and clock.virtual)
        self.live_profile = live_profile  # demo: the map on the trainee screen presses the plate
        self.data_dir = Path(data_dir or config.teaching.data_dir)
        self.speed = speed
        self.trainee_factory = trainee_factory  # (case) -> scripted trainee, virtual clock only
        self.kiosk = kiosk
        self._wall = wall  # the idle timer's clock (wall time even on a virtual exam clock)
        self._rng = random.Random(seed)
        t = config.teaching
        self.abdomen = AbdomenMap.from_config(t.abdomen)
        self.cases = shipped_cases()
        self.bands = Bands(t.light_max_n, t.deep_min_n, t.safe_limit_n)
        self.feed = ForceFeed()
        self.engine: ExamEngine | None = None
        self.pacer: VirtualPacer | None = None
        self.hidden = False  # this exam's case is not named until the debrief
        self.exam_mode: str = t.mode
        self.debrief: dict | None = None
        self.progress_line = ""  # the trainee screen's comparison with earlier exams (set off the UI thread)
        self.shown_sample_t: float | None = None  # host arrival time of the force last shown (bench)
        self._closing: list[threading.Thread] = []
        self._reported = False
        face, self.face_error = face_or_drawn(config.face, t.voice)
        self.trainee = TraineeWindow(config.ui, self.abdomen, face)
        self.console = InstructorConsole(config, self.abdomen, [(n, c.title) for n, c in self.cases.items()],
                                         self.bands)
        self.console.set_next_exam(mode=t.mode)
        self.console.set_running(False)
        if kiosk:
            self.trainee.allow_close = False
            self.console.guard_close = True
            self.console.close_requested.connect(self._close_requested)
        self.flow = TraineeFlow(self)
        # [records]: LSL outlets and the xAPI sender exist only when configured.
        self.streams = lsl.open_streams(config, source, "teach", virtual=self.virtual)
        self.xapi_sender: BackgroundSender | None = None
        if config.records.xapi.endpoint:
            try:
                self.xapi_sender = BackgroundSender(self.data_dir, config.records.xapi).start()
            except ConfigError as exc:  # the kiosk runs on; the exams wait in the outbox for `records sync`
                self.console.show_message(f"xAPI: {exc}", error=True)
        self.console.data_dir = self.data_dir
        self.idle_timer = IdleTimer(config.kiosk.idle_return_s, self._wall())
        ui = config.ui
        self._install_input({})
        self.input.press.connect(self._press_key)
        tw = self.trainee
        tw.chosen.connect(lambda choice: self.flow.handle(FlowEvent.CHOOSE, choice=choice))
        tw.done.connect(lambda: self.flow.handle(FlowEvent.DONE))
        tw.answered.connect(lambda region: self.flow.handle(FlowEvent.ANSWER, region=region))
        tw.finished.connect(lambda: self.flow.handle(FlowEvent.FINISH))
        tw.request.connect(self.ask_patient)
        t = config.teaching
        tw.request_keys = {"ask": t.key_ask, "inspire": t.key_inspire, "cough": t.key_cough}
        tw.touched.connect(self._touched)
        tw.surface.connect(self._surface)
        self.console.abort_requested.connect(self.abort)
        self.console.calibrate_requested.connect(self.calibrate)
        self.console.bands_requested.connect(self.calibrate_bands)
        self.shortcuts = [add_shortcut(self.console, seq, fn) for seq, fn in (
            (ui.shortcut_abort, self.abort), (ui.shortcut_quit, self.quit),
            (ui.shortcut_operator, self.raise_operator))]
        self._install_timers()
        if self.data_dir.is_dir():  # a restart: exams cut off are marked, the day's table is back
            skipped: list[str] = []
            recovered = recover_exams(self.data_dir, skipped)
            self.console.set_exams(today_rows(self.data_dir, time.strftime("%Y-%m-%d")))
            self._say_recovered(recovered, skipped)

    def _say_recovered(self, folders, skipped: list[str] | None = None) -> None:
        """Exams cut off by a crash or a power cut: kept and marked; folders that could not be
        judged (malformed, links): left as they are. The instructor is told of both."""
        lines = []
        if folders:
            names = ", ".join(Path(f).name for f in folders)
            lines.append(f"{len(folders)} exam(s) were interrupted (crash or power cut) and are kept, marked: {names}")
        if skipped:
            lines.append(f"{len(skipped)} exam folder(s) could not be read and were left as they are: "
                         + "; ".join(skipped))
        if lines:
            self.console.show_message("\n".join(lines), error=True)

    def add_case(self, case) -> None:
        """A case from a file (kiosk --case FILE): offered like the shipped ones."""
        self.cases[case.name] = case
        self.console.add_case(case.name, case.title)

    # ------------------------------------------------------------------ lifecycle

    def _windows(self) -> tuple:
        return self.trainee, self.console

    # ------------------------------------------------------------------ the flow's effects

    def begin_exam(self, choice: str) -> bool:
        """A new exam: the instructor's preset case wins over the trainee's choice."""
        trainee_id, preset, mode = self.console.next_exam()
        pick = choice if preset == CHOOSE else preset
        if pick in ("", SURPRISE):
            name = self._rng.choice(sorted(self.cases))
            hidden = True
        else:  # a case the trainee picked by its title is known to them; a preset one only if the instructor says so
            name, hidden = pick, preset != CHOOSE and not self.console.known_case()
        case = self.cases.get(name)
        if case is None:
            self.console.show_message(f"unknown case {name!r}", error=True)
            return False
        self._stop_idle()
        tapped = TappedPipeline(make_pipeline(self.config, self.source), self.feed)
        pipeline = tapped if self.streams is None else lsl.TappedPipeline(tapped, self.streams.push_block)
        try:
            engine = new_exam(self.config, self.source, case, player=self.player, mode=mode, trainee_id=trainee_id,
                              data_dir=self.data_dir, clock=self.clock, pipeline=pipeline)
        except (RobopatientError, OSError) as exc:
            self.console.show_message(f"Cannot start the exam: {exc}", error=True)
            self._start_idle()
            return False
        self.engine, self.debrief, self._reported = engine, None, False
        self.progress_line = ""
        if self.streams is not None:
            engine.add_listener(lsl.exam_listener(self.streams, engine.sounds))
        self.hidden = hidden or mode == "assessment"
        self.exam_mode = mode
        self.console.set_running(True)
        self.console.trainee.clear()  # the id was for this exam; the next trainee gives their own
        self.console.show_message(f"Exam folder: {engine.folder}")
        self._say_recovered(engine.recovered, engine.skipped)
        self.exam_started.emit(engine)
        engine.start()
        if self.virtual and self.speed > 0:
            trainee = self.trainee_factory(case) if self.trainee_factory else None
            self.pacer = VirtualPacer(engine, self.clock, self.speed, trainee,
                                      finished=lambda: engine.state in TERMINAL).start()
        self.idle_timer.touch(self._wall())
        return True

    def finish_examining(self) -> None:
        if self.engine is not None:
            self.engine.done()

    def give_answer(self, region: str | None) -> None:
        if self.engine is not None:
            self.engine.answer(region)

    def end_exam(self) -> None:
        """Back to the start: an unfinished exam is aborted; the engine closes off the UI thread."""
        engine = self.engine
        if engine is None:
            return
        if self.pacer is not None:
            self.pacer.stop()
            self.pacer = None
        if engine.state not in TERMINAL:
            engine.abort()
            if self.virtual:
                engine.step()
        self._report(engine)
        self.engine = None
        closing = threading.Thread(target=engine.close, name="exam-close", daemon=True)
        closing.start()
        self._closing = [t for t in self._closing if t.is_alive()] + [closing]
        if self.live_profile is not None:
            self.live_profile.set_pressed(False)
        self.console.set_running(False)
        self._start_idle()

    # ------------------------------------------------------------------ inputs

    def _touched(self) -> None:
        self.idle_timer.touch(self._wall())

    def _surface(self, pressed: bool, x_mm: float, y_mm: float) -> None:
        if self.live_profile is not None:
            if pressed:
                self.live_profile.set_pressed(True, x_mm, y_mm)
            else:
                self.live_profile.set_pressed(False)

    def _press_key(self, held: bool) -> None:
        if self.live_profile is not None:
            self.live_profile.set_pressed(held)

    def abort(self) -> None:
        if self.engine is not None:
            self.engine.abort()

    def calibrate(self) -> None:
        if self.engine is not None:
            self.console.show_message("Calibrate between exams.", error=True)
            return
        self._open_calibration()

    def ask_patient(self, request: str) -> None:
        """The trainee asks the patient: where does it hurt (ask), breathe in (inspire), cough."""
        if self.engine is not None and self.flow.screen == Screen.EXAM:
            getattr(self.engine, request)()

    def calibrate_bands(self, folders: list) -> None:
        """Force bands from an experienced examiner's exams on this phantom (teach calibrate),
        for the exams that follow; the file goes into the data folder."""
        if self.engine is not None and self.engine.state not in TERMINAL:
            self.console.show_message("Calibrate the bands between exams.", error=True)
            return
        if not folders:
            self.console.show_message("Select the examiner's exams (a light pass, a deep pass, then one limit "
                                      "press) in Today's exams, then calibrate.", error=True)
            return
        out = self.data_dir / "phantom-bands.toml"
        try:
            cal = calibrate(folders, self.config.teaching)
            write_atomic(out, calibration_toml(cal).encode("utf-8"))
            config = dataclasses.replace(self.config, teaching=dataclasses.replace(self.config.teaching,
                                                                                   calibration=str(out)))
            self.config = with_calibration(config)
        except (CalibrationError, ConfigError, OSError) as exc:
            self.console.show_message(f"Bands not calibrated: {exc}", error=True)
            return
        t = self.config.teaching
        self.bands = Bands(t.light_max_n, t.deep_min_n, t.safe_limit_n)
        self.console.show_message(f"Bands calibrated for the next exams ({out}): light up to {t.light_max_n:.1f} N, "
                                  f"deep from {t.deep_min_n:.1f} N, limit {t.safe_limit_n:.1f} N")

    def _close_requested(self) -> None:
        if self.engine is not None and self.engine.state not in TERMINAL:
            self.console.show_message(f"An exam is running: abort it ({self.config.ui.shortcut_abort}) "
                                      "before closing.", error=True)
            return
        self.quit()

    # ------------------------------------------------------------------ display

    def _map_view(self, snap) -> MapView:
        if snap is None:
            return MapView()
        pressing = snap.force_n >= self.config.teaching.touch_min_n
        return MapView(light=frozenset(snap.covered_light), deep=frozenset(snap.covered_deep),
                       hand_uv=snap.body_uv if pressing else None, pressing=pressing,
                       tender=frozenset(snap.pointing))  # where the patient pointed when asked

    def tick(self) -> None:
        """Display rate: the trainee screen."""
        now = self._wall()
        latest = self.feed.latest()
        self.shown_sample_t = latest[0] if latest else None
        force = latest[1] if latest else 0.0
        snap = self.engine.snapshot() if self.engine is not None else None
        if snap is not None:
            event = ENGINE_EVENTS.get(snap.state)
            if event:
                self.flow.handle(event)
            if snap.debrief is not None and self.debrief is None:
                self.debrief = snap.debrief.to_dict()
                self._report(self.engine)
        if force > self.config.kiosk.activity_force_n:
            self.idle_timer.touch(now)
        if self.flow.screen != Screen.START and self.idle_timer.expired(now):
            self.flow.handle(FlowEvent.IDLE)
            snap = None
        self.trainee.show_view(self._view(snap, force, now))

    def _view(self, snap, force: float, now: float) -> TraineeView:
        screen = self.flow.screen
        banner = ""
        link = snap.link if snap is not None else self.source.status().state.value
        if link not in (LinkState.CONNECTED.value, ""):
            banner = LINK_BANNER
        _, preset, mode = self.console.next_exam()
        if screen == Screen.START:
            choices = tuple((n, c.title) for n, c in self.cases.items()) if preset == CHOOSE else ()
            if preset == SURPRISE or mode == "assessment":  # the trainee finds out by examining
                title = ""
            elif self.console.known_case():
                title = getattr(self.cases.get(preset), "title", "")
            else:  # a preset practice case, not named: no diagnosis before the debrief
                title = "a practice patient" if preset in self.cases else ""
            return TraineeView(Screen.START, choices=choices, preset=title, mode=mode, bands=self.bands,
                               force_n=force, banner=banner)
        view = TraineeView(
            screen, mode=self.exam_mode, bands=self.bands, force_n=force, banner=banner,
            case_title="" if (self.hidden or snap is None) else snap.case_title,
            pain=snap.pain if snap is not None else 0.0, level=snap.level if snap is not None else None,
            examining=snap is not None and snap.state == ExamState.EXAMINING,
            map=self._map_view(snap), show_map=self.exam_mode == "practice",
            surface=self.live_profile is not None, debrief=self.debrief, progress=self.progress_line,
            history=self._history(), caption=self._caption(snap))
        if screen == Screen.DEBRIEF:
            view = dataclasses.replace(view, idle_left_s=self.idle_timer.remaining(now))
        return view

    def _history(self) -> str:
        """The case's history at the exam's start; hidden in assessment if the instructor says so."""
        case = self.engine.case if self.engine is not None else None
        if case is None or case.history is None or (
                self.exam_mode == "assessment" and not self.config.teaching.history_in_assessment):
            return ""
        return case.history.text()

    def _caption(self, snap) -> str:
        """What the patient just did or said, for CAPTION_S; where they pointed, when the map is hidden."""
        if snap is None or not snap.caption or snap.t_s - snap.caption_t_s > CAPTION_S:
            return ""
        if snap.pointing and self.exam_mode != "practice" and snap.caption_t_s == self._asked_t(snap):
            return f"{snap.caption} (points to: {', '.join(REGION_TITLES[r] for r in snap.pointing)})"
        return snap.caption

    def _asked_t(self, snap) -> float | None:
        asks = self.engine.asks if self.engine is not None else []
        return asks[-1] if asks else None

    def tick_slow(self) -> None:
        """A few Hz: the instructor console."""
        con = self.console
        con.show_status(self.source.status())
        engine = self.engine
        snap = engine.snapshot() if engine is not None else None
        if engine is not None and snap is not None:
            for ev in engine.events():
                if ev.kind == "error":
                    con.show_message(str(ev.data.get("message", "")), error=True)
            hidden = " (hidden from the trainee)" if self.hidden else ""
            con.show_state(f"{snap.state.value}: {snap.case_title}{hidden}, {snap.mode}, {snap.t_s:.0f} s")
            if self.pacer is not None and self.pacer.error is not None:
                con.show_message(f"exam stopped: {self.pacer.error}", error=True)
        else:
            con.show_state(f"waiting for a trainee ({self.flow.screen.value} screen)")
        live = self._map_view(snap)
        if self.engine is not None:  # the instructor sees the case's tender sites; the trainee never does
            live = dataclasses.replace(live, tender=frozenset(self.engine.case.tender_regions), labels=True,
                                       orient=True)
        con.show_live(live, snap.pain if snap is not None else None,
                      snap.level if snap is not None else None)
        con.show_plot(self.feed.window(self.config.ui.plot_window_s))

    def _report(self, engine) -> None:
        """A finished exam goes into the instructor's table once."""
        if self._reported or engine is None:
            return
        snap = engine.snapshot()
        if snap.debrief is None:
            return
        self._reported = True
        d = self.debrief or snap.debrief.to_dict()
        self.console.add_exam(exam_row(engine.folder, d, time.strftime("%Y-%m-%d %H:%M:%S")))
        if self.xapi_sender is not None:
            self.xapi_sender.notify()  # its statements go to the outbox and out, off the UI thread
        if engine.trainee_id:
            # joined at shutdown like the exam closes: a thread must not drop the controller's last
            # reference (a QObject deleted off the UI thread deadlocks against the windows' teardown)
            progress = threading.Thread(target=self._compare, args=(engine.trainee_id, Path(engine.folder)),
                                        name="trainee-progress", daemon=True)
            progress.start()
            self._closing.append(progress)

    def _compare(self, trainee: str, folder: Path) -> None:
        """The one line of the debrief screen, from the trainee index (a worker thread: reading many
        exams must not stall the screen)."""
        try:
            with TraineeIndex(self.data_dir) as index:
                index.update()
                found = index.history(trainee)
        except OSError:
            return  # no line: the debrief itself is what matters
        if found and self.engine is not None and Path(self.engine.folder) == folder:
            self.progress_line = comparison_line(found[0], folder.name)

    # ------------------------------------------------------------------ shutdown

    def _end_run(self) -> None:
        if self.engine is not None:
            self.end_exam()
        for t in self._closing:
            t.join(timeout=5.0)
        if self.xapi_sender is not None:
            self.xapi_sender.stop()
