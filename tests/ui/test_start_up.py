"""A fast kiosk start: torch (seconds to import) loads on the session's worker thread, never on the
UI thread before the first frame; the first frame is drawn before torch has finished loading."""

from __future__ import annotations

import json
import os
import subprocess
import sys

# Runs the real `robopatient kiosk --demo` and records which thread imports torch, and whether the
# screenshot (the first frame) was taken while torch was still absent or loading.
PROBE = r"""
import json, sys, threading
import robopatient.ui.cli_kiosk as kiosk
seen = {}
class Finder:
    def find_spec(self, name, path=None, target=None):
        if name == "torch" and "thread" not in seen:
            seen["thread"] = threading.current_thread().name
        return None
sys.meta_path.insert(0, Finder())
save = kiosk.save_screenshots
def shot(controller, path):
    seen["torch_ready_at_first_frame"] = hasattr(sys.modules.get("torch"), "nn")
    return save(controller, path)
kiosk.save_screenshots = shot
from robopatient.cli import main
code = main(sys.argv[1:])
print("PROBE " + json.dumps(seen))
sys.exit(code)
"""


def test_torch_is_imported_off_the_ui_thread_in_the_demo(tmp_path):
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    shot = tmp_path / "kiosk.png"
    out = subprocess.run([sys.executable, "-c", PROBE, "kiosk", "--demo", "--data-dir", str(tmp_path),
                          "--screenshot", str(shot), "--exit-after", "0"],
                         env=env, capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr[-3000:]
    probe = json.loads(out.stdout.split("PROBE ", 1)[1])
    assert shot.is_file()
    assert probe.get("thread") not in (None, "MainThread"), probe  # the session worker loads it
    assert probe["torch_ready_at_first_frame"] is False, probe
