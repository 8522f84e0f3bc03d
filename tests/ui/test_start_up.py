"""A fast kiosk start: the demo's session (and with it torch, seconds to import) starts only after
the participant window has drawn its first frame, and torch then loads on the session's worker
thread, never on the UI thread."""

from __future__ import annotations

import json
import os
import subprocess
import sys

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


def test_torch_loads_after_the_first_frame_off_the_ui_thread(tmp_path):
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    out = subprocess.run([sys.executable, "-c", PROBE, "kiosk", "--demo", "--data-dir", str(tmp_path),
                          "--screenshot", str(tmp_path / "kiosk.png"), "--exit-after", "3"],
                         env=env, capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr[-3000:]
    probe = json.loads(out.stdout.split("PROBE ", 1)[1])
    assert probe["torch_at_first_frame"] is False, probe
    assert probe.get("thread") not in (None, "MainThread"), probe  # the session's worker loaded it
    assert list(tmp_path.glob("D1_*/session.json"))  # and the demo session did start
