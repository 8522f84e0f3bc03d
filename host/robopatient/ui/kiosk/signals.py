"""Ctrl+C and SIGTERM end the kiosk like its own quit: the session or exam in progress is aborted
and logged (END written), the windows close, and the command exits 130.

Python runs a signal handler only between bytecodes, and inside Qt's event loop no Python runs
until an event arrives, so a plain handler would wait (the demo seemed not to stop) and the
default one raises KeyboardInterrupt inside whatever slot runs next (a traceback from the event
filter, and Qt painting after its windows were torn down). The usual remedy: the handler only
notes the signal; `signal.set_wakeup_fd` writes a byte to a socket pair, whose QSocketNotifier
wakes the event loop, which then quits in order.
"""

from __future__ import annotations

import os
import signal
import socket
import sys
from collections.abc import Callable

from PySide6.QtCore import QObject, QSocketNotifier

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
INTERRUPTED_EXIT = 130


class EarlySignals:
    """Until the windows are up: a stop signal ends the kiosk at once, exit 130. Nothing needs
    saving yet (no session or exam starts before the event loop runs), and the start-up is long
    (torch's import in the preload takes tens of seconds on a loaded PC), so waiting for it would
    make Ctrl+C seem ignored; raising KeyboardInterrupt inside that import instead crashes the
    interpreter at exit, which os._exit skips. (The handler runs between bytecodes: a long C call,
    such as loading one of torch's shared libraries, still finishes first.)"""

    def __init__(self) -> None:
        self._old = {s: signal.signal(s, self._exit) for s in STOP_SIGNALS}

    def _exit(self, signum: int, frame) -> None:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(INTERRUPTED_EXIT)

    def close(self) -> None:
        for s, old in self._old.items():
            signal.signal(s, old)


class SignalQuit(QObject):
    """While alive, SIGINT/SIGTERM call `quit` once on the UI thread; `received` is the signal number."""

    def __init__(self, quit: Callable[[], None], early: EarlySignals | None = None):
        super().__init__()
        self.received: int | None = None
        self._quit: Callable[[], None] | None = quit
        self._rsock, self._wsock = socket.socketpair()
        for s in (self._rsock, self._wsock):
            s.setblocking(False)
        self._old_fd = signal.set_wakeup_fd(self._wsock.fileno())
        old = {s: signal.signal(s, self._note) for s in STOP_SIGNALS}
        self._old = early._old if early is not None else old  # the handlers from before the kiosk
        self._notifier = QSocketNotifier(self._rsock.fileno(), QSocketNotifier.Type.Read, self)
        self._notifier.activated.connect(self._wake)

    def _note(self, signum: int, frame) -> None:
        if self.received is None:
            self.received = signum

    def _wake(self, *_args) -> None:
        try:
            while self._rsock.recv(64):
                pass
        except (BlockingIOError, InterruptedError):
            pass
        if self.received is not None and self._quit is not None:
            quit, self._quit = self._quit, None  # a second Ctrl+C while closing changes nothing
            quit()

    def exit_code(self, otherwise: int) -> int:
        """`otherwise`; after a stop signal 130, and the process ends here (see below)."""
        if self.received is None:
            return otherwise
        # Everything is saved and closed by now (the engine's log, the windows, the source). The
        # interpreter's own finalisation (torch's and Qt's teardown) takes seconds on a loaded PC,
        # and a stop signal is a request to be gone: skip it.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(INTERRUPTED_EXIT)

    def close(self) -> None:
        """Back to the handlers before (after the windows are gone)."""
        self._notifier.setEnabled(False)
        for s, old in self._old.items():
            signal.signal(s, old)
        signal.set_wakeup_fd(self._old_fd)
        self._rsock.close()
        self._wsock.close()
