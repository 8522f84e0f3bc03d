"""Clocks: the real monotonic clock, or a virtual one that tests and `--fast` sessions advance.

Everything time-dependent (emulator, session engine, autopilot) takes a clock so that a whole
session can run on a virtual timeline in seconds and on the real one in the kiosk.
"""

from __future__ import annotations

import threading
import time


class RealClock:
    virtual = False

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)


class VirtualClock:
    """Time moves only when someone calls `advance` or `sleep` (which advances)."""

    virtual = True

    def __init__(self, start: float = 0.0):
        self._t = start
        self._lock = threading.Lock()

    def now(self) -> float:
        return self._t

    def advance(self, seconds: float) -> float:
        with self._lock:
            self._t += max(0.0, seconds)
            return self._t

    def sleep(self, seconds: float) -> None:
        self.advance(seconds)


Clock = RealClock | VirtualClock
