"""`robopatient selftest`: check a set-up in one command and say what to fix.

    robopatient selftest [--source serial|nidaq|emulator|replay] [--audio sounddevice|none]
                         [--display PLATFORM] [--data-dir DIR] [--config FILE] [--json]

Checks, in order: the board (link, sample rate and drops, the board's own diagnostics), the audio
output (a short cue; trigger-to-output latency where the backend reports it), the display (Qt
opens a window, the configured screens exist), the data folder (writable, enough free space), a
short autopilot session run headless through the session engine and, in teaching mode (`--mode
teach` or kiosk.mode), the clinical cases and the voice profile (see checks.py). The exit code is
0 only when nothing failed, 1 otherwise, 2 for a bad command line or config.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from robopatient import files
from robopatient.config import ConfigError, SelftestConfig, load_config
from robopatient.selftest.checks import (
    CheckResult,
    DisplayProbe,
    check_audio,
    check_board,
    check_data_folder,
    check_session,
    check_teaching,
    guarded,
    probe_display,
)
from robopatient.sources import REPLAY_PATH_HELP, SOURCE_NAMES


def format_table(results: list[CheckResult]) -> str:
    width = max(len(r.name) for r in results)
    lines = [f"{'CHECK':<{width}}  RESULT  DETAIL"]
    for r in results:
        lines.append(f"{r.name:<{width}}  {r.outcome:<6}  {r.detail}")
        if r.remedy:
            lines.append(f"{'':<{width}}  {'':<6}  remedy: {r.remedy}")
    failed = sum(r.failed for r in results)
    lines.append(f"\n{len(results) - failed} of {len(results)} checks passed or skipped; "
                 + (f"{failed} failed." if failed else "all good."))
    return "\n".join(lines)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--source", choices=SOURCE_NAMES, help="default: acquisition.source from the config")
    p.add_argument("--port", help="serial port (default: find the board)")
    p.add_argument("--path", help=REPLAY_PATH_HELP)
    p.add_argument("--audio", choices=("sounddevice", "none"), help="default: audio.backend from the config")
    p.add_argument("--display", default="", metavar="PLATFORM",
                   help="Qt platform for the display check (e.g. offscreen); default: Qt's own choice")
    p.add_argument("--data-dir", help="data folder to check (default: session.data_dir; teaching: "
                                      "teaching.data_dir)")
    p.add_argument("--mode", choices=("study", "teach"), help="kiosk mode to check (default: kiosk.mode)")
    p.add_argument("--config", help="TOML configuration file")
    p.add_argument("--json", action="store_true", help="print the results as JSON instead of a table")
    p.add_argument("--probe-display", action="store_true", help=argparse.SUPPRESS)


def run(args: argparse.Namespace) -> int:
    if args.probe_display:
        return probe_display()
    try:
        config = load_config(args.config)
    except ConfigError as exc:
        print(f"robopatient selftest: {exc}", file=sys.stderr)
        return 2
    cfg: SelftestConfig = config.selftest
    source_name = args.source or config.acquisition.source
    display = DisplayProbe(args.display, cfg.display_timeout_s)  # runs while the board is read
    results = guarded(["board link", "board rate", "board diagnostics"], check_board, config, source_name,
                      port=args.port, path=args.path)
    results += guarded(["audio output"], check_audio, config, args.audio)
    results += guarded(["display"], display.result, config.ui)
    mode = getattr(args, "mode", None) or config.kiosk.mode
    data_dir = args.data_dir or (config.teaching.data_dir if mode == "teach" else config.session.data_dir)
    results += guarded(["data folder"], check_data_folder, data_dir, cfg.min_free_mb)
    results += guarded(["session"], check_session, config)
    results += guarded(["teaching"], check_teaching, config, mode)
    if args.json:
        print(files.to_json([dataclasses.asdict(r) for r in results], indent=1))
    else:
        print(format_table(results))
    return 1 if any(r.failed for r in results) else 0
