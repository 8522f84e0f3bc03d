"""A source that speaks the board protocol over a byte transport (serial port or in-process emulator).

One implementation of the host side of firmware/PROTOCOL.md: connect (with back-off after a
loss), GET_INFO + START on every connect, decode the stream, turn sample frames into RawBlocks,
route ACK/NACK to waiting commands, keep the latest INFO and DIAG, count everything. The
consumer's `read()` does the I/O (no reader thread), on the real clock or on a virtual one.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Protocol

import numpy as np

from robopatient.blocks import LinkEvent, LinkState, RawBlock, Units
from robopatient.clock import Clock, RealClock, VirtualClock
from robopatient.protocol import (
    PROTOCOL_VERSION,
    Ack,
    Diag,
    Frame,
    GetInfo,
    Info,
    Nack,
    Reason,
    Sample,
    Start,
    StreamDecoder,
    encode,
    fields_of,
)
from robopatient.sources.base import RateMeter, Source

_NIBBLES = np.arange(4) * 4


class DeviceClock:
    """The board's u32 microsecond counter (wraps after 71.6 min) as continuous seconds.

    A backwards step of more than half the range is a wrap; a smaller one is a reboot of the
    board: its new count (time since boot) is added to the last time (plus the link gap, if any).
    """

    def __init__(self) -> None:
        self._base = 0
        self._last: int | None = None
        self._resume_gap_us = 0

    def after_reconnect(self, gap_s: float) -> None:
        self._resume_gap_us = int(gap_s * 1e6)

    def seconds(self, t_us: np.ndarray) -> np.ndarray:
        t_us = np.asarray(t_us, dtype=np.int64)
        if len(t_us) == 0:
            return t_us.astype(float)
        prev = np.concatenate([[self._last if self._last is not None else t_us[0]], t_us[:-1]])
        step = t_us - prev
        if step.min() >= 0:  # the usual case
            out = (t_us + self._base) / 1e6
        else:
            jump = np.where(step < -(1 << 31), 1 << 32, np.where(step < 0, prev + self._resume_gap_us, 0))
            offsets = self._base + np.cumsum(jump)
            out = (t_us + offsets) / 1e6
            self._base = int(offsets[-1])
        self._resume_gap_us = 0
        self._last = int(t_us[-1])
        return out


class Transport(Protocol):
    def open(self) -> None: ...  # raises OSError when the device is absent
    def read(self, timeout: float) -> bytes: ...  # raises OSError when the device is lost
    def write(self, data: bytes) -> None: ...
    def close(self) -> None: ...


def protocol_mismatch(name: str, board_version: int) -> str:
    """What the operator must do when the board speaks another protocol version (all its frames are refused)."""
    fix = ("update the board's firmware (hardware/README.md, Flashing)" if board_version < PROTOCOL_VERSION
           else "update this program")
    return (f"{name}: the board's firmware speaks protocol {board_version}, this program protocol "
            f"{PROTOCOL_VERSION}: {fix}")


def calibration_problem(info: Info) -> str:
    """Why an INFO frame's calibration cannot convert counts to newtons ('' if it can): a scale
    of 0, or a non-finite scale or offset, would turn every force into nan or inf."""
    for i, (offset, scale) in enumerate(zip(info.offsets, info.scales), start=1):
        if not math.isfinite(scale) or scale == 0:
            return f"cell {i} scale is {scale} counts/N"
        if not math.isfinite(offset):
            return f"cell {i} offset is {offset}"
    return ""


class CommandError(RuntimeError):
    """A command was refused (NACK, with its reason) or not answered in time."""


class FramedSource(Source):
    units = Units.COUNTS

    def __init__(self, transport: Transport, name: str, rate_hz: float = 0.0,
                 clock: Clock | None = None, reconnect_initial_s: float = 0.1,
                 reconnect_max_s: float = 2.0):
        self.name = name
        super().__init__()
        self.transport = transport
        self.clock = clock or RealClock()
        self.requested_rate_hz = rate_hz
        self._backoff = (reconnect_initial_s, reconnect_max_s)
        self._next_try = 0.0
        self._delay = reconnect_initial_s
        self._connected = False
        self._lost_at: float | None = None
        self._last_data_host: float | None = None
        self._decoder = StreamDecoder()
        self._device_clock = DeviceClock()
        self._rate = RateMeter()
        self._cmd_seq = 0
        self._pending: dict[int, list] = {}
        self._write_lock = threading.Lock()
        self._pump_lock = threading.Lock()
        self._status.configured_rate_hz = rate_hz

    # ------------------------------------------------------------------ lifecycle
    # No reader thread: the consumer's read() does the I/O, so a frame costs one wake-up
    # (a thread hand-off per frame cost more CPU than decoding it). The OS buffers the port
    # while the consumer is busy (4 KiB on a pty: 130 ms at 1 kHz).

    def start(self, wait_info_s: float = 1.0) -> None:
        """Connect; wait up to `wait_info_s` for the board's INFO (its calibration)."""
        deadline = time.monotonic() + (0.0 if self.clock.virtual else wait_info_s)
        self._pump(0.0)
        while self._status.info is None and time.monotonic() < deadline:
            self._pump(0.02)

    def close(self) -> None:
        with self._pump_lock:
            self._disconnect(None)
        self._event(LinkEvent(self.clock.now(), LinkState.CLOSED))

    def read(self, timeout: float | None = 0.1) -> RawBlock | None:
        """Wait up to `timeout` for bytes (not on a virtual clock), decode them, return the samples."""
        if self._blocks.empty():
            self._pump(0.0 if self.clock.virtual else (timeout or 0.0))
        return super().read(0)

    # ------------------------------------------------------------------ connection

    def _try_connect(self) -> None:
        now = self.clock.now()
        if now < self._next_try:
            return
        try:
            self.transport.open()
        except OSError as exc:
            self._next_try = now + self._delay
            self._delay = min(self._delay * 2, self._backoff[1])
            msg = f"{self.name}: cannot open ({exc}); retrying in {self._delay:.1f} s"
            with self._status_lock:
                self._status.message = msg
            return
        self._connected = True
        self._delay = self._backoff[0]
        self._decoder.reset_sequence()
        self._decoder.resync()
        gap = (now - self._lost_at) if self._lost_at is not None else 0.0
        if self._lost_at is not None:
            self._device_clock.after_reconnect(gap)
            with self._status_lock:
                self._status.reconnects += 1
        self._event(LinkEvent(now, LinkState.CONNECTED, f"{self.name}: connected", gap_s=gap))
        self._lost_at = None
        # pyserial flushes input on open, so ask instead of waiting for boot messages.
        self._send(GetInfo(seq=self._next_seq()))
        self._send(Start(seq=self._next_seq(), rate_hz=int(round(self.requested_rate_hz))))

    def _disconnect(self, reason: str | None) -> None:
        if self._connected:
            self._connected = False
            try:
                self.transport.close()
            except OSError:
                pass
            if reason is not None:
                now = self.clock.now()
                self._lost_at = self._last_data_host if self._last_data_host is not None else now
                self._next_try = now + self._delay
                self._event(LinkEvent(now, LinkState.DISCONNECTED, f"{self.name}: link lost ({reason})"))

    def _pump(self, timeout: float) -> None:
        with self._pump_lock:
            if not self._connected:
                self._try_connect()
                if not self._connected:
                    if not self.clock.virtual:  # wait out the back-off, within the caller's timeout
                        time.sleep(max(0.0, min(timeout, self._next_try - self.clock.now())))
                    return
            try:
                data = self.transport.read(timeout)
            except OSError as exc:
                self._disconnect(str(exc) or type(exc).__name__)
                return
            if data:
                self._handle_bytes(data, self.clock.now())

    # ------------------------------------------------------------------ frames

    def _handle_bytes(self, data: bytes, t_host: float) -> None:
        frames = self._decoder.feed(data)
        samples = []
        for f in frames:
            if type(f) is Sample:
                samples.append(f)
            elif isinstance(f, (Ack, Nack)):
                box = self._pending.get(f.cmd_seq)
                if box is not None:
                    box.append(f)
            elif isinstance(f, Info):
                self._take_info(f)
            elif isinstance(f, Diag):
                with self._status_lock:
                    self._status.diag = fields_of(f)
        stats = self._decoder.stats
        if samples:
            block = self._samples_to_block(samples, t_host)
            self._rate.add(block.t_device_s)
            self._last_data_host = t_host
            last_status = block.status[-1]
        with self._status_lock:
            s = self._status
            s.frames, s.seq_gaps, s.restarts = stats.frames, stats.seq_gaps, stats.restarts
            s.crc_errors, s.framing_errors = stats.crc_errors, stats.framing_errors
            s.bytes_discarded = stats.bytes_discarded
            if stats.peer_version is not None and s.board_protocol != stats.peer_version:
                s.board_protocol = stats.peer_version
                s.message = protocol_mismatch(self.name, stats.peer_version)
            if samples:
                s.faults = (last_status & 0x4).astype(bool).tolist()
                s.saturated = (last_status & 0x2).astype(bool).tolist()
        if samples:
            self._emit(block)

    def _take_info(self, info: Info) -> None:
        """Keep the board's INFO, unless its calibration is nonsense: then keep the last good one
        (or none: counts until a good INFO) and say why in the status."""
        problem = calibration_problem(info)
        with self._status_lock:
            if problem:
                self._status.calibration_refused += 1
                kept = "keeping the last good one" if self._status.info else "no calibration in use"
                self._status.message = f"{self.name}: board calibration refused ({problem}); {kept}"
                return
            self._status.info = fields_of(info)
            if self.requested_rate_hz == 0:
                self._status.configured_rate_hz = float(info.rate_hz)

    def _samples_to_block(self, samples: list[Sample], t_host: float) -> RawBlock:
        # One array build for all fields: per-call numpy overhead dominates at 1 kHz.
        rows = np.array([(s.seq, s.t_us, *s.counts, s.status, s.total_mn) for s in samples], dtype=np.int64)
        return RawBlock(
            seq=rows[:, 0],
            t_device_s=self._device_clock.seconds(rows[:, 1]),
            t_host_s=np.full(len(samples), t_host),
            values=rows[:, 2:6].astype(np.float64),
            status=((rows[:, 6:7] >> _NIBBLES) & 0xF).astype(np.uint8),
            board_total_n=rows[:, 7] / 1000.0,
        )

    def status(self):
        with self._status_lock:
            self._status.rate_hz = self._rate.rate()
        return super().status()

    # ------------------------------------------------------------------ commands

    def _next_seq(self) -> int:
        self._cmd_seq = (self._cmd_seq + 1) & 0xFFFF
        return self._cmd_seq

    def _send(self, frame: Frame) -> None:
        with self._write_lock:
            try:
                # A leading delimiter closes whatever line noise left in the board's receiver.
                self.transport.write(b"\x00" + encode(frame))
            except OSError as exc:
                self._disconnect(str(exc))

    def command(self, frame_cls: type[Frame], timeout: float = 0.5, **fields) -> Ack:
        """Send a command and wait for its ACK; raise CommandError on NACK or time-out."""
        seq = self._next_seq()
        box: list = []
        self._pending[seq] = box
        try:
            self._send(frame_cls(seq=seq, **fields))
            deadline = time.monotonic() + timeout
            while not box and time.monotonic() < deadline and self._connected:
                self._pump(0.01)  # whichever thread pumps routes the answer into box
                if isinstance(self.clock, VirtualClock) and not box:
                    self.clock.advance(0.01)  # e.g. TARE needs samples: let board time pass
        finally:
            self._pending.pop(seq, None)
        if not box:
            raise CommandError(f"{self.name}: no answer to {frame_cls.__name__} within {timeout:.1f} s")
        reply = box[0]
        if isinstance(reply, Nack):
            raise CommandError(f"{self.name}: {frame_cls.__name__} refused: {Reason(reply.reason).name}")
        return reply

    def conversion(self) -> tuple[np.ndarray, np.ndarray]:
        """Counts to newtons from the board's own tare offsets and scales (its INFO reply)."""
        info = self.status().info
        if info is None:
            return super().conversion()
        return np.asarray(info["offsets"], dtype=float), 1.0 / np.asarray(info["scales"], dtype=float)
