"""The `robopatient` command: one argparse tree of groups and commands.

Each command lives in the package that owns its concern, as a module with
`add_arguments(parser)` and `run(args) -> int`. Only the module of the command being run is
imported (the tree's other leaves carry their one-line help only), so `robopatient --help`,
`robopatient bench --help` and light commands start fast (no torch, no Qt).

Conventions every command follows (docs/commands.md):
- one name per concept: options are singular (`--agent`, `--voice`), a list is comma-separated;
  the folder a command creates its session or exam folders in is `--data-dir`; older spellings
  stay accepted as aliases and are marked as such in `--help`;
- an error is one line, `robopatient <command>: <what is wrong and what to do>`, on stderr;
- exit status: see EXIT_STATUS below.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import os
import signal
import sys
import threading
from typing import Any, NoReturn

from robopatient import __version__
from robopatient.errors import RobopatientError
from robopatient.hardware import HardwareUnavailable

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
    ("learn", "family"): ("robopatient.learning.cli_family",
                          "simulated participants outside the fitted (logistic) family"),
    ("teach", "run"): ("robopatient.teaching.cli_run", "one teaching exam, headless, and its debrief"),
    ("teach", "cases"): ("robopatient.teaching.cli_cases", "list the clinical cases"),
    ("teach", "report"): ("robopatient.teaching.cli_report", "the debrief pictures of past exams"),
    ("teach", "cohort"): ("robopatient.teaching.cli_cohort", "a simulated cohort of novices and experts sits "
                                                             "every case (the assessment's own test)"),
    ("teach", "history"): ("robopatient.records.cli_history", "each trainee's exams over time, items missed most"),
    ("records", "sync"): ("robopatient.records.cli_sync", "send the exam records waiting for the learning "
                                                          "record store"),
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
    ("bench", "history"): ("robopatient.records.cli_bench", "trainee index: build and query over many exams"),
    ("bench", "teach"): ("robopatient.teaching.cli_bench", "frame -> sound call latency, pain model throughput; "
                                                           "--cohort DIR: the verdict's psychometrics"),
}

GROUPS: dict[str, str] = {
    "session": "study sessions: run, resume, export, import",
    "learn": "learning from study data",
    "teach": "teaching exams: run one, list the cases, voice profiles",
    "records": "the kiosk's records in its users' systems: xAPI to a learning record store",
    "bench": "benchmarks; each target is judged PASS/FAIL (--check: a miss exits 1)",
}

EXIT_STATUS = """exit status:
  0    done
  1    internal error (a bug: the message says where the traceback was written)
  2    usage error or bad input: a wrong option, a bad file, missing hardware (one line says what to do)
  3    the kiosk was stopped on purpose by the operator (quit chord); autostart does not restart it
  130  interrupted by Ctrl+C (SIGINT) or SIGTERM, after saving what was running"""


def _words(words: tuple[str, ...]) -> str:
    return " ".join(words)


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Shows each option's default in its help, unless the help already speaks of it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (text == argparse.SUPPRESS or "default" in text.lower() or default in (None, False, "", [])
                or default is argparse.SUPPRESS or isinstance(action, argparse._HelpAction)):
            return text
        shown = ",".join(map(str, default)) if isinstance(default, (list, tuple)) else "%(default)s"
        return f"{text} (default: {shown})" if text else f"default: {shown}"


class Parser(argparse.ArgumentParser):
    """One error form for every command: `robopatient <command>: <message>`, exit 2; the usage
    line before it, and a suggestion for a mistyped option."""

    def error(self, message: str) -> NoReturn:
        if message.startswith("unrecognized arguments:"):
            known = [s for a in self._actions for s in a.option_strings]
            for word in message.split(":", 1)[1].split():
                close = difflib.get_close_matches(word.split("=")[0], known, n=1, cutoff=0.6)
                if close:
                    message += f" (did you mean {close[0]}?)"
                    break
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: {message}\n")


def _parser(prog: str, description: str, **kw: Any) -> Parser:
    return Parser(prog=prog, description=description, epilog=EXIT_STATUS, formatter_class=Formatter, **kw)


def _group_overview(group: str) -> str:
    rows = [(w[1], s) for w, (_, s) in COMMANDS.items() if len(w) == 2 and w[0] == group]
    return "\n".join([f"{group} commands:"] + [f"  {w:<10} {s}" for w, s in rows])


def unknown_command(argv: list[str]) -> str | None:
    """The one-line complaint about a mistyped command (with the closest ones), or None."""
    groups = {w[0] for w in COMMANDS}
    top = sorted(groups)
    if not argv or argv[0].startswith("-"):
        return None
    first = argv[0]
    if first not in groups:
        close = difflib.get_close_matches(first, top, n=2, cutoff=0.6)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        return f"robopatient: unknown command {first!r}{hint} (robopatient --help lists them)"
    subs = sorted(w[1] for w in COMMANDS if len(w) == 2 and w[0] == first)
    if not subs or len(argv) < 2 or argv[1].startswith("-") or argv[1] in subs:
        return None
    close = difflib.get_close_matches(argv[1], subs, n=2, cutoff=0.5)
    hint = f"; did you mean {' or '.join(repr(f'{first} {c}') for c in close)}?" if close else ""
    return (f"robopatient {first}: unknown command {f'{first} {argv[1]}'!r}{hint} "
            f"(choose from {', '.join(subs)})")


def build_parser(selected: tuple[str, ...] | None = None) -> tuple[Parser, Parser | None, Any]:
    """The command tree; only `selected`'s module is imported and given its options.

    Returns (the root parser, the selected command's parser and module, or None, None)."""
    root = _parser("robopatient", f"Robopatient {__version__}: palpation-training kiosk, study and teaching "
                                  "tools.\n`robopatient GROUP --help` lists a group's commands, "
                                  "`robopatient COMMAND --help` a command's options.")
    root.add_argument("--version", action="version", version=f"robopatient {__version__}")
    top = root.add_subparsers(dest="command", metavar="COMMAND", title="commands", parser_class=Parser)
    groups: dict[str, Any] = {}
    chosen, module = None, None
    for words, (module_name, summary) in COMMANDS.items():
        if len(words) == 2 and words[0] not in groups:
            group = top.add_parser(words[0], help=GROUPS.get(words[0], ""), description=GROUPS.get(words[0]),
                                   epilog=EXIT_STATUS, formatter_class=Formatter)
            groups[words[0]] = group.add_subparsers(dest="subcommand", metavar="COMMAND", title="commands",
                                                    parser_class=Parser)
        where = groups[words[0]] if len(words) == 2 else top
        leaf = where.add_parser(words[-1], help=summary, description=summary, epilog=EXIT_STATUS,
                                formatter_class=Formatter)
        leaf.set_defaults(_words=words)
        if words == selected:
            chosen, module = leaf, importlib.import_module(module_name)
            module.add_arguments(leaf)
            if words[0] == "bench":  # every benchmark judges its targets (robopatient.verdicts)
                leaf.add_argument("--check", action="store_true",
                                  help="exit 1 when a target is missed (the verdicts print either way)")
    return root, chosen, module


def _match(argv: list[str]) -> tuple[str, ...] | None:
    for n in (2, 1):
        if tuple(argv[:n]) in COMMANDS:
            return tuple(argv[:n])
    return None


def _interrupt_on_sigterm() -> None:
    """SIGTERM (systemctl stop, kill, a CI timeout) ends a command as Ctrl+C does: through the same
    KeyboardInterrupt handling, which saves what was running and says so."""
    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, interrupt)


def _stdout_closed() -> int:
    """The reader went away (`robopatient teach cases --json | head`): stop quietly, as `cat` does."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())  # the interpreter's final flush must not fail again
    return 0


def main(argv: list[str] | None = None) -> int:
    if argv is None:  # the real command line (not a test calling main): signals are ours
        _interrupt_on_sigterm()
    argv = list(sys.argv[1:] if argv is None else argv)
    problem = unknown_command(argv)
    if problem:
        print(problem, file=sys.stderr)
        return 2
    selected = _match(argv)
    parser, leaf, module = build_parser(selected)
    if not argv:
        parser.print_help()
        return 0
    try:
        args, extra = parser.parse_known_args(argv)
        if extra:  # complained about by the command's own parser: its usage, its options' names
            (leaf or parser).error(f"unrecognized arguments: {' '.join(extra)}")
    except SystemExit as exc:  # --help, --version (0) and usage errors (2)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if module is None:  # a group without its command, e.g. `robopatient bench`
        print(f"robopatient {argv[0]}: which command?\n{_group_overview(argv[0])}", file=sys.stderr)
        return 2
    prog = f"robopatient {_words(selected or ())}"
    try:
        return int(module.run(args) or 0)
    except HardwareUnavailable as exc:  # the same for every command: the cause and the remedy, exit 2
        print(f"robopatient {_words(args._words)}: {exc.line()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return _stdout_closed()
    except RobopatientError as exc:  # bad input: one line naming the file (and key or line)
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # anything else is a bug
        where = write_traceback(exc)
        print(f"{prog}: internal error ({type(exc).__name__}: {str(exc)[:200]}); this is a bug in the program, "
              f"the traceback was written to {where}", file=sys.stderr)
        return 1


def write_traceback(exc: BaseException) -> str:
    """The traceback of an internal error, in a file of its own (the user sees one line)."""
    import tempfile
    import time
    import traceback
    from pathlib import Path

    text = f"robopatient {__version__}\n{' '.join(sys.argv)}\n" + "".join(traceback.format_exception(exc))
    state = Path(os.environ.get("XDG_STATE_HOME") or Path.home() / ".local" / "state")
    for folder in (state / "robopatient" / "internal-errors", Path(tempfile.gettempdir())):
        path = folder / f"robopatient-internal-error-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.txt"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            return str(path)
        except OSError:
            continue
    sys.stderr.write(text)
    return "standard error (no folder was writable)"


if __name__ == "__main__":
    raise SystemExit(main())
