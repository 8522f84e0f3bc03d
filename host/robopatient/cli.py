"""The `robopatient` command.

Each sub-command lives in the package that owns its concern, as a module with
`add_arguments(parser)` and `run(args) -> int`. Modules are imported only for the
command being run, so `robopatient --help` and light commands start fast (no torch, no Qt).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from robopatient import __version__

# (command words) -> (module, one-line help). Add a command by adding a row here.
COMMANDS: dict[tuple[str, ...], tuple[str, str]] = {
    ("monitor",): ("robopatient.sources.cli_monitor", "live force from a source"),
    ("emulate",): ("robopatient.sources.emulator.cli_emulate", "board emulator on a pty"),
    ("kiosk",): ("robopatient.ui.cli_kiosk", "participant and operator windows"),
    ("selftest",): ("robopatient.selftest.cli_selftest", "check a set-up: board, audio, display, disk"),
    ("config",): ("robopatient.cli_config", "every setting: default, range, meaning; check a file"),
    ("analyze",): ("robopatient.analysis.cli_analyze", "figures and statistics from logs"),
    ("session", "run"): ("robopatient.session.cli_run", "run a session (autopilot or live)"),
    ("session", "resume"): ("robopatient.session.cli_resume", "resume a session folder"),
    ("session", "export"): ("robopatient.session.cli_export", "export a session to another format"),
    ("session", "import"): ("robopatient.session.cli_import", "import reference-format logs as a session"),
    ("learn", "prior"): ("robopatient.session.cli_prior", "a population prior from study data"),
    ("teach", "run"): ("robopatient.teaching.cli_run", "one teaching exam, headless, and its debrief"),
    ("teach", "cases"): ("robopatient.teaching.cli_cases", "list the clinical cases"),
    ("teach", "profile"): ("robopatient.teaching.cli_profile", "a study session's learned mapping as voice profiles"),
    ("teach", "calibrate"): ("robopatient.teaching.cli_calibrate",
                             "force bands from an examiner's exams on this phantom"),
    ("bench", "ingest"): ("robopatient.sources.cli_bench", "decode + pipeline throughput, latency"),
    ("bench", "learn"): ("robopatient.learning.cli_bench", "agents on simulated participants"),
    ("bench", "audio"): ("robopatient.audio.cli_bench", "trigger-to-output latency, render time"),
    ("bench", "voices"): ("robopatient.audio.cli_bench_voices",
                          "voice banks: pitch, brightness, envelope, pitch modes"),
    ("bench", "ui"): ("robopatient.ui.cli_bench", "frame time and UI-thread blocking"),
    ("bench", "soak"): ("robopatient.session.cli_soak", "the kiosk engine for N minutes under injected faults"),
    ("bench", "teach"): ("robopatient.teaching.cli_bench", "frame -> sound call latency, pain model throughput"),
}


def _overview() -> str:
    lines = ["commands:"]
    for words, (_, summary) in COMMANDS.items():
        lines.append(f"  {' '.join(words):<16} {summary}")
    return "\n".join(lines)


def _match(argv: list[str]) -> tuple[tuple[str, ...], list[str]] | None:
    for n in (2, 1):
        key = tuple(argv[:n])
        if key in COMMANDS:
            return key, argv[n:]
    return None


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--version"]:
        print(f"robopatient {__version__}")
        return 0
    found = _match(argv)
    if found is None:
        if argv and argv[0] not in ("-h", "--help"):
            groups = {w[0] for w in COMMANDS}
            what = " ".join(argv[:2]) if argv[0] in groups else argv[0]
            print(f"robopatient: unknown command '{what}'\n\n{_overview()}", file=sys.stderr)
            return 2
        print(f"usage: robopatient COMMAND [options]   (robopatient {__version__})\n\n{_overview()}")
        return 0
    words, rest = found
    module = importlib.import_module(COMMANDS[words][0])
    parser = argparse.ArgumentParser(prog="robopatient " + " ".join(words),
                                     description=COMMANDS[words][1])
    module.add_arguments(parser)
    args = parser.parse_args(rest)
    try:
        return int(module.run(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
