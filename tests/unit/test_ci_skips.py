"""No silent skips on CI: without jackd a JACK test skips on a dev machine and fails under CI=true."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
JACK_TEST = "tests/audio/test_player_jack.py::test_retrigger_during_a_sound"


def _run_without_jackd(tmp_path: Path, ci: str | None) -> subprocess.CompletedProcess:
    # A PATH with no jackd on it: the fixture's shutil.which("jackd") finds nothing.
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PATH"] = str(tmp_path)
    if ci is not None:
        env["CI"] = ci
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", JACK_TEST], cwd=REPO,
                          env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_missing_jackd_skips_on_a_dev_machine_and_fails_under_ci(tmp_path):
    dev = _run_without_jackd(tmp_path, None)
    assert dev.returncode == 0, dev.stdout[-2000:]
    assert "skipped" in dev.stdout and "jackd is not installed" in dev.stdout
    assert "failed" not in dev.stdout
    ci = _run_without_jackd(tmp_path, "true")
    assert ci.returncode == 1, ci.stdout[-2000:]
    # A skip in a fixture becomes a setup error, one in the test body a failure: both fail the run.
    assert ("error" in ci.stdout or "failed" in ci.stdout) and "skipped" not in ci.stdout
    assert "CI=true and a required tool is absent" in ci.stdout and "jackd is not installed" in ci.stdout
