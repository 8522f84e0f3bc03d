"""What an engine publishes as it runs: a bounded queue that a poller drains (the UI, at display
rate) and listeners called at once, in the engine's thread. The study and the teaching engines
both use it."""

from __future__ import annotations

from collections import deque
from typing import Callable, Generic, TypeVar

E = TypeVar("E")


class EventFeed(Generic[E]):
    """`publish` appends to the queue and calls every listener; with `on_error`, a listener that
    raises is reported there instead of stopping the engine."""

    def __init__(self, maxlen: int = 10_000, on_error: Callable[[Exception], None] | None = None):
        self._queue: deque[E] = deque(maxlen=maxlen)
        self._listeners: list[Callable[[E], None]] = []
        self._on_error = on_error

    def add_listener(self, fn: Callable[[E], None]) -> None:
        self._listeners.append(fn)

    def publish(self, ev: E) -> None:
        self._queue.append(ev)
        for fn in self._listeners:
            if self._on_error is None:
                fn(ev)
                continue
            try:
                fn(ev)
            except Exception as exc:
                self._on_error(exc)

    def drain(self) -> list[E]:
        """Every event published since the last drain, oldest first (safe against a concurrent publish)."""
        out = []
        while True:
            try:
                out.append(self._queue.popleft())
            except IndexError:
                return out
