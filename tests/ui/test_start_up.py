"""No freeze in the participant's time: torch (seconds to import, and it holds the interpreter while
its libraries load, on whichever thread) is loaded before the kiosk's windows open, so neither the
first frame nor the first trial waits for it (learning.factory.preload)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

# Runs the real `robopatient kiosk --demo` and records which thread imports torch, whether torch
# was loaded (or loading) when the participant window drew its first frame, and that the session ran.
PROBE = r"""
import json, sys, threading
from robopatient.ui.study.participant import ParticipantWindow
seen = {}
class Finder:
    def find_spec(self, name, path=None, target=None):
        if name == "torch" and "thread" not in seen:
            seen["thread"] = threading.current_thread().name
        return None
sys.meta_path.insert(0, Finder())
paint = ParticipantWindow.paintEvent
def first_paint(self, event):
    seen.setdefault("torch_at_first_frame", "torch" in sys.modules)
    return paint(self, event)
ParticipantWindow.paintEvent = first_paint
from robopatient.cli import main
code = main(sys.argv[1:])
print("PROBE " + json.dumps(seen))
sys.exit(code)
"""


@pytest.mark.realtime
def test_torch_is_loaded_before_the_first_frame_and_not_by_the_session(tmp_path):
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    out = subprocess.run([sys.executable, "-c", PROBE, "kiosk", "--demo", "--data-dir", str(tmp_path),
                          "--screenshot", str(tmp_path / "kiosk.png"), "--exit-after", "3"],
                         env=env, capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr[-3000:]
    probe = json.loads(out.stdout.split("PROBE ", 1)[1])
    assert probe["torch_at_first_frame"] is True, probe
    assert probe.get("thread") == "MainThread", probe  # at start, not by the session's worker mid-session
    assert list(tmp_path.glob("D1_*/session.json"))  # and the demo session did start
