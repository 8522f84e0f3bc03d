"""With no display, `robopatient kiosk` says so in one line and exits 2 (not Qt's abort, exit 134)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from robopatient.ui.kiosk.display import display_problem


def test_display_problem_cases(tmp_path):
    (tmp_path / "X0").touch()  # a running X server's socket
    linux = {"platform": "linux", "x11_sockets": tmp_path}
    assert "DISPLAY and WAYLAND_DISPLAY" in display_problem({}, **linux)
    assert "DISPLAY=:3" in display_problem({"DISPLAY": ":3"}, **linux)
    assert display_problem({"DISPLAY": ":0"}, **linux) is None
    assert display_problem({"DISPLAY": ":0.0"}, **linux) is None
    assert display_problem({"DISPLAY": "localhost:10.0"}, **linux) is None  # ssh -X: not checked locally
    assert display_problem({"WAYLAND_DISPLAY": "wayland-0"}, **linux) is None
    assert display_problem({"QT_QPA_PLATFORM": "xcb", "WAYLAND_DISPLAY": "wayland-0"}, **linux) is not None
    assert display_problem({"QT_QPA_PLATFORM": "offscreen"}, **linux) is None
    assert display_problem({"QT_QPA_PLATFORM": "eglfs"}, **linux) is None
    assert display_problem({}, platform="win32") is None


@pytest.mark.skipif(sys.platform != "linux", reason="X11 / Wayland displays are Linux's")
@pytest.mark.parametrize("display", [None, ":97"])
def test_kiosk_without_a_display_exits_2_with_one_line(tmp_path, display):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    if display:
        env["DISPLAY"] = display  # no X server runs there
    out = subprocess.run([sys.executable, "-m", "robopatient", "kiosk", "--demo", "--data-dir", str(tmp_path)],
                         env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert lines[0].startswith("robopatient kiosk: no display found")
    assert "QT_QPA_PLATFORM=offscreen" in lines[0] and "--screenshot" in lines[0]
    assert "qt.qpa" not in out.stderr and "Aborted" not in out.stderr
