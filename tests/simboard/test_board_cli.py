"""The simulated board's own bad input: each gets a clear message, none a crash."""

from __future__ import annotations

import subprocess

import pytest

pytestmark = pytest.mark.simboard


def _run(binaries, *args, stdin: str = "") -> subprocess.CompletedProcess:
    elf, board = binaries
    return subprocess.run([str(board), *args, str(elf)], input=stdin, capture_output=True, text=True, timeout=30)


@pytest.mark.parametrize("args, message", [
    (("--speed", "fast"), "--speed takes realtime, max or a positive factor"),
    (("--ppm", "1,2,3"), "--ppm takes four comma-separated numbers"),
    (("--offsets", "1,2,x,4"), "--offsets takes four comma-separated numbers"),
    (("--dead", "5"), "--dead takes a chip number 1..4"),
])
def test_bad_options_are_refused(sim_binaries, args, message):
    run = _run(sim_binaries, *args)
    assert run.returncode == 2
    assert message in run.stderr


def test_bad_force_script_names_the_line(sim_binaries, tmp_path):
    script = tmp_path / "s.txt"
    script.write_text("0 0 0 0 0\n1 1 1 1\n")
    run = _run(sim_binaries, "--script", str(script))
    assert run.returncode == 2 and f"{script}:2: expected 't f1 f2 f3 f4'" in run.stderr
    script.write_text("0 0 0 0 0\n0 1 1 1 1\n")
    run = _run(sim_binaries, "--script", str(script))
    assert run.returncode == 2 and f"{script}:2: times must increase" in run.stderr


def test_missing_firmware_is_reported(sim_binaries, tmp_path):
    _, board = sim_binaries
    run = subprocess.run([str(board), str(tmp_path / "nope.elf")], capture_output=True, text=True, timeout=30)
    assert run.returncode == 1 and "cannot read firmware" in run.stderr


def test_unknown_control_lines_are_refused_and_the_board_runs_on(sim_board, tmp_path):
    board = sim_board()
    board.proc.stdin.write("frobnicate 3\n")
    board.proc.stdin.flush()
    assert board.wait_event("error")["message"] == "unknown command: frobnicate"
    board.proc.stdin.write("dead 9\n")  # no such chip
    board.proc.stdin.flush()
    assert "unknown command" in board.wait_event("error")["message"]
    bad = tmp_path / "bad.txt"
    bad.write_text("oops\n")
    board.proc.stdin.write(f"play {bad}\n")
    board.proc.stdin.flush()
    assert "expected 't f1 f2 f3 f4'" in board.wait_event("error")["message"]
    first = board.stats()["sim_s"]
    assert board.stats()["sim_s"] > first  # still running
    assert board.stop()["event"] == "exit"


def test_duration_ends_the_run_with_statistics(sim_binaries):
    run = _run(sim_binaries, "--speed", "max", "--duration", "0.5")
    assert run.returncode == 0
    last = run.stdout.strip().splitlines()[-1]
    import json
    stats = json.loads(last)
    assert stats["event"] == "exit" and 0.5 <= stats["sim_s"] < 0.51
    assert stats["bursts"] >= 30  # 80 Hz after the chips' 50 ms settling
