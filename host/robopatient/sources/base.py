"""What every force source gives: blocks of raw per-cell samples with device and host time.

A source hands out `RawBlock`s through `read(timeout)`: the board sources do their I/O inside
`read` (on a real or a virtual clock), the NI-DAQ and real-time replay read in a thread. Values
are in the source's own units (`units`): HX711 counts for the board and the emulator, volts for
the NI-DAQ, newtons for replay; the signal pipeline turns them into force. Link problems never
raise into the consumer: they show in `status()` (state, gaps, counters) and in the link events,
and `read` just returns None. The data types live in `robopatient.blocks`, so that the pipeline
needs nothing from this package.
"""

from __future__ import annotations

import collections
import copy
import dataclasses
import queue
import threading
from abc import ABC, abstractmethod

import numpy as np

from robopatient.blocks import LinkEvent, RawBlock, SourceStatus, Units
from robopatient.hardware import HardwareUnavailable


class SourceUnavailable(HardwareUnavailable):
    """A one-shot command's source did not open; the message names the device, the error and the remedy."""


class RateMeter:
    """Samples per second over a sliding window of sample times (cheap to feed per sample)."""

    def __init__(self, window_s: float = 1.0):
        self.window_s = window_s
        self._times: collections.deque[float] = collections.deque()

    def add(self, t: np.ndarray) -> None:
        self._times.extend(t.tolist())
        horizon = self._times[-1] - self.window_s if self._times else 0.0
        while self._times and self._times[0] < horizon:
            self._times.popleft()

    def rate(self) -> float:
        t = self._times
        return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else 0.0


class Source(ABC):
    """Common interface of serial, NI-DAQ, emulator and replay sources."""

    name: str = "source"
    units: Units = Units.COUNTS
    processed: bool = False  # True: values already went through the reference processing

    def __init__(self) -> None:
        self._blocks: queue.Queue[RawBlock] = queue.Queue()
        self._events: queue.Queue[LinkEvent] = queue.Queue()
        self._status = SourceStatus(self.name)
        self._status_lock = threading.Lock()

    @abstractmethod
    def start(self) -> None:
        """Begin acquisition (opens the device; failures show in status, not as exceptions)."""

    @abstractmethod
    def close(self) -> None:
        """Stop acquisition and release the device."""

    def read(self, timeout: float | None = 0.1) -> RawBlock | None:
        """The next block of samples, or None if none arrived within `timeout` seconds."""
        try:
            first = self._blocks.get(timeout=timeout) if timeout else self._blocks.get_nowait()
        except queue.Empty:
            return None
        blocks = [first]
        while True:  # coalesce whatever else is waiting: one pipeline call per read
            try:
                blocks.append(self._blocks.get_nowait())
            except queue.Empty:
                break
        return blocks[0] if len(blocks) == 1 else RawBlock.concat(blocks)

    def events(self) -> list[LinkEvent]:
        """Link events since the last call (connected, lost, reconnected with the gap)."""
        out = []
        while True:
            try:
                out.append(self._events.get_nowait())
            except queue.Empty:
                return out

    def status(self) -> SourceStatus:
        with self._status_lock:
            out = copy.copy(self._status)  # a copy whose lists the caller may keep
            for f in dataclasses.fields(out):
                if isinstance(v := getattr(out, f.name), list):
                    setattr(out, f.name, list(v))
        return out

    def conversion(self) -> tuple[np.ndarray, np.ndarray]:
        """(offset, newtons per unit) per cell: this source's own units-to-force conversion."""
        return np.zeros(4), np.ones(4)

    # -- helpers for subclasses

    def _emit(self, block: RawBlock) -> None:
        if len(block):
            self._blocks.put(block)

    def _event(self, event: LinkEvent) -> None:
        with self._status_lock:
            self._status.state = event.state
            if event.message:
                self._status.message = event.message
            if event.gap_s:
                self._status.gaps_s.append(event.gap_s)
        self._events.put(event)

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()
