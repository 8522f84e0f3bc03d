"""The operator console names the configuration file the kiosk was started with (not "defaults").

The kiosk command runs the Qt application's whole life (exec, then quit), which happens once per
process: it runs in a child process here, so the quit does not reach the event loop of the tests
that follow in this one."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

CHILD = """
import sys
from robopatient.cli import main
from robopatient.ui.study.controller import KioskController
dispose = KioskController.dispose
def spy(self):
    print("CONFIG " + self.operator.config_path.text(), flush=True)
    dispose(self)
KioskController.dispose = spy
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.realtime
def test_the_console_shows_the_config_file_it_was_started_with(tmp_path):
    cfg = tmp_path / "lab.toml"
    cfg.write_text("[session]\ntrials_per_voice = 12\n")
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, "kiosk", "--config", str(cfg), "--source", "emulator", "--windowed",
         "--data-dir", str(tmp_path / "data"), "--exit-after", "0.5"],
        capture_output=True, text=True, timeout=300, env={**os.environ, "QT_QPA_PLATFORM": "offscreen"})
    assert proc.returncode == 0, proc.stderr
    shown = [line.split(" ", 1)[1] for line in proc.stdout.splitlines() if line.startswith("CONFIG ")]
    assert shown == [str(cfg.resolve())]
