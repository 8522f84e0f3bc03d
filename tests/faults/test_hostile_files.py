"""Files from anyone through the one input gate (robopatient.files), as a user hands them over:
devices, FIFOs, deep nesting, huge files, bytes that are not UTF-8. Each is one line naming the
file and exit 2, never a hang, a traceback or memory without bound; an internal error is exit 1
with "internal error" and the file the traceback was written to."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from robopatient import cli


def _fifo(tmp_path: Path) -> Path:
    path = tmp_path / "pipe.toml"
    os.mkfifo(path)
    return path


def _deep(tmp_path: Path) -> Path:
    path = tmp_path / "deep.toml"
    path.write_text("x = " + "[" * 50_000 + "]" * 50_000 + "\n")
    return path


def _huge(tmp_path: Path) -> Path:
    path = tmp_path / "huge.toml"
    with open(path, "wb") as f:
        f.truncate(2 << 30)  # sparse: 2 GiB of zeros on no disk space
    return path


def _latin1(tmp_path: Path) -> Path:
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'name = "caf\xe9"\n')
    return path


GIVEN = {"/dev/zero": lambda tmp: Path("/dev/zero"), "fifo": _fifo, "deep": _deep, "huge": _huge,
         "not-utf8": _latin1}
WORDS = {"/dev/zero": "not a regular file", "fifo": "not a regular file", "deep": "nested",
         "huge": "more than", "not-utf8": "not UTF-8"}
COMMANDS = {
    "case": lambda p, out: ["teach", "run", "--case", str(p), "--fast", "--out", str(out)],
    "trainee": lambda p, out: ["teach", "run", "--case", "normal", "--trainee", str(p), "--fast", "--out", str(out)],
    "config": lambda p, out: ["session", "run", "--config", str(p), "--autopilot", "parametric", "--participant",
                              "P1", "--fast", "--out", str(out)],
}


def _main_in_time(argv: list[str], seconds: float = 60.0) -> int:
    result: list[int] = []
    worker = threading.Thread(target=lambda: result.append(cli.main(argv)), daemon=True)
    worker.start()
    worker.join(seconds)
    return result[0] if result else -1


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX only: FIFOs and /dev/zero")
@pytest.mark.parametrize("kind", sorted(GIVEN))
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_devices_fifos_deep_huge_and_non_utf8_files_are_one_line_errors(tmp_path, capsys, command, kind):
    import tracemalloc
    path = GIVEN[kind](tmp_path)
    out = tmp_path / "out"
    tracemalloc.start()
    try:
        rc = _main_in_time(COMMANDS[command](path, out))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
        if kind == "fifo" and rc == -1:  # unblock the reader before failing
            os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
    err = capsys.readouterr().err
    assert rc == 2, (rc, err)
    assert err.count("\n") == 1 and str(path) in err and WORDS[kind] in err and "Traceback" not in err, err
    assert peak < 256 << 20  # never read whole: /dev/zero took 22.5 GB before the OOM killer
    assert not out.exists()


def test_an_internal_error_is_exit_1_with_where_the_traceback_was_written(tmp_path, capsys, monkeypatch):
    from robopatient.teaching import cli_cases
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))

    def broken(args):
        raise KeyError("a bug")
    monkeypatch.setattr(cli_cases, "run", broken)
    assert cli.main(["teach", "cases"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("robopatient teach cases: internal error (KeyError") and err.count("\n") == 1, err
    written = Path(err.rstrip().rsplit(" ", 1)[1])
    assert written.parent == tmp_path / "state" / "robopatient" / "internal-errors"
    assert "KeyError: 'a bug'" in written.read_text() and "Traceback" in written.read_text()
