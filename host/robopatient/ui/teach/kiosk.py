r"""`robopatient kiosk --mode teach`: the teaching kiosk (trainee screen and instructor console).

    robopatient kiosk --mode teach --demo            # emulated plate: press and hold on the abdomen map
    robopatient kiosk --mode teach --source serial   # the real plate; exams back to back, unattended
    robopatient kiosk --mode teach --demo --trainee systematic --case appendicitis \
        --screenshot shot.png --exit-after 12       # a scripted trainee plays; the debrief and console as PNGs

`--case` and `--assessment` preset the instructor's choice for the next exams (the console can
change them); without `--case` the trainee chooses on the start screen. A scripted trainee plays on
a virtual clock (`--speed`, default 10 x real time) and starts its exam at once.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from typing import TYPE_CHECKING

from robopatient.config import Config
from robopatient.errors import RobopatientError

if TYPE_CHECKING:
    from robopatient.ui.kiosk.signals import EarlySignals

TRAINEE_SPEED = 10.0  # --trainee without --speed


def _resolve_case_option(controller, name: str) -> str | None:
    """The console's value for --case (a shipped name, 'surprise', or a case file), or None (printed why)."""
    from robopatient.teaching.cases import resolve_case
    from robopatient.ui.teach.console import SURPRISE
    if name in ("surprise", "random"):  # random: the name `teach run` used to give it
        return SURPRISE
    if name in controller.cases:
        return name
    try:
        case = resolve_case(name)
    except (RobopatientError, OSError) as exc:
        print(f"robopatient kiosk: --case {name}: {exc}; shipped cases: {', '.join(controller.cases)} "
              "(or 'surprise')", file=sys.stderr)
        return None
    controller.add_case(case)
    return case.name


def demo_profile(config: Config):
    """The demo's hand: pressing on the map pushes toward kiosk.demo_press_max_n with time constant
    kiosk.demo_press_rise_s, so a press held longer is harder (past the safe limit if held on)."""
    from robopatient.sources.emulator.profiles import LiveProfile
    k = config.kiosk
    return LiveProfile(press_target_n=k.demo_press_max_n, rise_tau_s=k.demo_press_rise_s,
                       cell_positions_mm=config.plate.cell_positions_mm)


def run_teach(args: argparse.Namespace, config: Config, app, early: EarlySignals | None = None) -> int:
    """Called by kiosk.run with the checked options, the configuration, the QApplication and the
    start-up's stop-signal handlers (ui.kiosk.signals.EarlySignals)."""
    from PySide6.QtCore import QTimer

    from robopatient.clock import RealClock, VirtualClock
    from robopatient.sources import open_source
    from robopatient.ui.kiosk.signals import SignalQuit
    from robopatient.ui.kiosk.start import open_player_or_silent, write_pair
    from robopatient.ui.teach.controller import TeachController
    from robopatient.ui.teach.flow import FlowEvent

    demo = args.demo or bool(args.trainee)
    clock = VirtualClock() if args.trainee else RealClock()
    source_name = "emulator" if demo else (args.source or config.acquisition.source)
    live = demo_profile(config) if source_name == "emulator" and not args.trainee else None
    try:
        source = open_source(config, source_name, port=args.port, path=args.path, profile=live, clock=clock)
    except (RobopatientError, OSError) as exc:
        print(f"robopatient kiosk: {exc}", file=sys.stderr)
        return 2
    trainee_factory = None
    if args.trainee:
        from robopatient.teaching.abdomen import AbdomenMap
        from robopatient.teaching.cases import shipped_cases
        from robopatient.teaching.scripted_trainee import make_trainee
        amap = AbdomenMap.from_config(config.teaching.abdomen)
        try:  # a bad spec fails here, with its reason, not in the middle of an exam
            make_trainee(args.trainee, next(iter(shipped_cases().values())), amap, config.teaching.seed)
        except (RobopatientError, OSError) as exc:
            print(f"robopatient kiosk: --trainee: {exc}", file=sys.stderr)
            return 2

        def trainee_factory(case):
            return make_trainee(args.trainee, case, amap, config.teaching.seed)
    source.start()
    messages: list[str] = []
    player = open_player_or_silent(config, messages)
    data_dir = args.data_dir or (tempfile.mkdtemp(prefix="robopatient-teach-") if demo else None)
    controller = TeachController(config, source, player, clock=clock, live_profile=live, data_dir=data_dir,
                                 kiosk=not args.windowed, speed=args.speed or TRAINEE_SPEED,
                                 trainee_factory=trainee_factory)
    stop: SignalQuit | None = None
    try:
        case = _resolve_case_option(controller, args.case) if args.case else ""
        if case is None:
            return 2
        controller.console.set_next_exam(case=case or None, mode="assessment" if args.assessment else None,
                                         trainee=args.trainee_id)
        controller.show(windowed=args.windowed)
        for m in messages + ([controller.face_error] if controller.face_error else []):
            controller.console.show_message(m, error=True)
            print(f"robopatient kiosk: {m}", file=sys.stderr)
        if args.trainee:  # the scripted trainee taps its case (or the instructor's) at once
            QTimer.singleShot(0, lambda: controller.flow.handle(FlowEvent.CHOOSE, choice=case if case != "*" else ""))
        if data_dir and demo:
            print(f"robopatient kiosk: exam logs in {data_dir}")
        result = {"code": 0}
        if args.exit_after is not None:
            def finish() -> None:
                if args.screenshot:
                    controller.tick()
                    controller.tick_slow()
                    app.processEvents()
                    result["code"] = 0 if write_pair(controller.trainee, controller.console, args.screenshot) else 1
                controller.quit()
            QTimer.singleShot(int(args.exit_after * 1000), finish)
        stop = SignalQuit(controller.quit, early)  # Ctrl+C / SIGTERM: the exam is ended and logged, then exit 130
        try:
            app.exec()
        finally:
            stop.close()
    finally:
        # after a stop signal the process ends at once (SignalQuit.exit_code): see ui/cli_kiosk.py
        if stop is not None and stop.received is not None:
            controller.shutdown()
        else:
            controller.dispose()
        source.close()
        player.close()
    return stop.exit_code(result["code"]) if stop is not None else result["code"]
