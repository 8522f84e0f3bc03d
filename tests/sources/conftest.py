"""A `robopatient emulate` subprocess on a pty, controlled through its stdin."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest


class EmulatorProcess:
    def __init__(self, tmp_path: Path, *args: str):
        self.link = tmp_path / "board"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "robopatient", "emulate", "--link", str(self.link), *args],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        first = self.proc.stdout.readline()
        assert first.startswith("PTY /dev/"), first
        self.pty = first.split()[1]

    def send(self, line: str) -> str:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        while True:
            reply = self.proc.stdout.readline().strip()
            if not reply.startswith("PTY"):
                return reply

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.send("quit")
                self.proc.wait(timeout=3)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()


@pytest.fixture
def emulator(tmp_path):
    procs = []

    def start(*args: str) -> EmulatorProcess:
        p = EmulatorProcess(tmp_path, *args)
        procs.append(p)
        return p

    yield start
    for p in procs:
        p.close()


@pytest.fixture
def drain():
    def drain(source, seconds: float) -> list:
        """Read every block for `seconds` of wall time."""
        blocks, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            b = source.read(timeout=0.05)
            if b is not None:
                blocks.append(b)
        return blocks
    return drain
