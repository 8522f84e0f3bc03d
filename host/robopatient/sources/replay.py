"""Replay of recorded force traces, in real time or at full speed.

Two kinds of recording:
- the study's `T<n> S<k>.txt` traces (a file or a folder of them): already processed (moving
  average, dead-band, floor), so the source declares `processed = True` and the pipeline passes
  the recorded total through unchanged; having only the total, it spreads it evenly over the
  four cells (centre of pressure at the middle);
- per-cell traces (`cell_traces`: an earlier robopatient's `Time LC_1 .. LC_4 ...` tables, this
  project's session and exam samples files; a session folder replays its samples/ in order, an
  exam folder its samples.csv): newtons per cell, not processed, so they go through the whole
  pipeline and give a centre of pressure from the configured plate geometry.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np

from robopatient.blocks import LinkEvent, LinkState, RawBlock, Units
from robopatient.reference_format import parse_trace_name, read_trace
from robopatient.sources.base import Source
from robopatient.sources.cell_traces import looks_like_cell_trace, read_cell_trace


def trace_files(path: str | Path) -> list[Path]:
    """A trace file; an exam folder's samples.csv; a session folder's samples/*.csv in order;
    or every `T<n> S<k>.txt` of a folder in trial order."""
    path = Path(path)
    if path.is_file():
        return [path]
    if (path / "samples.csv").is_file():
        return [path / "samples.csv"]
    if (path / "samples").is_dir() and any((path / "samples").glob("*.csv")):
        return sorted((path / "samples").glob("*.csv"))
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
        # Per-cell recordings are raw newtons per cell: the pipeline processes them fully.
        self.per_cell = looks_like_cell_trace(self.files[0])
        self.processed = not self.per_cell
        # Read now, to fail with the file's name before a session or exam folder exists, rather
        # than in the reader thread after it does.
        if self.per_cell:
            self._traces = [read_cell_trace(f) for f in self.files]
        else:
            self._refs = [read_trace(f) for f in self.files]
        self.speed, self.chunk, self.loop = speed, chunk, loop
        self._thread: threading.Thread | None = None
        self._running = False
        self.finished = threading.Event()
        self._gen = self._chunks()

    def _chunks(self):
        t_offset = 0.0
        seq = 0
        while True:
            for k, f in enumerate(self.files):
                if self.per_cell:
                    trace = self._traces[k]
                    time_s, cells = trace.time_s, trace.cells_n
                    totals = trace.total_n if trace.total_n is not None else np.full(len(time_s), np.nan)
                else:
                    ref = self._refs[k]
                    time_s, totals = ref.time_s, ref.force_n
                    cells = np.repeat(totals[:, None] / 4.0, 4, axis=1)
                t = time_s - time_s[0] + t_offset
                step = np.median(np.diff(t)) if len(t) > 1 else 0.001
                for i in range(0, len(t), self.chunk):
                    sl = slice(i, i + self.chunk)
                    n = len(t[sl])
                    yield RawBlock(seq=np.arange(seq, seq + n), t_device_s=t[sl], t_host_s=np.zeros(n),
                                   values=cells[sl].copy(), status=np.zeros((n, 4), np.uint8),
                                   board_total_n=totals[sl].copy())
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
