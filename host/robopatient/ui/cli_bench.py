"""`robopatient bench ui`: participant-window frame time, force-to-screen delay, UI-thread blocking.

One live kiosk (controller, engine, emulator, both windows; offscreen when there is no display)
runs a demo session on the real clock; the emulated plate is pressed and released every 0.8 s
(LiveProfile), so the face sweeps its levels and the bar goes green and red.

- frame_ms: the participant window is updated 60 times a second; per update the time of
  `tick()` (snapshot -> view) plus a synchronous `repaint()`;
- force_to_screen_ms: the age of the force sample on screen when the paint ends (its host
  arrival time as stamped by the source; includes the wait for the next 60 Hz tick);
- ui_block_ms_max_session_start: the longest time the UI thread could not run from Start pressed
  (the operator's `start_session` call, on the UI thread) to the first main trial's sound on
  screen: the tare, the practice trials, the first agent built and the first trial planned. The
  agent's code (torch) is loaded before the windows open (`learning.factory.preload`, `preload_s`),
  as the kiosk does; `session_start_to_stimulus_s` is how long that start took;
- ui_block_ms_max_during_learning: once the start is over and the frames are timed, a worker
  thread makes the agents learn as the engine's worker does after each trial (feedback -> PPO
  update, then the policy table and the mapping for the console): the study's preset ("paper":
  10 epochs over 64 transitions) and the default ("interactive": an update per trial). A 1 ms
  heartbeat timer on the UI thread measures the longest time the UI thread could not run while
  an update was in progress, and elsewhere (outside learning: neither during an update nor in
  the session's start; the kiosk's own first frames, before Start, are not counted).
  The updates run beside the session rather than inside it because reaching the paper preset's
  64th trial takes ten minutes of real-time palpation; the thread arrangement is the engine's.

- teach_*: the same frame time and force-to-screen delay for the teaching kiosk's trainee screen
  during an exam (TeachController, the exam engine on the emulator): the emulated hand presses and
  releases every 0.8 s, moving from region to region over the abdomen map, so the face, the gauge,
  the hand and the coverage all change.

Targets (the same for both screens): frame_ms_median < 8 ms, no UI-thread block > 50 ms (at the
session's start, during learning, outside learning: each its own figure and verdict).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import threading
import time
from typing import Any

import numpy as np

from robopatient import files
from robopatient.verdicts import Target, attach, exit_status, judge, lines

TARGETS = {"frame_ms_median": 8.0, "ui_block_ms_max": 50.0}
START_TIMEOUT_S = 120  # no main trial's sound by then (the press never reached its target): the start is not judged
_FRAME = "judgement call: half a 60 Hz frame (16.7 ms), so a repaint never misses the next one"
_BLOCK = "judgement call: a 50 ms stall is a visible stutter of the face and the bar"
JUDGED = [
    Target("frame_ms_median", "<", TARGETS["frame_ms_median"], "ms", _FRAME),
    Target("ui_block_ms_max_during_learning", "<=", TARGETS["ui_block_ms_max"], "ms", _BLOCK),
    Target("ui_block_ms_max_session_start", "<=", TARGETS["ui_block_ms_max"], "ms", _BLOCK),
    Target("ui_block_ms_max_outside_learning", "<=", TARGETS["ui_block_ms_max"], "ms", _BLOCK),
    Target("teach_frame_ms_median", "<", TARGETS["frame_ms_median"], "ms", _FRAME),
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--seconds", type=float, default=8.0, help="length of the frame-time run (default 8 s)")
    parser.add_argument("--paper-updates", type=int, default=3, help="PPO updates of the study's preset (default 3)")
    parser.add_argument("--interactive-updates", type=int, default=30,
                        help="updates of the default (interactive) preset (default 30)")
    parser.add_argument("--teach-seconds", type=float, default=6.0,
                        help="length of the teaching screen's run (default 6 s; 0: skip it)")


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def learn_in_thread(config, presets: dict[str, int], log: list[tuple[str, float, float, bool]],
                    done: threading.Event) -> threading.Thread:
    """A worker thread: per preset, trials of act -> feedback -> policy table + mapping until the
    agent has updated `presets[name]` times; every feedback call's wall time goes into `log` (and each
    agent's construction, as "<name> built")."""
    from robopatient.learning import build_observation, make_agent

    def work() -> None:
        rng = np.random.default_rng(0)
        forces = list(config.session.targets_n)
        try:
            for name, n_updates in presets.items():
                t0 = time.perf_counter()
                agent = make_agent(dataclasses.replace(config.learning, agent=name), seed=1)
                log.append((f"{name} built", t0, time.perf_counter(), True))  # learning's own start: during it
                updated = 0
                while updated < n_updates:
                    target = float(rng.choice(forces))
                    decision = agent.act(build_observation(target, None, config.learning))
                    t0 = time.perf_counter()
                    up = bool(agent.feedback(decision, float(rng.random() < 0.5)))
                    agent.policy_table(forces)
                    agent.learned_mapping(forces)
                    log.append((name, t0, time.perf_counter(), up))
                    updated += up
                    time.sleep(0.002)  # trials are seconds apart; this only keeps the loop from spinning
        finally:
            done.set()

    thread = threading.Thread(target=work, name="bench-learner", daemon=True)
    thread.start()
    return thread


def measure(config, seconds: float, presets: dict[str, int]) -> dict[str, Any]:
    from PySide6.QtCore import QEventLoop, Qt, QTimer
    from PySide6.QtWidgets import QApplication

    from robopatient.audio import open_player
    from robopatient.clock import RealClock
    from robopatient.learning.factory import preload
    from robopatient.sources import open_source
    from robopatient.sources.emulator.profiles import LiveProfile
    from robopatient.ui.cli_kiosk import demo_session
    from robopatient.ui.study.controller import KioskController

    preload_s = preload(config.learning)  # as the kiosk does, before any window opens
    live = LiveProfile()
    source = open_source(config, "emulator", profile=live, clock=RealClock())
    source.start()
    player = open_player(config.audio)
    c = KioskController(config, source, player, clock=RealClock(), live_profile=live,
                        data_dir=tempfile.mkdtemp(prefix="robopatient-bench-ui-"), kiosk=False,
                        session_overrides=demo_session(config.ui))
    c.show(windowed=True, drive_display=False)
    frames: list[tuple[float, float, float, float]] = []  # (end, frame ms, force-to-screen ms, frame CPU ms)
    beats: list[float] = []
    updates: list[tuple[str, float, float, bool]] = []
    learned = threading.Event()
    # perf_counter times: Start pressed, the start_session call returned, the tare over, the first
    # main trial's sound (its trigger state on screen), the learning thread started
    marks: dict[str, float | None] = dict.fromkeys(("start", "started", "settled", "stimulus", "learning_from"))
    quiet_over = threading.Event()
    try:
        c.participant.prepare_frames()  # the idle face drawn, as on a kiosk that waits for its participant
        loop = QEventLoop()

        def frame() -> None:
            t0, cpu0 = time.perf_counter(), time.thread_time()
            c.tick()
            c.participant.repaint()
            t1, cpu1 = time.perf_counter(), time.thread_time()
            age = (time.monotonic() - c.shown_sample_t) * 1000 if c.shown_sample_t is not None else float("nan")
            frames.append((t1, (t1 - t0) * 1000, age, (cpu1 - cpu0) * 1000))
            if marks["stimulus"] is None and c.engine is not None:
                snap = c.engine.snapshot()
                if snap.state == "trigger" and not snap.familiarisation:
                    marks["stimulus"] = t1
                    maybe_learn()

        def toggle() -> None:
            live.set_pressed(not live._target)

        def maybe_learn(force: bool = False) -> None:
            # learning starts once the session's start is over and the quiet frames are measured,
            # so that neither figure holds the other's blocks
            if marks["learning_from"] is None and (force or (quiet_over.is_set() and marks["stimulus"] is not None)):
                marks["learning_from"] = time.perf_counter()
                learn_in_thread(config, presets, updates, learned)

        def start() -> None:  # the operator presses Start
            marks["start"] = time.perf_counter()
            if not c.start_session("B1"):
                errors.append(c.operator.message.text())
                loop.quit()
                return
            marks["started"] = time.perf_counter()
            QTimer.singleShot(settle_ms, settled)
            QTimer.singleShot(START_TIMEOUT_S * 1000, lambda: maybe_learn(force=True))  # no sound: go on

        def settled() -> None:
            marks["settled"] = time.perf_counter()
            presses.start()
            QTimer.singleShot(int(seconds * 1000), quiet_done)

        def quiet_done() -> None:
            quiet_over.set()
            maybe_learn()

        errors: list[str] = []
        timers = []
        for interval, fn in ((round(1000 / 60), frame), (800, toggle), (1, lambda: beats.append(time.perf_counter()))):
            t = QTimer()
            t.setTimerType(Qt.TimerType.PreciseTimer)
            t.setInterval(interval)
            t.timeout.connect(fn)
            timers.append(t)
        presses = timers[1]
        settle_ms = int(config.signal.tare_s * 1000) + 300  # after the session's tare
        # the display and the heartbeat run from the first moment, as in the kiosk; Start a little later
        timers[0].start()
        timers[2].start()
        QTimer.singleShot(300, start)
        poll = QTimer()
        poll.setInterval(50)
        poll.timeout.connect(lambda: loop.quit() if learned.is_set() else None)
        poll.start()
        guard = QTimer()
        guard.singleShot(int((seconds + START_TIMEOUT_S + 600) * 1000), loop.quit)  # never hang a benchmark
        loop.exec()
        for t in timers + [poll]:
            t.stop()
        if errors:
            raise RuntimeError(errors[0])
    finally:
        c.dispose()
        source.close()
        player.close()
        QApplication.processEvents()
    split = marks["learning_from"] or float("inf")
    settled_at = marks["settled"] or float("inf")
    quiet = [f for f in frames if settled_at <= f[0] < split]
    busy = [f for f in frames if f[0] >= split]
    beat_t = np.asarray(beats)
    gaps = np.diff(beat_t) * 1000
    during = np.zeros(len(gaps), dtype=bool)
    for _, s, e, up in updates:
        if up:  # a gap counts if it overlaps an update
            during |= (beat_t[1:] > s) & (beat_t[:-1] < e)
    # the session's start: from Start pressed to the first main trial's sound (a gap overlapping it)
    start_t, stim_t = marks["start"], marks["stimulus"]
    starting = np.zeros(len(gaps), dtype=bool)
    if start_t is not None and stim_t is not None:
        starting = (beat_t[1:] > start_t) & (beat_t[:-1] < stim_t)
    elsewhere = ~during & ~starting
    if start_t is not None:  # the windows' first frames, before Start, are no session's
        elsewhere &= beat_t[1:] > start_t
    before = beat_t[1:] <= start_t if start_t is not None else np.zeros(len(gaps), dtype=bool)
    phase = np.where(starting, "session_start", np.where(during, "during_learning",
                                                         np.where(before, "before_start", "outside_learning")))
    longest = np.argsort(gaps)[::-1][:8]
    blocks = [{"ms": round(float(gaps[i]), 1), "phase": str(phase[i]),
               "after_start_s": round(float(beat_t[i] - start_t), 3) if start_t is not None else None}
              for i in longest if gaps[i] > TARGETS["ui_block_ms_max"]]
    out: dict[str, Any] = {
        "preload_s": preload_s,
        "session_start_to_stimulus_s": (stim_t - start_t) if start_t is not None and stim_t is not None
        else float("nan"),
        "start_session_call_ms": ((marks["started"] or float("nan")) - (start_t or float("nan"))) * 1000,
        "ui_block_ms_max_session_start": float(gaps[starting].max()) if starting.any() else float("nan"),
        "ui_gap_ms_p99_session_start": _pct(list(gaps[starting]), 99),
        "heartbeat_gaps": {"before_start": int(before.sum()), "session_start": int(starting.sum()),
                           "during_learning": int(during.sum()), "outside_learning": int(elsewhere.sum())},
        "ui_blocks_over_target": blocks,  # the longest, where they fell (seconds after Start)
        "frames": len(quiet), "updates_per_s": len(quiet) / max(quiet[-1][0] - settled_at, 1e-9) if quiet else 0.0,
        "frame_ms_median": _pct([f[1] for f in quiet], 50), "frame_ms_p99": _pct([f[1] for f in quiet], 99),
        # CPU time of the UI thread per frame: the render cost without the machine's stalls.
        "frame_cpu_ms_median": _pct([f[3] for f in quiet], 50), "frame_cpu_ms_p99": _pct([f[3] for f in quiet], 99),
        "force_to_screen_ms_median": _pct([f[2] for f in quiet], 50),
        "force_to_screen_ms_p99": _pct([f[2] for f in quiet], 99),
        "frame_ms_median_while_learning": _pct([f[1] for f in busy], 50),
        "frame_ms_p99_while_learning": _pct([f[1] for f in busy], 99),
        "ui_block_ms_max_during_learning": float(gaps[during].max()) if during.any() else float("nan"),
        "ui_block_ms_max_outside_learning": float(gaps[elsewhere].max()) if elsewhere.any() else float("nan"),
        # Side by side: on a shared machine the maximum is set by its random stalls; the p99
        # during updates against the p99 elsewhere shows what learning adds.
        "ui_gap_ms_p99_during_learning": _pct(list(gaps[during]), 99),
        "ui_gap_ms_p99_outside_learning": _pct(list(gaps[elsewhere]), 99),
        "ui_heartbeat_gap_ms_median": _pct(list(gaps), 50),
    }
    for name in presets:
        ms = [(e - s) * 1000 for n, s, e, up in updates if n == name and up]
        out[f"{name}_updates"] = len(ms)
        out[f"{name}_update_ms_max"] = max(ms, default=float("nan"))
    return out


def measure_teach(config, seconds: float) -> dict[str, Any]:
    """Frame time and force-to-screen delay of the trainee screen during a teaching exam."""
    from PySide6.QtCore import QEventLoop, Qt, QTimer
    from PySide6.QtWidgets import QApplication

    from robopatient.audio import open_player
    from robopatient.clock import RealClock
    from robopatient.sources import open_source
    from robopatient.sources.emulator.profiles import LiveProfile
    from robopatient.teaching.abdomen import REGIONS
    from robopatient.ui.teach.controller import TeachController
    from robopatient.ui.teach.flow import FlowEvent

    live = LiveProfile(press_target_n=30.0, rise_tau_s=0.15, cell_positions_mm=config.plate.cell_positions_mm)
    source = open_source(config, "emulator", profile=live, clock=RealClock())
    source.start()
    player = open_player(config.audio)
    c = TeachController(config, source, player, clock=RealClock(), live_profile=live,
                        data_dir=tempfile.mkdtemp(prefix="robopatient-bench-teach-"), kiosk=False)
    c.show(windowed=True, drive_display=False)
    frames: list[tuple[float, float, float]] = []  # (frame ms, force-to-screen ms, frame CPU ms)
    paints = [0]
    c.trainee.painted.connect(lambda _t: paints.__setitem__(0, paints[0] + 1))
    try:
        if not c.flow.handle(FlowEvent.CHOOSE, choice="appendicitis") or c.engine is None:
            raise RuntimeError(c.console.message.text())
        c.trainee.prepare_frames()
        loop = QEventLoop()
        presses = {"i": 0}

        def frame() -> None:
            t0, cpu0 = time.perf_counter(), time.thread_time()
            c.tick()
            c.trainee.repaint()
            t1, cpu1 = time.perf_counter(), time.thread_time()
            age = (time.monotonic() - c.shown_sample_t) * 1000 if c.shown_sample_t is not None else float("nan")
            frames.append(((t1 - t0) * 1000, age, (cpu1 - cpu0) * 1000))

        def toggle() -> None:
            if live._target > 0:
                live.set_pressed(False)
            else:
                region = REGIONS[presses["i"] % len(REGIONS)]
                presses["i"] += 1
                live.set_pressed(True, *c.abdomen.region_centre_mm(region))

        timers = []
        for interval, fn in ((round(1000 / 60), frame), (800, toggle)):
            t = QTimer()
            t.setTimerType(Qt.TimerType.PreciseTimer)
            t.setInterval(interval)
            t.timeout.connect(fn)
            timers.append(t)
        settle_ms = int(config.signal.tare_s * 1000) + 300  # after the exam's tare
        QTimer.singleShot(settle_ms, lambda: [t.start() for t in timers])
        QTimer.singleShot(settle_ms + int(seconds * 1000), loop.quit)
        loop.exec()
        for t in timers:
            t.stop()
        covered = len(c.engine.snapshot().covered_light | c.engine.snapshot().covered_deep)
    finally:
        c.dispose()
        source.close()
        player.close()
        QApplication.processEvents()
    return {"teach_frames": len(frames), "teach_paints": paints[0], "teach_regions_covered": covered,
            "teach_frame_ms_median": _pct([f[0] for f in frames], 50),
            "teach_frame_ms_p99": _pct([f[0] for f in frames], 99),
            "teach_frame_cpu_ms_median": _pct([f[2] for f in frames], 50),
            "teach_frame_cpu_ms_p99": _pct([f[2] for f in frames], 99),
            "teach_force_to_screen_ms_median": _pct([f[1] for f in frames], 50),
            "teach_force_to_screen_ms_p99": _pct([f[1] for f in frames], 99)}


def run(args: argparse.Namespace) -> int:
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from PySide6.QtWidgets import QApplication

    from robopatient.config import Config

    app = QApplication.instance() or QApplication(["robopatient-bench-ui"])  # noqa: F841 (kept alive)
    config = Config()
    config = dataclasses.replace(config, audio=dataclasses.replace(config.audio, backend="none"))
    result: dict[str, Any] = {"platform": QApplication.platformName()}
    result.update(measure(config, args.seconds, {"paper": args.paper_updates, "interactive": args.interactive_updates}))
    teach = getattr(args, "teach_seconds", 0.0) > 0
    if teach:
        result.update(measure_teach(config, args.teach_seconds))
    result["targets"] = TARGETS
    verdicts = judge(result, JUDGED)
    attach(result, verdicts)
    result["meets_targets"] = result["pass"]  # the older name of "pass"
    if args.json:
        print(files.to_json(result, indent=2))
    else:
        print(f"participant window ({result['platform']}): {result['frames']} updates, "
              f"{result['updates_per_s']:.1f}/s; frame median {result['frame_ms_median']:.2f} ms, "
              f"p99 {result['frame_ms_p99']:.2f} ms (target median < {TARGETS['frame_ms_median']:g} ms); "
              f"UI-thread CPU per frame median {result['frame_cpu_ms_median']:.2f} ms, "
              f"p99 {result['frame_cpu_ms_p99']:.2f} ms")
        print(f"force frame to screen: median {result['force_to_screen_ms_median']:.1f} ms, "
              f"p99 {result['force_to_screen_ms_p99']:.1f} ms")
        print(f"session start (Start pressed -> the first main trial's sound, "
              f"{result['session_start_to_stimulus_s']:.1f} s; agent code loaded before the windows in "
              f"{result['preload_s']:.1f} s): longest UI-thread block {result['ui_block_ms_max_session_start']:.1f} ms "
              f"(target <= {TARGETS['ui_block_ms_max']:g} ms), heartbeat gap p99 "
              f"{result['ui_gap_ms_p99_session_start']:.1f} ms; the Start call itself "
              f"{result['start_session_call_ms']:.0f} ms")
        print(f"learning on a worker thread: paper {result['paper_updates']} updates (longest "
              f"{result['paper_update_ms_max']:.0f} ms), interactive {result['interactive_updates']} (longest "
              f"{result['interactive_update_ms_max']:.0f} ms); longest UI-thread block during an update "
              f"{result['ui_block_ms_max_during_learning']:.1f} ms, elsewhere "
              f"{result['ui_block_ms_max_outside_learning']:.1f} ms (target <= {TARGETS['ui_block_ms_max']:g} ms); "
              f"heartbeat gap p99 {result['ui_gap_ms_p99_during_learning']:.1f} ms during updates vs "
              f"{result['ui_gap_ms_p99_outside_learning']:.1f} ms elsewhere; "
              f"frame median {result['frame_ms_median_while_learning']:.2f} ms while learning")
        if teach:
            print(f"teaching trainee screen ({result['teach_regions_covered']} regions covered): "
                  f"{result['teach_frames']} updates; frame median {result['teach_frame_ms_median']:.2f} ms, "
                  f"p99 {result['teach_frame_ms_p99']:.2f} ms (target median < {TARGETS['frame_ms_median']:g} ms); "
                  f"UI-thread CPU per frame median {result['teach_frame_cpu_ms_median']:.2f} ms; force frame to "
                  f"screen median {result['teach_force_to_screen_ms_median']:.1f} ms, "
                  f"p99 {result['teach_force_to_screen_ms_p99']:.1f} ms")
        print("\n".join(["", *lines(verdicts)]))
    return exit_status(verdicts, args)
