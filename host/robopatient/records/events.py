"""What an engine publishes as it runs: a bounded queue that a poller drains (the UI, at display
rate) and listeners called at once, in the engine's thread; and the folder's event log
(events.jsonl), one JSON object per line. The study and the teaching engines both use them."""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any, Callable, Generic, TypeVar

from robopatient import files
from robopatient.records import durable

E = TypeVar("E")
EVENTS = "events.jsonl"


def append_events(folder: str | Path, events: list[dict[str, Any]]) -> None:
    """Appended to the folder's event log without fsync: the event log is informational (a
    process crash keeps it, a power loss may lose its last lines); what must survive is
    committed elsewhere (trials, debriefs)."""
    if events:
        text = "".join(files.to_json(e, default=durable.json_default) + "\n" for e in events)
        durable.append_durable(Path(folder) / EVENTS, text.encode("utf-8"), fsync=False)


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
