"""Without [records] both modes run as before: no socket is opened, no thread is left, pylsl is not
loaded and no outbox is made (a child process with every socket operation refused)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

CHILD = r"""
import json, socket, sys, threading
def refuse(*a, **k):
    raise AssertionError("network use with [records] absent")
for name in ("connect", "connect_ex", "bind", "sendto", "send", "listen"):
    setattr(socket.socket, name, refuse)
before = {t.name for t in threading.enumerate()}
from robopatient.cli import main
out, config = sys.argv[1], sys.argv[2]
rc_teach = main(["teach", "run", "--case", "appendicitis", "--fast", "--out", out, "--trainee-id", "alice"])
rc_study = main(["session", "run", "--config", config, "--autopilot", "parametric", "--participant", "P1", "--fast",
                 "--quiet", "--out", out])
after = {t.name for t in threading.enumerate()}
print(json.dumps({"rc": [rc_teach, rc_study], "pylsl": "pylsl" in sys.modules, "new_threads": sorted(after - before)}))
"""


@pytest.mark.slow
def test_both_modes_unchanged_without_records(tmp_path):
    config = tmp_path / "c.toml"
    config.write_text('[session]\nvoices = ["male"]\nfamiliarisation_trials = 0\ntrials_per_voice = 2\n'
                      'break_after_trial = 0\n[learning]\nagent = "interactive"\n')
    proc = subprocess.run([sys.executable, "-c", CHILD, str(tmp_path / "data"), str(config)], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["rc"] == [0, 0], proc.stdout
    assert result["pylsl"] is False and result["new_threads"] == []
    assert not (tmp_path / "data" / ".xapi-outbox").exists()
    # The refusal itself works (so the run above could not have used the network unnoticed).
    probe = subprocess.run([sys.executable, "-c", CHILD.split("before =")[0] + "import socket\n"
                            "socket.socket().connect(('127.0.0.1', 9))"], capture_output=True, text=True, timeout=60)
    assert probe.returncode != 0 and "network use" in probe.stderr
