"""Helpers for the teaching tests: the `robopatient teach ...` command in a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path


def teach(*args: str, timeout: float = 180.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robopatient", "teach", *args], capture_output=True, text=True,
                          timeout=timeout)


def teach_json(*args: str) -> tuple[Path, dict]:
    """(exam folder, debrief) of `teach run ... --json`: only the JSON on stdout, the folder on stderr."""
    proc = teach("run", *args, "--json")
    assert proc.returncode == 0, proc.stderr
    folder = next(line for line in proc.stderr.splitlines() if line.startswith("EXAM "))
    return Path(folder.split(" ", 1)[1]), json.loads(proc.stdout)
