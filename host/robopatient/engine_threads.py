"""What the study's and the teaching's engines share: the parts each holds (`EngineBase`: config,
source, log, clock, pipeline, player, event feed), their threads and their link watch.

On the real clock an engine runs one acquisition thread (read the source, process, trigger the
sound in the call that processed the frame) and hands everything slow (disk writes, the agent's
update) to one worker thread, in order. On a VirtualClock neither exists: the caller steps the
engine and jobs run inline, so a whole session or exam runs in seconds with real timing.
"""

from __future__ import annotations

import dataclasses
import queue
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, Callable, Generic, Self, TypeVar

from robopatient.blocks import LinkEvent, LinkState
from robopatient.clock import Clock, RealClock
from robopatient.config import Config
from robopatient.records.events import EventFeed
from robopatient.signal import make_pipeline
from robopatient.sources.base import Source

T = TypeVar("T")
E = TypeVar("E")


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


class EngineBase(Generic[E]):
    """The parts both engines hold alike. `log` is the engine's folder writer (its `folder` is the
    engine's); `pipeline` defaults to the configured one, `player` to a silent one (same timing,
    closed with the engine; a given player stays open); `on_error` gets a listener's exception
    instead of the engine loop (None: it propagates)."""

    def __init__(self, name: str, config: Config, source: Source, log: Any, clock: Clock | None,
                 pipeline: Any, player: Any, *, worker_name: str = "worker",
                 on_error: Callable[[Exception], None] | None = None):
        self.config = config
        self.source = source
        self.log = log
        self.folder = log.folder
        self.clock = clock or RealClock()
        self.virtual = bool(self.clock.virtual)
        self.pipeline = pipeline if pipeline is not None else make_pipeline(config, source)
        self._owns_player = player is None
        if player is None:
            from robopatient.audio.player import open_player
            player = open_player(dataclasses.replace(config.audio, backend="none"))
        self.player = player
        self._feed: EventFeed[E] = EventFeed(on_error=on_error)
        self._lock = threading.Lock()  # the event batch: events come from the caller's thread too
        self._link = LinkWatch()
        self._threads = EngineThreads(name, self.virtual, worker_name=worker_name)
        self._started = False
        self._taring = False

    def events(self) -> list[E]:
        """The events since the last call, oldest first."""
        return self._feed.drain()

    def add_listener(self, fn: Callable[[E], None]) -> None:
        """fn(event) on the acquisition thread (the stepping thread on a virtual clock): keep it quick."""
        self._feed.add_listener(fn)

    def wait(self, timeout: float | None = None) -> bool:
        """True once the engine reached its end (real clock)."""
        return self._threads.ended.wait(timeout)

    def close(self) -> None:
        raise NotImplementedError

    def _close_player(self) -> None:
        if self._owns_player:
            self.player.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
