"""Small manners of the commands: a closed pipe, Ctrl+C/SIGTERM with an END line, no raw Python
structures on the terminal, no dangling --link, no silent writing into a non-empty report folder."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SHORT = """[session]
voices = ["male"]
familiarisation_trials = 0
trials_per_voice = 3
break_after_trial = 0
[learning]
agent = "thompson"
"""


def command(*args) -> list[str]:
    return [sys.executable, "-m", "robopatient", *map(str, args)]


def test_a_reader_that_goes_away_is_no_traceback():
    r, w = os.pipe()
    os.close(r)  # like `| head` that has already exited: every write meets a closed pipe
    try:
        proc = subprocess.run(command("teach", "cases", "--json"), stdout=w, stderr=subprocess.PIPE, text=True,
                              timeout=60)
    finally:
        os.close(w)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr


def test_session_run_prints_events_as_fields_not_python_dicts(tmp_path):
    cfg = tmp_path / "short.toml"
    cfg.write_text(SHORT)
    proc = subprocess.run(command("session", "run", "--config", cfg, "--autopilot", "parametric", "--participant",
                                  "P1", "--fast", "--data-dir", tmp_path / "data"),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "{'" not in proc.stdout and "state: state=end" in proc.stdout, proc.stdout


def _wait_for(proc: subprocess.Popen, prefix: str, timeout: float = 60.0) -> str:
    assert proc.stdout is not None
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if line.startswith(prefix):
            return line.strip()
    raise AssertionError(f"no {prefix!r} line")


@pytest.mark.realtime
@pytest.mark.xfail(strict=False, reason="known defect, open: in CI's one-worker step the resumed session sometimes "
                   "does not handle the stop within 5 s (END idle, aborted=0) or does not exit within 30 s; "
                   "it passes alone and in a loop of SIGINTs at 0-0.5 s")
@pytest.mark.parametrize("after_s", [0.0, 1.0], ids=["as-it-starts", "running"])
def test_ctrl_c_in_session_resume_ends_with_an_end_line(tmp_path, after_s):
    """Ctrl+C as the resumed session starts (before its loop runs) or while it runs: the session
    ends marked aborted, with its END line."""
    cfg = tmp_path / "short.toml"
    cfg.write_text(SHORT.replace("trials_per_voice = 3", "trials_per_voice = 30"))
    live = command("session", "run", "--config", cfg, "--participant", "P1", "--audio", "none",
                   "--data-dir", tmp_path / "data")
    first = subprocess.Popen(live, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    folder = _wait_for(first, "SESSION ").split(" ", 1)[1]
    first.kill()  # a power cut: the session is left to resume
    first.communicate()
    second = subprocess.Popen(command("session", "resume", folder, "--audio", "none"), stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for(second, "SESSION ")
    time.sleep(after_s)
    second.send_signal(signal.SIGINT)
    try:
        out, err = second.communicate(timeout=30)
    finally:
        second.kill()  # a hung session must not outlive the test
    assert second.returncode == 130, err
    assert any(line.startswith("END ") and "aborted=1" in line for line in out.splitlines()), out
    assert "Traceback" not in err, err


def test_emulate_removes_its_link_at_exit_and_on_sigterm(tmp_path):
    link = tmp_path / "board"
    proc = subprocess.run(command("emulate", "--link", link, "--duration", "0.5"), capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and not link.exists() and not link.is_symlink(), proc.stderr
    run = subprocess.Popen(command("emulate", "--link", link), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    _wait_for(run, "PTY ")
    assert link.is_symlink()
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=20)
    assert run.returncode in (0, 130) and "Traceback" not in err, err
    assert not link.is_symlink()


def test_analyze_does_not_write_silently_into_a_non_empty_folder(tmp_path):
    out = tmp_path / "report"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    exams = tmp_path / "nothing"
    exams.mkdir()
    proc = subprocess.run(command("analyze", exams, "--out", out), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "is not empty" in proc.stderr and "--force" in proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"] and Path(out / "notes.txt").read_text() == "mine"
