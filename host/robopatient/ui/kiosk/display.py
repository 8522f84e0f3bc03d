"""Is there a display Qt can open? Asked before Qt starts, because Qt aborts (a core dump, exit
134, and its own multi-line message) when its platform plugin finds no display."""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from pathlib import Path

NO_DISPLAY_HINT = ("run it on the kiosk's desktop (over SSH: DISPLAY=:0), or for a headless check: "
                   "QT_QPA_PLATFORM=offscreen robopatient kiosk --screenshot shot.png --exit-after 5")


def display_problem(environ: Mapping[str, str] | None = None, platform: str | None = None,
                    x11_sockets: Path = Path("/tmp/.X11-unix")) -> str | None:
    """Why Qt would find no display, in one line; None when it should find one.

    Only Linux's windowing plugins (xcb, wayland) need a display server; Windows and macOS
    always have one, and an explicit other plugin (offscreen, eglfs, vnc...) needs none.
    """
    env = os.environ if environ is None else environ
    if (platform or sys.platform) != "linux":
        return None
    qpa = env.get("QT_QPA_PLATFORM", "").split(":")[0].strip().lower()
    if qpa and not qpa.startswith(("xcb", "wayland")):
        return None
    if env.get("WAYLAND_DISPLAY") and not qpa.startswith("xcb"):
        return None
    display = env.get("DISPLAY", "")
    if not display:
        return "no display found (DISPLAY and WAYLAND_DISPLAY are not set)"
    host, _, number = display.partition(":")
    local = host in ("", "unix") and number.split(".")[0].isdigit()
    if local and not (x11_sockets / f"X{number.split('.')[0]}").exists():
        return f"no display found (no X server is running on DISPLAY={display})"
    return None
