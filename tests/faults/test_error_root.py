"""The error root in every command: bad input is a RobopatientError (one line naming the file,
exit 2); any other exception, a plain ValueError included, is a bug (exit 1, "internal error",
the traceback in a file). No command catches plain ValueError to mean bad input."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from robopatient import cli

HOST = Path(cli.__file__).resolve().parent

# `except ... ValueError` allowed in a command's code only around one parse of one value the
# standard library reports with ValueError (and nothing else in the try): (module, function).
PARSES = {
    ("records/cli_history.py", "run"): "date.fromisoformat of --since",
    ("sources/emulator/cli_emulate.py", "_arg"): "int()/float() of one stdin word, re-raised as RobopatientError",
    ("session/cli_soak.py", "rss_mb"): "int() of /proc/self/statm, with a fallback",
    ("ui/kiosk/calibration_steps.py", "fits"): "fit_cell's degenerate fit, re-raised as CellFitError naming the cell",
}


def _command_modules() -> list[Path]:
    mods = {HOST / (m.removeprefix("robopatient.").replace(".", "/") + ".py") for m, _ in cli.COMMANDS.values()}
    mods |= set((HOST / "ui").rglob("*.py")) | {HOST / "selftest" / "checks.py", HOST / "cli.py"}
    return sorted(p for p in mods if p.exists())


def _catches_value_error(handler: ast.ExceptHandler) -> bool:
    names = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return any(isinstance(n, ast.Name) and n.id == "ValueError" for n in names)


def test_no_command_catches_plain_value_error_to_mean_bad_input():
    found = []
    for path in _command_modules():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for func in ast.walk(tree):
            if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(func):
                if isinstance(node, ast.ExceptHandler) and node.type is not None and _catches_value_error(node):
                    key = (path.relative_to(HOST).as_posix(), func.name)
                    if key not in PARSES:
                        found.append(f"{key[0]}:{node.lineno} in {key[1]}()")
    assert not found, "catch RobopatientError (bad input), not ValueError (a bug): " + ", ".join(found)


# --------------------------------------------------------------------------- bad input: exit 2, one line


def _deep_json(path: Path) -> Path:
    path.write_text("[" * 50_000 + "]" * 50_000)
    return path


def _resumable(session_copy: Path) -> Path:
    """A session folder whose last trial row is torn: resume redoes it (reaches the sources)."""
    trials = session_copy / "trials.csv"
    trials.write_bytes(trials.read_bytes()[:-40])
    return session_copy


def _resume_with_participant(session_copy: Path, participant: Path) -> Path:
    meta_path = _resumable(session_copy) / "session.json"
    meta = json.loads(meta_path.read_text())
    meta["run_options"]["autopilot"] = [str(participant)]
    meta_path.write_text(json.dumps(meta))
    return session_copy


def _cohort(tmp_path: Path) -> Path:
    folder = tmp_path / "cohort"
    folder.mkdir()
    (folder / "cohort.json").write_text("{}")
    (folder / "exams.jsonl").write_text("{\"trainee\": 1}\n" + "[" * 50_000 + "\n")
    return folder


def _one_line(err: str, *words: str) -> None:
    assert err.count("\n") == 1 and "Traceback" not in err and "internal error" not in err, err
    for w in words:
        assert w in err, err


@pytest.mark.parametrize("command", ["session run", "session resume", "monitor", "teach run --case",
                                     "teach run --trainee", "bench teach --cohort", "learn prior", "bench learn",
                                     "emulate"])
def test_bad_input_to_each_command_is_one_line_naming_the_file(command, tmp_path, request, capsys):
    deep = _deep_json(tmp_path / "deep.json")
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    named = deep
    if command == "session run":
        argv = ["session", "run", "--autopilot", str(deep), "--fast", "--quiet", "--out", str(tmp_path / "d")]
    elif command == "session resume":
        folder = _resume_with_participant(request.getfixturevalue("session_copy"), deep)
        argv = ["session", "resume", str(folder), "--quiet"]
    elif command == "monitor":
        argv, named = ["monitor", "--source", "replay", "--path", str(fifo), "--duration", "1"], fifo
    elif command == "teach run --case":
        (named := tmp_path / "deep.toml").write_text("x = " + "[" * 50_000 + "]" * 50_000 + "\n")
        argv = ["teach", "run", "--case", str(named), "--fast", "--out", str(tmp_path / "d")]
    elif command == "teach run --trainee":
        argv, named = ["teach", "run", "--case", "normal", "--trainee", str(fifo), "--fast", "--out",
                       str(tmp_path / "d")], fifo
    elif command == "bench teach --cohort":
        folder = _cohort(tmp_path)
        argv, named = ["bench", "teach", "--cohort", str(folder)], folder / "exams.jsonl"
    elif command == "learn prior":
        argv = ["learn", "prior", "--from", str(deep), "--out", str(tmp_path / "prior.json")]
    elif command == "bench learn":
        (named := tmp_path / "p.json").write_bytes(b'{"schema": "caf\xe9"}')
        argv = ["bench", "learn", "--participants", str(named), "--reps", "1", "--trials", "2"]
    else:
        argv, named = ["emulate", "--profile", f"trace:{fifo}", "--duration", "1"], fifo
    rc = cli.main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    _one_line(err, f"robopatient {' '.join(argv[:1] if argv[0] in ('monitor', 'emulate') else argv[:2])}:",
              str(named))


# --------------------------------------------------------------------------- a bug: exit 1, internal error


def _inject(monkeypatch, target: str) -> None:
    module, _, name = target.rpartition(".")

    def injected(*args, **kwargs):
        raise ValueError("injected: a bug, not bad input")
    monkeypatch.setattr(f"{module}.{name}", injected)


INJECTED = {  # command -> (argv, the function inside its old `except ValueError` that raises)
    "session run": (["session", "run", "--autopilot", "parametric", "--participant", "P1", "--fast", "--quiet"],
                    "robopatient.session.autopilot.load_participants"),
    "session resume": (None, "robopatient.session.cli_run.open_parts"),
    "monitor": (["monitor", "--source", "emulator", "--duration", "0.2"],
                "robopatient.sources.cli_monitor.open_source"),
    "teach run": (["teach", "run", "--case", "normal", "--fast"], "robopatient.teaching.cases.resolve_case"),
    "teach history": (["teach", "history"], "robopatient.records.cli_history.load_config"),
    "bench teach --cohort": (None, "robopatient.teaching.psychometrics.analyse"),
    "learn prior": (None, "robopatient.session.cli_prior.find_sources"),
    "emulate": (["emulate", "--profile", "press:x"], "robopatient.sources.emulator.cli_emulate.parse_profile"),
}


@pytest.mark.parametrize("command", list(INJECTED))
def test_an_injected_value_error_is_an_internal_error(command, tmp_path, monkeypatch, request, capsys):
    argv, target = INJECTED[command]
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    if command == "session resume":
        argv = ["session", "resume", str(_resumable(request.getfixturevalue("session_copy"))), "--quiet"]
    elif command == "bench teach --cohort":
        folder = tmp_path / "cohort"
        folder.mkdir()
        (folder / "cohort.json").write_text("{}")
        (folder / "exams.jsonl").write_text('{"trainee": "t", "group": "novice", "case": "normal", "score": 50, '
                                            '"verdict": "fail", "checklist": []}\n')
        argv = ["bench", "teach", "--cohort", str(folder)]
    elif command == "learn prior":
        argv = ["learn", "prior", "--from", str(tmp_path), "--out", str(tmp_path / "prior.json")]
    if argv[:2] == ["session", "run"] or argv[:2] == ["teach", "run"]:
        argv = [*argv, "--out", str(tmp_path / "d")]
    _inject(monkeypatch, target)
    rc = cli.main(argv)
    err = capsys.readouterr().err
    assert rc == 1, err
    assert "internal error (ValueError: injected" in err and "traceback was written to" in err, err
    written = list((tmp_path / "state" / "robopatient" / "internal-errors").glob("*.txt"))
    assert written and "injected: a bug" in written[0].read_text()


# --------------------------------------------------------------------------- the kiosk, in its own process

KIOSK = """import sys
if sys.argv[1] == "inject":
    import robopatient.sources as s
    def open_source(*a, **k):
        raise ValueError("injected: a bug, not bad input")
    s.open_source = open_source
from robopatient import cli
sys.exit(cli.main(sys.argv[2:]))
"""


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["study", "teach"])
def test_the_kiosk_gives_one_line_for_bad_input_and_internal_error_for_a_bug(mode, tmp_path):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "XDG_STATE_HOME": str(tmp_path / "state")}
    base = ["kiosk", "--mode", mode, "--windowed", "--exit-after", "5", "--data-dir", str(tmp_path / "d")]
    if mode == "study":
        bad = [*base, "--source", "replay", "--path", str(fifo)]
    else:
        bad = [*base, "--demo", "--trainee", str(fifo)]
    res = subprocess.run([sys.executable, "-c", KIOSK, "plain", *bad], capture_output=True, text=True, timeout=120,
                         env=env)
    assert res.returncode == 2, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.startswith("robopatient kiosk:")]
    assert len(lines) == 1 and str(fifo) in lines[0] and "Traceback" not in res.stderr, res.stderr
    res = subprocess.run([sys.executable, "-c", KIOSK, "inject", *base, "--demo"], capture_output=True, text=True,
                         timeout=120, env=env)
    assert res.returncode == 1, res.stderr
    assert "robopatient kiosk: internal error (ValueError: injected" in res.stderr, res.stderr
