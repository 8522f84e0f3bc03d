"""What the study's and the teaching's engine loops share: their threads and their link watch.

On the real clock an engine runs one acquisition thread (read the source, process, trigger the
sound in the call that processed the frame) and hands everything slow (disk writes, the agent's
update) to one worker thread, in order. On a VirtualClock neither exists: the caller steps the
engine and jobs run inline, so a whole session or exam runs in seconds with real timing.
"""

from __future__ import annotations

import queue
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, Callable, TypeVar

from robopatient.blocks import LinkEvent, LinkState

T = TypeVar("T")


class EngineThreads:
    """The acquisition thread and the worker of one engine (`name`: session, exam)."""

    def __init__(self, name: str, virtual: bool, worker_name: str = "worker"):
        self.name = name
        self.worker = None if virtual else ThreadPoolExecutor(1, thread_name_prefix=f"{name}-{worker_name}")
        self.stop = threading.Event()  # asks the acquisition loop to end
        self.ended = threading.Event()  # the engine reached its end (or its loop stopped)
        self._thread: threading.Thread | None = None

    def start(self, run: Callable[[], None]) -> None:
        """The acquisition thread, running `run` (the engine's loop) until it returns."""
        self._thread = threading.Thread(target=run, name=f"{self.name}-acquisition", daemon=True)
        self._thread.start()

    def submit(self, job: Callable[[], Any]) -> Future | None:
        """Run `job` on the worker (a Future) or, on a virtual clock, now (None)."""
        if self.worker is None:
            job()
            return None
        return self.worker.submit(job)

    def run(self, job: Callable[[], T]) -> T:
        """Run `job` on the worker, in order after what is queued, and wait for it (inline when virtual)."""
        return job() if self.worker is None else self.worker.submit(job).result()

    def stop_acquisition(self) -> None:
        """Stop the acquisition thread and wait for it (unless called from it)."""
        self.stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)

    def shutdown(self) -> None:
        """Finish what the worker has queued, then end it."""
        if self.worker is not None:
            self.worker.shutdown(wait=True)


def drain(q: queue.SimpleQueue[T]) -> list[T]:
    """Everything queued now, oldest first, without waiting."""
    out = []
    while True:
        try:
            out.append(q.get_nowait())
        except queue.Empty:
            return out


class LinkWatch:
    """The source's link changes: `lost` after a disconnect; on reconnect the pipeline's filters
    restart (a stale average would carry the force from before the gap)."""

    def __init__(self) -> None:
        self.lost = False

    def poll(self, source: Any, pipeline: Any, was_down: bool = False) -> list[tuple[LinkEvent, str]]:
        """(event, "lost" | "back" | "") for each link event since the last poll; `was_down`: the
        engine counts the link as down already (e.g. it started unconnected)."""
        out = []
        for ev in source.events():
            change = ""
            if ev.state in (LinkState.DISCONNECTED, LinkState.CLOSED):
                self.lost, change = True, "lost"
            elif ev.state == LinkState.CONNECTED and (self.lost or was_down):
                self.lost, change = False, "back"
                pipeline.reset_filters()
            out.append((ev, change))
        return out
