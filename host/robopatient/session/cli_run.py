"""`robopatient session run`: a whole session, headless - on the autopilot or with keys on stdin.

    robopatient session run --autopilot S5_Male.json S5_Female.json --fast --out DIR
    robopatient session run --participant P7 --source serial --out DIR     # live: type 1 / 0 + Enter

The first line printed is `SESSION <folder>`. `--fast` runs on a virtual clock (emulator only,
silent audio): a full 2 x (6 + 120) session takes seconds. Exit status 0 when the session
ended, 1 if it ended with an error or was aborted, 2 on bad input or a source that does not open
(the message names the port and the error).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from robopatient.clock import RealClock, VirtualClock
from robopatient.config import Config, ConfigError, load_config
from robopatient.errors import RobopatientError
from robopatient.hardware import HardwareUnavailable
from robopatient.sources import SOURCE_NAMES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", help="TOML config file (defaults: the study's numbers)")
    parser.add_argument("--participant", help="participant id, e.g. P7 (default: from the autopilot file)")
    parser.add_argument("--autopilot", nargs="+", metavar="FILE",
                        help="simulated participant(s): robopatient.participant/1 files, one per voice "
                             "in session order (one serves all), or 'parametric'")
    parser.add_argument("--fast", action="store_true", help="virtual clock (emulator only, silent)")
    parser.add_argument("--data-dir", "--out", dest="out", metavar="DIR",
                        help="data folder the session folder is created in (default: session.data_dir; "
                             "--out: the old spelling)")
    parser.add_argument("--source", choices=SOURCE_NAMES, help="force source (default: acquisition.source; "
                                                               "replay cannot answer, so it is refused)")
    parser.add_argument("--port", help="serial port")
    parser.add_argument("--audio", choices=("sounddevice", "none"), help="audio backend")
    parser.add_argument("--agent", help="learning agent: paper, interactive, thompson, random "
                                        "(default: learning.agent)")
    parser.add_argument("--voice", "--voices", dest="voices", metavar="VOICES",
                        help="voice order, comma-separated (default: counterbalanced by participant number; "
                             "--voices: the old spelling)")
    parser.add_argument("--quiet", action="store_true", help="no line per trial")


def _fail(message: str) -> int:
    print(f"robopatient session run: {message}", file=sys.stderr)
    return 2


def _participant_from(participants: list[Any]) -> str:
    """`S5_Male` -> `S5`: the participant part of a simulated participant's id."""
    pid = participants[0].id
    for v in ("_male", "_female"):
        if pid.lower().endswith(v):
            return pid[: -len(v)]
    return pid


def open_parts(config: Config, options: dict[str, Any], prog: str = "session run"):
    """Clock, started source and player for a run (new or resumed) from its options."""
    from robopatient.audio.player import open_output
    from robopatient.sources import ensure_open, open_source

    fast = bool(options.get("fast"))
    source_name = options.get("source") or config.acquisition.source
    if source_name == "replay":
        raise ConfigError("a session needs a plate someone presses: the replay source only plays a recording "
                          "back (use it with monitor, teach run or the kiosk)")
    if fast and source_name != "emulator":
        raise ConfigError("--fast runs on a virtual clock, which only the emulator source follows")
    if fast and not options.get("autopilot"):
        raise ConfigError("--fast needs --autopilot: nobody can press keys on a virtual clock")
    if options.get("autopilot") and source_name != "emulator":
        raise ConfigError("the autopilot presses on the emulated plate: use the emulator source")
    clock = VirtualClock() if fast else RealClock()
    audio = config.audio
    if fast or options.get("audio"):
        audio = dataclasses.replace(audio, backend="none" if fast else options["audio"])
    if options.get("audio") == "sounddevice" and not fast:  # asked for by name: no silent stand-in
        audio = dataclasses.replace(audio, missing="refuse")
    notices: list[str] = []
    player = open_output(audio, notices)  # no sound card: silent with a notice, or refused (audio.missing)
    for notice in notices:
        print(f"robopatient {prog}: {notice}", file=sys.stderr, flush=True)
    source = open_source(config, source_name, port=options.get("port"), clock=clock)
    source.start()
    try:
        ensure_open(source)  # a one-shot run names the port and fails instead of waiting in tare
    except OSError:
        source.close()
        player.close()
        raise
    return clock, source, player


def drive(engine, source, autopilot, quiet: bool) -> int:
    """Run an engine to its end, printing one line per trial; returns the exit status."""
    t0 = time.perf_counter()
    if not quiet:
        engine.add_listener(_printer(len(engine.plan)))
    interrupted = False
    try:
        if engine.virtual:
            engine.run_virtual(autopilot)
        else:
            with _stops_held_back():
                engine.start()
            if autopilot is not None:
                autopilot.start()
            else:
                _keys_from_stdin(engine)
            engine.wait()
    except KeyboardInterrupt:  # Ctrl+C or SIGTERM: the trial in progress is logged as aborted
        interrupted = True
        engine.abort()
        try:
            engine.wait(5.0)
        except KeyboardInterrupt:  # a second Ctrl+C does not skip the END line
            pass
    finally:
        if autopilot is not None:
            autopilot.stop()
        engine.close()
    snap = engine.snapshot()
    print(f"END {snap.state} completed={snap.completed}/{snap.total} aborted={int(snap.aborted)} "
          f"wall={time.perf_counter() - t0:.2f}s folder={engine.folder}"
          + (f" error={snap.error}" if snap.error else ""), flush=True)
    return 130 if interrupted else 1 if (snap.error or snap.aborted) else 0


@contextlib.contextmanager
def _stops_held_back():
    """Ctrl+C / SIGTERM while the engine starts are held back and raised once it runs: a stop that
    lands before the engine's loop exists would queue an abort nobody handles (the session then
    waited 5 s and ended unmarked, or hung)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    previous = {s: signal.signal(s, lambda signum, _frame: held.append(signum))
                for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if held:
        raise KeyboardInterrupt


def _printer(total: int):
    def show(ev) -> None:
        if ev.kind == "trial":
            d = ev.data
            answer = "-" if "unreached" in d["flags"] else d["answer"]  # "-": no sound, nothing asked
            print(f"trial {d['seq']}/{total} {d['voice']} {d['phase']} #{d['trial']} target {d['target_n']:g} N "
                  f"track {d['track']} amp {d['amplitude'] or 0:.3g} pitch {d['pitch'] or 0:.3g} -> {answer}"
                  + ("" if d["valid"] else f" INVALID ({d['flags']})"), flush=True)
        elif ev.kind in ("error", "link") or (ev.kind == "state" and ev.data["state"] in ("paused", "end")):
            print(f"{ev.kind}: {_fields(ev.data)}", flush=True)
    return show


def _fields(data: dict[str, Any]) -> str:
    """An event's fields as the person at the terminal reads them: `state=connected message=...`."""
    return " ".join(f"{k}={v}" for k, v in data.items() if v not in (None, "", 0.0) or k == "state")


def _keys_from_stdin(engine) -> None:
    def read() -> None:
        for line in sys.stdin:
            key = line.strip()
            if key == "q":
                engine.abort()
                return
            if key:
                engine.answer(key)
    threading.Thread(target=read, name="stdin-keys", daemon=True).start()


def run(args: argparse.Namespace) -> int:
    from robopatient.records.lsl import open_streams, session_listener, tapped_pipeline
    from robopatient.session.autopilot import Autopilot, load_participants
    from robopatient.session.create import new_session

    try:
        config = load_config(args.config)
        if args.agent:
            config = dataclasses.replace(config, learning=dataclasses.replace(config.learning, agent=args.agent))
        participants = load_participants(args.autopilot) if args.autopilot else []
    except RobopatientError as exc:  # ConfigError, ParticipantFileError among them
        return _fail(str(exc))
    pid = args.participant or (_participant_from(participants) if participants else None)
    if not pid:
        return _fail("give --participant (or an --autopilot file, whose id names the participant)")
    specs = [a if a.startswith("parametric") else str(Path(a).resolve()) for a in (args.autopilot or [])]
    options = {"fast": args.fast, "source": args.source, "port": args.port, "audio": args.audio,
               "autopilot": specs}
    try:
        clock, source, player = open_parts(config, options)
    except HardwareUnavailable:
        raise  # one line and exit 2, as for every command (robopatient.cli)
    except (RobopatientError, OSError) as exc:
        return _fail(str(exc))
    try:
        voices = args.voices.split(",") if args.voices else None
        streams = open_streams(config, source, "study", virtual=clock.virtual)  # [records.lsl]; None when off
        engine = new_session(config, source, pid, data_dir=args.out, player=player, clock=clock,
                             pipeline=tapped_pipeline(config, source, streams) if streams else None,
                             voices=voices, extra_meta={"run_options": options})
        if streams is not None:
            engine.add_listener(session_listener(streams))
        autopilot = Autopilot(engine, source, participants) if participants else None
    except RobopatientError as exc:
        source.close()
        player.close()
        return _fail(str(exc))
    print(f"SESSION {engine.folder}", flush=True)
    try:
        return drive(engine, source, autopilot, args.quiet)
    finally:
        source.close()
        player.close()
