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
    """(exam folder, debrief) of `teach run ... --json`."""
    proc = teach("run", *args, "--json")
    assert proc.returncode == 0, proc.stderr
    first, _, rest = proc.stdout.partition("\n")
    assert first.startswith("EXAM ")
    return Path(first.split(" ", 1)[1]), json.loads(rest)
