"""`robopatient kiosk`: the participant and operator windows around one session engine.

    robopatient kiosk --demo                         # emulator; hold the mouse button or Space to press
    robopatient kiosk --source serial [--port P]     # the real plate
    robopatient kiosk --demo --screenshot shot.png --exit-after 5   # headless check: two PNGs, then exit

The demo runs every phase of the study (tare, practice, trials, break, voice switch, end with the
learned mapping) with the default voices and the drawn face, shortened for a visitor
(`ui.demo_*`; `--full` for the study's numbers). `--autopilot parametric --speed 20` lets a
simulated participant do the pressing and answering on an accelerated (virtual) clock.

`--mode teach` (or `kiosk.mode = "teach"` in the configuration) opens the teaching kiosk instead:
the trainee screen and the instructor console (robopatient.ui.teach.kiosk).

Operator chords (ui.shortcut_*) act only in the operator window; abort and quit need a second
press. Exit status 3 is the operator's deliberate stop (quit chord, or the operator window closed
between sessions): the autostart units restart the kiosk after any other exit.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from robopatient.config import ConfigError, load_config
from robopatient.errors import RobopatientError
from robopatient.sources import REPLAY_PATH_HELP, SOURCE_NAMES
from robopatient.ui.kiosk.start import open_player_or_silent, operator_path, write_pair  # noqa: F401 (operator_path: API)

if TYPE_CHECKING:
    from robopatient.ui.kiosk.signals import EarlySignals

STUDY_ONLY = ("full", "participant", "voice", "start", "autopilot")
TEACH_ONLY = ("trainee", "case", "assessment", "trainee_id")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", help="TOML config file (default: the study's numbers)")
    parser.add_argument("--mode", choices=("study", "teach"),
                        help="the study protocol or the teaching kiosk (default: kiosk.mode, 'study')")
    parser.add_argument("--demo", action="store_true",
                        help="emulated plate driven by the mouse button / space bar; starts a session at once")
    parser.add_argument("--full", action="store_true", help="demo: the full study protocol instead of the short one")
    parser.add_argument("--source", choices=SOURCE_NAMES,
                        help="force source (default: acquisition.source; emulator with --demo)")
    parser.add_argument("--port", help="serial port of the board (default: found by USB id)")
    parser.add_argument("--path", help=REPLAY_PATH_HELP)
    parser.add_argument("--participant", help="participant id; with --start the session begins at once")
    parser.add_argument("--voice", default="", help="first voice (default: counterbalanced by participant number)")
    parser.add_argument("--start", action="store_true", help="start the session immediately (needs --participant)")
    parser.add_argument("--data-dir", help="session folders go here (default: session.data_dir; demo: a temp folder)")
    parser.add_argument("--windowed", action="store_true", help="ordinary windows instead of the kiosk's fullscreen")
    parser.add_argument("--fullscreen", action="store_true", help="demo: fullscreen participant window")
    parser.add_argument("--autopilot", action="append", metavar="SPEC",
                        help="simulated participant: 'parametric' or a participant file (per voice; repeatable)")
    parser.add_argument("--speed", type=float, default=0.0,
                        help="run on a virtual clock at this multiple of real time (with --autopilot)")
    parser.add_argument("--screenshot", metavar="PATH",
                        help="with --exit-after: save the participant window to PATH and the operator window "
                             "to PATH with -operator before the extension")
    parser.add_argument("--exit-after", type=float, metavar="S", help="quit after S seconds")
    teach = parser.add_argument_group("teaching mode (--mode teach)")
    teach.add_argument("--case", help="the next exams' case: a shipped case name, or 'surprise' for a hidden "
                                      "random one (old name: random; default: the trainee chooses on the screen)")
    teach.add_argument("--assessment", action="store_true", help="assessment exams: the map is hidden")
    teach.add_argument("--trainee-id", help="trainee id recorded with the next exam")
    teach.add_argument("--trainee", metavar="SPEC",
                       help="a scripted trainee plays the exam on the emulator: systematic, careless, random or "
                            "a file of timed presses (on a virtual clock at --speed, default 10)")


def demo_session(ui) -> dict:
    """SessionConfig overrides of the short demo protocol."""
    return {"familiarisation_trials": ui.demo_familiarisation_trials, "trials_per_voice": ui.demo_trials_per_voice,
            "block_size": ui.demo_block_size, "break_after_trial": ui.demo_break_after_trial,
            "break_s": ui.demo_break_s, "voice_break_s": ui.demo_voice_break_s}


def _check_mode(args: argparse.Namespace, mode: str) -> str | None:
    other = TEACH_ONLY if mode == "study" else STUDY_ONLY
    given = [f"--{k.replace('_', '-')}" for k in other if getattr(args, k, None)]
    if given:
        return f"{', '.join(given)} only apply to --mode {'teach' if mode == 'study' else 'study'}"
    return None


def _check(args: argparse.Namespace) -> str | None:
    if args.screenshot and args.exit_after is None:
        return "--screenshot needs --exit-after S (when to take it)"
    if args.exit_after is not None and not 0 <= args.exit_after < 1e7:  # also nan and inf
        return f"--exit-after must be a number of seconds >= 0, not {args.exit_after}"
    if not 0 <= args.speed < 1e6:
        return f"--speed must be a multiple of real time >= 0, not {args.speed}"
    if args.start and not (args.participant or args.demo):
        return "--start needs --participant ID"
    if args.speed and not (args.autopilot or args.trainee):
        return ("--speed runs a virtual clock, which only a simulated participant can use: add --autopilot "
                "(teaching: --trainee)")
    if args.speed < 0:
        return "--speed must be > 0"
    for opt, given in (("--autopilot", args.autopilot), ("--trainee", args.trainee)):
        if given and (args.source or "emulator") != "emulator" and not args.demo:
            return f"{opt} presses the emulated plate: use --source emulator or --demo"
    return None


def run(args: argparse.Namespace) -> int:
    problem = _check(args)
    if problem:
        print(f"robopatient kiosk: {problem}", file=sys.stderr)
        return 2
    try:
        config = load_config(args.config)
    except ConfigError as exc:
        print(f"robopatient kiosk: {exc}", file=sys.stderr)
        return 2
    mode = args.mode or config.kiosk.mode
    problem = _check_mode(args, mode)
    if problem:
        print(f"robopatient kiosk: {problem}", file=sys.stderr)
        return 2
    if args.demo and not args.fullscreen:
        config = dataclasses.replace(config, ui=dataclasses.replace(config.ui, fullscreen=False, hide_cursor=False))

    from robopatient.ui.kiosk.display import NO_DISPLAY_HINT, display_problem
    no_display = display_problem()
    if no_display:
        print(f"robopatient kiosk: {no_display}; {NO_DISPLAY_HINT}", file=sys.stderr)
        return 2

    from robopatient.ui.kiosk.signals import EarlySignals
    early = EarlySignals()  # until SignalQuit takes over: Ctrl+C ends the start-up at once, never inside an import

    from PySide6.QtWidgets import QApplication

    from robopatient.records.instance import InstanceLock, KioskRunning
    lock = None
    if args.data_dir or not (args.demo or args.autopilot or args.trainee):  # a demo's temporary folder is its own
        try:
            lock = InstanceLock(args.data_dir or (config.teaching.data_dir if mode == "teach"
                                                  else config.session.data_dir)).acquire()
        except KioskRunning as exc:
            print(f"robopatient kiosk: {exc}", file=sys.stderr)
            return 2
    app = QApplication.instance() or QApplication([sys.argv[0]])
    app.setApplicationName("Robopatient")
    try:
        if mode == "teach":
            from robopatient.ui.teach.kiosk import run_teach
            return run_teach(args, config, app, early)
        return _run_study(args, config, app, early)
    finally:
        early.close()
        if lock is not None:
            lock.release()


def _run_study(args: argparse.Namespace, config, app, early: EarlySignals) -> int:
    from PySide6.QtCore import QTimer

    from robopatient.clock import RealClock, VirtualClock
    from robopatient.learning.factory import preload
    from robopatient.sources import open_source
    from robopatient.sources.emulator.profiles import LiveProfile
    from robopatient.ui.kiosk.signals import SignalQuit
    from robopatient.ui.study.controller import KioskController
    preload(config.learning)  # before any window: torch's import would freeze them (learning.factory.preload)
    autopilot_specs = args.autopilot or []
    demo = args.demo or bool(autopilot_specs)
    clock = VirtualClock() if args.speed else RealClock()
    source_name = "emulator" if demo else (args.source or config.acquisition.source)
    live = LiveProfile() if (source_name == "emulator" and not autopilot_specs) else None
    try:
        source = open_source(config, source_name, port=args.port, path=args.path, profile=live, clock=clock)
    except (RobopatientError, OSError) as exc:
        print(f"robopatient kiosk: {exc}", file=sys.stderr)
        return 2
    source.start()
    messages: list[str] = []
    player = open_player_or_silent(config, messages)
    data_dir = args.data_dir or (tempfile.mkdtemp(prefix="robopatient-demo-") if demo else None)
    autopilot_factory = None
    if autopilot_specs:
        from robopatient.session.autopilot import Autopilot, load_participants
        participants = load_participants(autopilot_specs)

        def autopilot_factory(engine):
            pilot = Autopilot(engine, source, participants)
            if not clock.virtual:
                pilot.start()
            return pilot
    overrides = demo_session(config.ui) if (demo and not args.full) else None
    controller = KioskController(config, source, player, clock=clock, live_profile=live, data_dir=data_dir,
                                 kiosk=not args.windowed, speed=args.speed or 1.0,
                                 autopilot_factory=autopilot_factory if clock.virtual else None,
                                 session_overrides=overrides)
    if autopilot_specs and not clock.virtual:
        controller.session_started.connect(autopilot_factory)
    controller.show(windowed=args.windowed)
    if args.config:  # the console names the file it runs with, not "defaults"
        controller.operator.config_path.setText(str(Path(args.config).resolve()))
    for m in messages + ([controller.face_error] if controller.face_error else []):
        controller.operator.show_message(m, error=True)
        print(f"robopatient kiosk: {m}", file=sys.stderr)
    participant = args.participant or ("D1" if demo else "")
    if participant:
        controller.operator.participant.setText(participant)
    if args.voice:
        i = controller.operator.first_voice.findData(args.voice)
        if i < 0:
            print(f"robopatient kiosk: unknown voice {args.voice!r}; session.voices are "
                  f"{', '.join(config.session.voices)}", file=sys.stderr)
            controller.dispose()
            return 2
        controller.operator.first_voice.setCurrentIndex(i)
    if demo or args.start:
        # Once the participant window has drawn its first frame: creating the session, and the
        # agents' torch import that follows on its worker thread, then never delay that frame.
        def start_after_first_frame(_t: float) -> None:
            controller.participant.painted.disconnect(start_after_first_frame)
            QTimer.singleShot(0, lambda: controller.start_session(participant, args.voice))
        controller.participant.painted.connect(start_after_first_frame)
    if data_dir and demo:
        print(f"robopatient kiosk: session logs in {data_dir}")
    result: dict[str, int | None] = {"code": None}
    if args.exit_after is not None:
        def finish() -> None:
            if args.screenshot:
                result["code"] = 0 if save_screenshots(controller, args.screenshot) else 1
            controller.quit()
        QTimer.singleShot(int(args.exit_after * 1000), finish)
    stop = SignalQuit(controller.quit, early)  # Ctrl+C / SIGTERM: the operator's quit, then exit 130
    try:
        app.exec()
    finally:
        # After a stop signal the process ends at once (SignalQuit.exit_code): no interpreter
        # teardown for live windows to crash, so deleting them would only delay the exit.
        if stop.received is not None:
            controller.shutdown()
        else:
            controller.dispose()
        stop.close()
        source.close()
        player.close()
    return stop.exit_code(controller.exit_code if result["code"] is None else result["code"])


def save_screenshots(controller, path: str | Path) -> bool:
    """Render both windows to PNG (the participant window with every face frame ready)."""
    from PySide6.QtWidgets import QApplication
    controller.tick()
    controller.tick_slow()
    QApplication.processEvents()  # layouts follow the new texts
    return write_pair(controller.participant, controller.operator, path)
