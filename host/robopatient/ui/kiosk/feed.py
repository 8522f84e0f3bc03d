"""Live force for the windows: a ring buffer filled on the acquisition thread, read at display rate.

The session engine owns the source while a session runs; a `TappedPipeline` handed to it copies
every processed block into the feed. Outside a session an `IdleReader` thread reads the source
itself (operator plot, calibration wizard). The UI thread only ever copies arrays out.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from robopatient.blocks import RawBlock
from robopatient.errors import RobopatientError
from robopatient.signal.pipeline import ForceBlock


@dataclass
class FeedWindow:
    t_device_s: np.ndarray  # (n,)
    t_host_s: np.ndarray  # (n,)
    cells_n: np.ndarray  # (n, 4) filtered per cell
    filtered_n: np.ndarray  # (n,) the session's force


class RawCapture:
    """Raw per-cell values collected from the moment it was started (calibration)."""

    def __init__(self) -> None:
        self._chunks: list[np.ndarray] = []
        self._t0: float | None = None
        self._t1: float | None = None

    def add(self, raw: RawBlock) -> None:
        if len(raw):
            self._chunks.append(np.asarray(raw.values, float))
            self._t0 = raw.t_device_s[0] if self._t0 is None else self._t0
            self._t1 = raw.t_device_s[-1]

    @property
    def duration_s(self) -> float:
        return 0.0 if self._t0 is None or self._t1 is None else float(self._t1 - self._t0)

    @property
    def n(self) -> int:
        return sum(len(c) for c in self._chunks)

    def mean(self) -> np.ndarray:
        if not self._chunks:
            raise RobopatientError("no samples were captured: is the board connected?")
        return np.vstack(self._chunks).mean(axis=0)


class ForceFeed:
    """Thread-safe ring of the latest processed samples (device time, per-cell and total force)."""

    def __init__(self, capacity: int = 20_000):
        self._cap = capacity
        self._t = np.zeros(capacity)
        self._th = np.zeros(capacity)
        self._cells = np.zeros((capacity, 4))
        self._f = np.zeros(capacity)
        self._n = 0  # samples ever pushed
        self._lock = threading.Lock()
        self._captures: list[RawCapture] = []

    def push(self, raw: RawBlock, block: ForceBlock) -> None:
        n = len(block)
        if n == 0:
            return
        with self._lock:
            for c in self._captures:
                c.add(raw)
            if n > self._cap:
                block_slice = slice(n - self._cap, n)
                n = self._cap
            else:
                block_slice = slice(0, n)
            idx = (self._n + np.arange(n)) % self._cap
            self._t[idx] = block.t_device_s[block_slice]
            self._th[idx] = block.t_host_s[block_slice]
            self._cells[idx] = block.cells_filtered_n[block_slice]
            self._f[idx] = block.filtered_n[block_slice]
            self._n += n

    @property
    def count(self) -> int:
        return self._n

    def latest(self) -> tuple[float, float] | None:
        """(host arrival time, filtered force) of the newest sample."""
        with self._lock:
            if self._n == 0:
                return None
            i = (self._n - 1) % self._cap
            return float(self._th[i]), float(self._f[i])

    def window(self, seconds: float) -> FeedWindow:
        """The samples of the last `seconds` of device time, oldest first."""
        with self._lock:
            n = min(self._n, self._cap)
            idx = (self._n - n + np.arange(n)) % self._cap
            t, th, cells, f = self._t[idx], self._th[idx], self._cells[idx], self._f[idx]
        if n:
            keep = t >= t[-1] - seconds
            t, th, cells, f = t[keep], th[keep], cells[keep], f[keep]
        return FeedWindow(t.copy(), th.copy(), cells.copy(), f.copy())

    def start_capture(self) -> RawCapture:
        cap = RawCapture()
        with self._lock:
            self._captures.append(cap)
        return cap

    def stop_capture(self, cap: RawCapture) -> None:
        with self._lock:
            if cap in self._captures:
                self._captures.remove(cap)


class TappedPipeline:
    """A signal pipeline that also copies each processed block into a ForceFeed.

    Everything else (tare, calibration, reset_filters ...) is the wrapped pipeline's own.
    """

    def __init__(self, pipeline, feed: ForceFeed):
        self._pipeline = pipeline
        self._feed = feed

    def process(self, raw: RawBlock) -> ForceBlock:
        block = self._pipeline.process(raw)
        self._feed.push(raw, block)
        return block

    def __getattr__(self, name: str):
        return getattr(self._pipeline, name)


class IdleReader:
    """Reads a started source into the feed while no session runs (a daemon thread)."""

    def __init__(self, source, pipeline, feed: ForceFeed):
        self.source, self.pipeline, self.feed = source, TappedPipeline(pipeline, feed), feed
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="idle-reader", daemon=True)

    def start(self) -> "IdleReader":
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set():
            raw = self.source.read(timeout=0.05)
            if raw is not None and len(raw):
                self.pipeline.process(raw)
            elif getattr(self.source, "threaded", True) is False:
                time.sleep(0.01)  # a virtual-clock source does not block in read()

    def stop(self) -> None:
        """Stop reading; returns once the thread no longer touches the source."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
