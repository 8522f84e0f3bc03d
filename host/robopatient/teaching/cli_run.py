"""`robopatient teach run`: one exam, headless, and its debrief.

    robopatient teach run --case appendicitis --trainee systematic --fast --out DIR [--json]
    robopatient teach run --case FILE.toml --source replay --path TRACE --out DIR
    robopatient teach run --case normal --source serial --out DIR   # live: type done, then a region

The first line printed is `EXAM <folder>`, then the debrief as text; with --json stdout holds
only the debrief's JSON document (`EXAM <folder>` and other notes go to stderr).
`--fast` runs on a virtual clock (emulator, silent audio; replay as fast as it reads). With
`--source replay` the exam runs over the recorded trace and ends at its end, with no answer.
Exit status 0 when the exam reached its debrief, 1 if it was aborted, 2 on bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import threading

from robopatient import files
from robopatient.clock import RealClock, VirtualClock
from robopatient.config import ConfigError, load_config
from robopatient.errors import RobopatientError
from robopatient.sources import REPLAY_PATH_HELP, SOURCE_NAMES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--case", help="a shipped case name (see `teach cases`), 'surprise' (one drawn at random; "
                                       "old name: random), or a case file")
    parser.add_argument("--trainee", help="scripted trainee: systematic, careless, random or a presses file "
                                          "(default: systematic on the emulator; none on other sources)")
    parser.add_argument("--source", choices=SOURCE_NAMES, help="force source (default: acquisition.source)")
    parser.add_argument("--path", help=REPLAY_PATH_HELP)
    parser.add_argument("--port", help="serial port")
    parser.add_argument("--config", help="TOML config file")
    parser.add_argument("--fast", action="store_true", help="virtual clock (emulator) / full speed (replay)")
    parser.add_argument("--data-dir", "--out", dest="out", metavar="DIR",
                        help="data folder the exam folder is created in (default: teaching.data_dir; "
                             "--out: the old spelling)")
    parser.add_argument("--trainee-id", default="", help="who is examined (for the instructor's table)")
    parser.add_argument("--mode", choices=("practice", "assessment"), help="default: teaching.mode")
    parser.add_argument("--audio", choices=("sounddevice", "none"), help="audio backend")
    parser.add_argument("--json", action="store_true", help="print the debrief as JSON")


def _fail(message: str) -> int:
    print(f"robopatient teach run: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    from robopatient.audio.player import open_output
    from robopatient.records.lsl import exam_listener, open_streams, tapped_pipeline
    from robopatient.records.xapi import LrsClient
    from robopatient.sources import ensure_open, open_source
    from robopatient.teaching.abdomen import AbdomenMap
    from robopatient.teaching.cases import resolve_case
    from robopatient.teaching.create import new_exam
    from robopatient.teaching.scripted_trainee import make_trainee

    try:
        config = load_config(args.config)
        case = resolve_case(args.case or config.teaching.case)
        source_name = args.source or config.acquisition.source
        if args.fast and source_name not in ("emulator", "replay"):
            raise ConfigError("--fast needs the emulator (virtual clock) or replay (full speed)")
        if source_name == "replay" and not args.path:
            raise ConfigError("--source replay needs --path TRACE")
        trainee_spec = args.trainee or ("systematic" if source_name == "emulator" else None)
        if trainee_spec and source_name != "emulator":
            raise ConfigError("a scripted trainee presses on the emulated plate: use --source emulator")
        if args.fast and source_name == "emulator" and not trainee_spec:
            raise ConfigError("--fast needs a --trainee: nobody can press on a virtual clock")
        amap = AbdomenMap.from_config(config.teaching.abdomen)
        trainee = make_trainee(trainee_spec, case, amap, config.teaching.seed) if trainee_spec else None
        # [records.xapi]: checked before the exam (a missing password fails now, not after it).
        lrs = LrsClient.from_config(config.records.xapi) if config.records.xapi.endpoint else None
    except RobopatientError as exc:  # ConfigError, CaseError, TraineeError among them
        return _fail(str(exc))
    fast = args.fast and source_name == "emulator"
    clock = VirtualClock() if fast else RealClock()
    audio = config.audio
    if args.fast or args.audio:  # faster than real time: silent, as in the study mode
        audio = dataclasses.replace(audio, backend="none" if args.fast else args.audio)
    if args.audio == "sounddevice" and not args.fast:  # asked for by name: no silent stand-in
        audio = dataclasses.replace(audio, missing="refuse")
    if source_name == "replay" and args.fast:
        config = dataclasses.replace(config, acquisition=dataclasses.replace(
            config.acquisition, replay=dataclasses.replace(config.acquisition.replay, speed=0.0)))
    notices: list[str] = []
    try:
        player = open_output(audio, notices)  # no sound card: silent with a notice, or refused (audio.missing)
    except ConfigError as exc:
        return _fail(str(exc))
    for notice in notices:
        print(f"robopatient teach run: {notice}", file=sys.stderr, flush=True)
    try:
        source = open_source(config, source_name, port=args.port, path=args.path, clock=clock)
    except (OSError, RobopatientError) as exc:
        player.close()
        return _fail(str(exc))
    source.start()
    try:
        ensure_open(source)  # a one-shot run names the device and the remedy instead of waiting
    except OSError:
        source.close()
        player.close()
        raise
    try:
        try:
            streams = open_streams(config, source, "teach", virtual=fast)  # [records.lsl]; None when off
            engine = new_exam(config, source, case, player=player, mode=args.mode, trainee_id=args.trainee_id,
                              data_dir=args.out, clock=clock, pipeline=tapped_pipeline(config, source, streams)
                              if streams else None,
                              extra_meta={"run_options": {"trainee": trainee_spec, "source": source_name,
                                                          "path": args.path, "fast": args.fast}})
        except (RobopatientError, OSError) as exc:  # ConfigError, ProfileError among them
            return _fail(str(exc))
        if streams is not None:
            engine.add_listener(exam_listener(streams, engine.sounds))
        notes = sys.stderr if args.json else sys.stdout
        print(f"EXAM {engine.folder}", file=notes, flush=True)
        for folder in engine.recovered:  # what a crash or power cut cut short, kept and marked
            print(f"earlier exam interrupted, kept and marked: {folder}", file=notes, flush=True)
        for line in engine.skipped:
            print(f"warning: {line}", file=sys.stderr, flush=True)
        status = _drive(engine, trainee, source_name, args.json)
        if status == 0:
            picture(engine.folder, amap, sys.stderr if args.json else sys.stdout)
        if lrs is not None:
            _deliver(engine.folder, config, lrs)
        return status
    finally:
        source.close()
        player.close()


def picture(folder, amap, notes) -> None:
    """debrief.png beside debrief.json: the kiosk's own debrief drawing (ui.teach.debrief_paint),
    rendered offscreen. Wired here, in the command, because `teaching` may not import `ui` (the
    layers), while a command may use any layer; the drawing stays the kiosk's, so the two cannot drift."""
    from pathlib import Path

    from robopatient.teaching.exam_log import load_debrief
    from robopatient.ui.teach.debrief_png import write_debrief_png
    try:
        path = write_debrief_png(load_debrief(folder), amap, Path(folder) / "debrief.png")
    except OSError as exc:  # the exam and its debrief.json are kept; only the picture is missing
        print(f"robopatient teach run: {exc}", file=sys.stderr, flush=True)
        return
    print(f"debrief picture: {path}", file=notes, flush=True)


def _deliver(folder, config, lrs) -> None:
    """The exam's xAPI statements into the data folder's outbox, then one attempt to send what
    waits there; what cannot be sent now waits for the next exam or `records sync`."""
    from robopatient.records.outbox import Outbox

    outbox = Outbox(folder.parent)
    try:
        outbox.add(folder, config.records.xapi)
        result = outbox.send(lrs, config.records.xapi.batch)
    except (OSError, RobopatientError) as exc:
        print(f"records: the exam's statements could not be put in the outbox: {exc}", file=sys.stderr, flush=True)
        return
    print(f"records: sent {result.sent} statements to the LRS, {result.waiting} waiting"
          + (f" ({result.error})" if result.error else ""), file=sys.stderr, flush=True)


def _drive(engine, trainee, source_name: str, as_json: bool) -> int:
    try:
        if engine.virtual:
            engine.run_virtual(trainee)
        else:
            engine.start()
            if source_name == "replay":
                engine.begin()
            if trainee is not None:
                while not engine.wait(0.01):
                    trainee.poll(engine)
            else:
                if source_name != "replay":
                    _inputs_from_stdin(engine)
                engine.wait()
    except KeyboardInterrupt:
        engine.abort()
        engine.wait(5.0)
    finally:
        engine.close()
    snap = engine.snapshot()
    if snap.debrief is None:
        print(f"END {snap.state.value} (no debrief){' error=' + snap.error if snap.error else ''} "
              f"folder={engine.folder}", file=sys.stderr if as_json else sys.stdout, flush=True)
        return 1
    if as_json:
        print(files.to_json(snap.debrief.to_dict(), indent=1))  # strict JSON: non-finite -> null
    else:
        print(snap.debrief.summary_text())
    return 0


def _inputs_from_stdin(engine) -> None:
    """Live: `begin`, `done`, then the conclusion (`none`, a region, regions separated by commas
    or `generalised`, then optionally the signs: `right_iliac rovsing,rebound`); `q` aborts."""
    def read() -> None:
        for line in sys.stdin:
            word = line.strip()
            try:
                if word == "q":
                    engine.abort()
                    return
                if word in ("begin", "done"):
                    getattr(engine, word)()
                elif word:  # none, a region, several (comma-separated), generalised; signs after a space
                    answer, _, signs = word.partition(" ")
                    engine.answer(answer.split(",") if "," in answer else answer, signs.replace(",", " ").split())
            except RobopatientError as exc:  # a region, sign or step that is not allowed now
                print(f"robopatient teach run: {exc}", file=sys.stderr, flush=True)
    threading.Thread(target=read, name="stdin-inputs", daemon=True).start()
