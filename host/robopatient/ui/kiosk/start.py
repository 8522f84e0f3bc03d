"""What both kiosk modes do at start and for a headless check: the sound output (or silence,
said once), and the two windows written as PNGs (`--screenshot PATH`)."""

from __future__ import annotations

import sys
from pathlib import Path

from robopatient.config import Config


def open_player_or_silent(config: Config, messages: list[str]):
    """The configured player; with no sound card, by audio.missing, the silent backend and a message
    saying so, or AudioDeviceError."""
    from robopatient.audio.player import open_output
    return open_output(config.audio, messages)


def operator_path(path: str | Path) -> Path:
    p = Path(path)
    return p.with_name(f"{p.stem}-operator{p.suffix or '.png'}")


def write_pair(screen_window, operator_window, path: str | Path) -> bool:
    """The participant (trainee) window to PATH, the operator window to PATH-operator."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    screen_window.prepare_frames()
    screen_window.repaint()
    ok = screen_window.grab().save(str(path))
    ok = operator_window.grab().save(str(operator_path(path))) and ok
    if ok:
        print(f"robopatient kiosk: wrote {path} and {operator_path(path)}")
    else:
        print(f"robopatient kiosk: could not write {path}", file=sys.stderr)
    return ok
