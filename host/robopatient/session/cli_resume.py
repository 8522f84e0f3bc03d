"""`robopatient session resume DIR`: continue a session after a crash, power loss or abort.

The session continues at its next trial with the same schedule, agents and random streams,
using the config and run options (source, autopilot, --fast) stored in its session.json; a
half-written last trial is moved to discarded/ first. A corrupt log stops with an error naming
the file and line, and nothing is changed. Exit status as for `session run`.
"""

from __future__ import annotations

import argparse
import sys

from robopatient.errors import RobopatientError
from robopatient.hardware import HardwareUnavailable


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("folder", help="the session folder (the one holding session.json)")
    parser.add_argument("--port", help="serial port (if it changed)")
    parser.add_argument("--audio", choices=("sounddevice", "none"), help="audio backend")
    parser.add_argument("--quiet", action="store_true", help="no line per trial")


def run(args: argparse.Namespace) -> int:
    from robopatient.records.lock import FolderInUse
    from robopatient.session.logs import FOLDER_LOCK, SessionLogError, recover

    try:
        point = recover(args.folder)  # takes the folder's lock: one writer per session
    except (SessionLogError, FolderInUse) as exc:
        print(f"robopatient session resume: {exc}", file=sys.stderr)
        return 2
    try:
        return _continue(args, point)
    finally:
        FOLDER_LOCK.release(args.folder)


def _continue(args: argparse.Namespace, point) -> int:
    from robopatient.session.autopilot import Autopilot, load_participants
    from robopatient.session.cli_run import drive, open_parts
    from robopatient.session.create import load_session_config, resume_session
    from robopatient.session.logs import SessionLogError

    try:
        config = load_session_config(point.meta)
    except SessionLogError as exc:
        print(f"robopatient session resume: {exc}", file=sys.stderr)
        return 2
    for line in point.discarded:
        print(f"discarded (half-written): {line}", flush=True)
    if point.next_position is None:
        print(f"SESSION {args.folder}\nEND complete: every planned trial is in the log", flush=True)
        return 0
    options = dict(point.meta.get("run_options") or {})
    for key in ("port", "audio"):
        if getattr(args, key):
            options[key] = getattr(args, key)
    try:
        participants = load_participants(options["autopilot"]) if options.get("autopilot") else []
        clock, source, player = open_parts(config, options, prog="session resume")
    except HardwareUnavailable:
        raise  # one line and exit 2, as for every command (robopatient.cli)
    except (RobopatientError, OSError) as exc:  # ConfigError, ParticipantFileError among them
        print(f"robopatient session resume: {exc}", file=sys.stderr)
        return 2
    try:
        try:
            engine = resume_session(args.folder, source, player=player, clock=clock, point=point)
        except KeyboardInterrupt:  # while the agent is rebuilt from the log: nothing new was written
            print(f"END interrupted before resuming folder={args.folder}", flush=True)
            return 130
        autopilot = Autopilot(engine, source, participants) if participants else None
        print(f"SESSION {engine.folder}", flush=True)
        return drive(engine, source, autopilot, args.quiet)
    finally:
        source.close()
        player.close()
