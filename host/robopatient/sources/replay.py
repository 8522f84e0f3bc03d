"""Replay of recorded force traces (the study's `T<n> S<k>.txt` files), in real time or at full speed.

The study's traces are already processed (moving average, dead-band, floor), so this source
declares `processed = True`: the pipeline passes the recorded total through unchanged. Having
only the total, it spreads it evenly over the four cells (centre of pressure at the middle).
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np

from robopatient.reference_format import parse_trace_name, read_trace
from robopatient.blocks import LinkEvent, LinkState, RawBlock, Units
from robopatient.sources.base import Source


def trace_files(path: str | Path) -> list[Path]:
    """A trace file, or every `T<n> S<k>.txt` of a folder in trial order."""
    path = Path(path)
    if path.is_file():
        return [path]
    found = [(parse_trace_name(p.name), p) for p in path.iterdir()]
    files = [p for key, p in sorted((k, p) for k, p in found if k is not None)]
    if not files:
        raise FileNotFoundError(f"no T<n> S<k>.txt traces in {path}")
    return files


class ReplaySource(Source):
    units = Units.NEWTONS
    processed = True

    def __init__(self, path: str | Path, speed: float = 1.0, chunk: int = 20, loop: bool = False):
        self.name = f"replay:{Path(path).name}"
        super().__init__()
        self.files = trace_files(path)
        self.speed, self.chunk, self.loop = speed, chunk, loop
        self._thread: threading.Thread | None = None
        self._running = False
        self.finished = threading.Event()
        self._gen = self._chunks()

    def _chunks(self):
        t_offset = 0.0
        seq = 0
        while True:
            for f in self.files:
                trace = read_trace(f)
                t = trace.time_s - trace.time_s[0] + t_offset
                step = np.median(np.diff(t)) if len(t) > 1 else 0.001
                for i in range(0, len(t), self.chunk):
                    sl = slice(i, i + self.chunk)
                    n = len(t[sl])
                    total = trace.force_n[sl]
                    yield RawBlock(seq=np.arange(seq, seq + n), t_device_s=t[sl], t_host_s=np.zeros(n),
                                   values=np.repeat(total[:, None] / 4.0, 4, axis=1),
                                   status=np.zeros((n, 4), np.uint8), board_total_n=total.copy())
                    seq += n
                t_offset = t[-1] + step
            if not self.loop:
                return

    def start(self) -> None:
        self._event(LinkEvent(time.monotonic(), LinkState.CONNECTED, self.name))
        self._status.configured_rate_hz = 1000.0
        if self.speed > 0:
            self._running = True
            self._thread = threading.Thread(target=self._run, name="replay", daemon=True)
            self._thread.start()

    def _run(self) -> None:
        t0 = time.monotonic()
        for block in self._gen:
            if not self._running:
                return
            due = t0 + block.t_device_s[-1] / self.speed
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            self._publish(block)
        self.finished.set()

    def _publish(self, block: RawBlock) -> None:
        block.t_host_s[:] = time.monotonic()
        with self._status_lock:
            self._status.frames += len(block)
            self._status.rate_hz = self._status.configured_rate_hz
        self._emit(block)

    def read(self, timeout: float | None = 0.1) -> RawBlock | None:
        if self.speed > 0:
            return super().read(timeout)
        block = next(self._gen, None)  # as fast as possible: one chunk per call
        if block is None:
            self.finished.set()
            return None
        self._publish(block)
        return super().read(0)

    def close(self) -> None:
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._event(LinkEvent(time.monotonic(), LinkState.CLOSED))
