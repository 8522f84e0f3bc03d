"""A behavioural model of the board on the wire (firmware/PROTOCOL.md), with no I/O of its own.

`BoardModel.advance(t_s)` returns the bytes the board would have sent up to emulator time t_s;
`receive(bytes)` handles host commands. The pty emulator (`robopatient emulate`) and the
in-process emulator source both wrap this one model, so they behave identically.

HX711 model per cell: counts = offset + counts_per_n * force + noise, clipped to the signed
24-bit range (clipped counts set SATURATED). Faults on request: dropped frames (sequence
numbers skip), corrupted frames (one byte changed on the wire), a stall, a dead channel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robopatient.config import EmulatorConfig
from robopatient.protocol import (
    RATE_MAX_HZ,
    RATE_MIN_HZ,
    Ack,
    CalStatus,
    Diag,
    FrameError,
    FrameType,
    Info,
    Nack,
    Reason,
    Sample,
    Status,
    encode,
    pack_status,
)
from robopatient.protocol.frames import COMMAND_TYPES, MAX_FRAME, PROTOCOL_VERSION, decode
from robopatient.sources.emulator.profiles import Profile, Rest

FW_VERSION = (1, 0, 0)
BOARD_ID = 0x454D5531  # "EMU1"
INT24_MIN, INT24_MAX = -(1 << 23), (1 << 23) - 1
# Plain ints: IntFlag arithmetic costs microseconds per sample at 1 kHz on a virtual clock.
_NOT_READY, _SATURATED, _FAULT = int(Status.NOT_READY), int(Status.SATURATED), int(Status.FAULT)
_DESYNC = int(Status.DESYNC)


@dataclass
class Faults:
    """Pending faults; the counters count down as frames go out."""

    drop_next: int = 0  # sample frames to drop (sequence numbers still advance)
    corrupt_next: int = 0  # sample frames to send with one byte changed
    stall_until_s: float = -1.0  # no output before this emulator time
    dead_channels: set[int] = field(default_factory=set)  # chips that never become ready
    saturate_channels: set[int] = field(default_factory=set)
    desync_channels: set[int] = field(default_factory=set)  # chips one SCK pulse out of step


class BoardModel:
    def __init__(self, config: EmulatorConfig | None = None, profile: Profile | None = None):
        self.config = config or EmulatorConfig()
        self.profile: Profile = profile or Rest()
        self.faults = Faults()
        self._rng = np.random.default_rng(self.config.seed)
        self._offsets = np.asarray(self.config.offsets, dtype=float)
        self._cpn = np.asarray(self.config.counts_per_n, dtype=float)
        # The board's stored calibration: as if a lab calibrated it against the true values.
        self.eeprom: dict | None = {"offsets": [int(o) for o in self._offsets], "scales": list(self._cpn)}
        self.native_rate_hz = float(self.config.rate_hz)
        self.protocol_version = PROTOCOL_VERSION  # an older number plays a board with old firmware
        self.boot(0.0)

    # ------------------------------------------------------------------ lifecycle

    def boot(self, t_s: float) -> None:
        """Power-on: counters reset, calibration loaded, streaming at the native rate."""
        self.t0 = t_s
        self.seq = 0
        self.rate_hz = self.native_rate_hz
        self.streaming = True
        self._next_sample_s = t_s + 1.0 / self.rate_hz
        self._next_diag_s = t_s + self.config.diag_period_s
        self._out = bytearray(b"\x00")  # boot sync delimiter
        self._rx = bytearray()
        self._tare: dict[str, Any] | None = None
        self._last_counts = [0, 0, 0, 0]
        self.load_calibration()
        self.reset_diagnostics()

    def reset_diagnostics(self) -> None:
        self.diag: dict[str, Any] = {"good": [0] * 4, "saturated": [0] * 4, "fault": [0] * 4, "desync": [0] * 4,
                                     "rx_errors": 0, "samples_in_period": 0, "rate_dhz": [0] * 4}
        self.frames_sent = 0

    def load_calibration(self) -> bool:
        if self.eeprom is None:
            self.cal_offsets, self.cal_scales, self.cal_status = [0] * 4, [1.0] * 4, CalStatus.BLANK
            return False
        self.cal_offsets = list(self.eeprom["offsets"])
        self.cal_scales = list(self.eeprom["scales"])
        self.cal_status = CalStatus.LOADED
        return True

    # ------------------------------------------------------------------ output

    def _t_us(self, t_s: float) -> int:
        return int(round((t_s - self.t0) * 1e6)) & 0xFFFFFFFF

    def _send(self, frame_cls, t_s: float, **fields) -> None:
        self._out += encode(frame_cls(seq=self.seq, t_us=self._t_us(t_s), **fields), self.protocol_version)
        self.seq = (self.seq + 1) & 0xFFFF
        self.frames_sent += 1

    def _read_chips(self, t_s: float) -> tuple[list[int], list[int]]:
        force = self.profile.force_at(t_s - self.t0)
        noise = self._rng.normal(0.0, self.config.noise_n, 4)
        counts = np.rint(self._offsets + self._cpn * (force + noise)).tolist()
        status = [0, 0, 0, 0]
        faults, diag = self.faults, self.diag
        for ch in range(4):
            if ch in faults.saturate_channels:
                counts[ch] = INT24_MAX
            if ch in faults.dead_channels:
                counts[ch] = self._last_counts[ch]
                status[ch] = _NOT_READY | _FAULT
                continue
            if counts[ch] >= INT24_MAX or counts[ch] <= INT24_MIN:
                counts[ch] = min(max(counts[ch], INT24_MIN), INT24_MAX)
                status[ch] |= _SATURATED
                diag["saturated"][ch] += 1
            if ch in faults.desync_channels:  # its bits arrive one pulse late, as the firmware sees it
                counts[ch] = int(counts[ch]) >> 1
                status[ch] |= _DESYNC
                diag["desync"][ch] += 1
            diag["good"][ch] += 1
        counts = [int(c) for c in counts]
        self._last_counts = counts
        return counts, status

    def _total_mn(self, counts: list[int], status: list[int]) -> int:
        total = 0.0
        for i in range(4):
            if not status[i] & _FAULT:
                total += (counts[i] - self.cal_offsets[i]) / self.cal_scales[i]
        return int(min(max(round(total * 1000), -(2**31)), 2**31 - 1))

    def _sample(self, t_s: float) -> None:
        counts, status = self._read_chips(t_s)
        self.diag["samples_in_period"] += 1
        if self._tare is not None:
            self._tare["sum"] += counts
            self._tare["n"] += 1
            if self._tare["n"] >= self._tare["target"]:
                self.cal_offsets = [int(round(x)) for x in self._tare["sum"] / self._tare["n"]]
                self.cal_status = CalStatus.UNSAVED
                self._send(Ack, t_s, cmd_seq=self._tare["cmd_seq"], cmd_type=FrameType.TARE)
                self._tare = None
        if not self.streaming:
            return
        if self.faults.drop_next > 0:
            self.faults.drop_next -= 1
            self.seq = (self.seq + 1) & 0xFFFF  # the board made it; the wire lost it
            return
        start = len(self._out)
        self._send(Sample, t_s, counts=tuple(counts), status=pack_status(status),
                   total_mn=self._total_mn(counts, status))
        if self.faults.corrupt_next > 0:
            self.faults.corrupt_next -= 1
            pos = start + 1 + int(self._rng.integers(0, len(self._out) - start - 2))
            old = self._out[pos]
            self._out[pos] = old ^ 0x5A if old != 0x5A else 0x01  # never 0x00, never unchanged

    def _diag(self, t_s: float) -> None:
        period = self.config.diag_period_s
        n = self.diag["samples_in_period"]
        rate_dhz = [0 if ch in self.faults.dead_channels else int(round(10 * n / period)) for ch in range(4)]
        self.diag["samples_in_period"] = 0
        self._send(Diag, t_s, rate_dhz=tuple(rate_dhz), good=tuple(self.diag["good"]),
                   saturated=tuple(self.diag["saturated"]), fault=tuple(self.diag["fault"]),
                   frames_sent=self.frames_sent & 0xFFFFFFFF, uart_overruns=0,
                   rx_errors=self.diag["rx_errors"] & 0xFFFF, worst_loop_us=120,
                   uptime_s=int(t_s - self.t0), reset_cause=1, desync=tuple(self.diag["desync"]))

    def advance(self, t_s: float) -> bytes:
        """Run the board up to emulator time t_s; return the bytes it sent meanwhile."""
        while True:
            t_next = min(self._next_sample_s, self._next_diag_s)
            if t_next > t_s:
                break
            if t_next == self._next_diag_s:
                self._diag(t_next)
                self._next_diag_s += self.config.diag_period_s
            else:
                self._sample(t_next)
                # A new sample period: the native chips run on regardless of decimation.
                self._next_sample_s += 1.0 / self.rate_hz
        if t_s < self.faults.stall_until_s:
            return b""
        out = bytes(self._out)
        self._out.clear()
        return out

    def next_event_s(self) -> float:
        return max(min(self._next_sample_s, self._next_diag_s), self.faults.stall_until_s)

    def dead_channel(self, ch: int, dead: bool = True) -> None:
        if dead and ch not in self.faults.dead_channels:
            self.diag["fault"][ch] += 1
            self.faults.dead_channels.add(ch)
        elif not dead:
            self.faults.dead_channels.discard(ch)

    # ------------------------------------------------------------------ input

    def receive(self, data: bytes, t_s: float) -> None:
        """Bytes from the host; complete command frames are handled at once."""
        self._rx += data
        *packets, rest = bytes(self._rx).split(b"\x00")
        self._rx[:] = rest if len(rest) <= MAX_FRAME + 2 else b""
        for packet in packets:
            if packet:
                self._command(packet, t_s)

    def _nack(self, t_s: float, seq: int, ftype: int, reason: Reason) -> None:
        self._send(Nack, t_s, cmd_seq=seq, cmd_type=ftype, reason=reason)

    def _command(self, packet: bytes, t_s: float) -> None:
        try:
            # each command type has its own fields: dispatched on TYPE below
            cmd: Any = decode(packet, self.protocol_version)
        except FrameError as exc:
            self.diag["rx_errors"] += 1
            reason = {"crc": Reason.BAD_CRC, "version": Reason.BAD_VERSION, "type": Reason.UNKNOWN_TYPE,
                      "length": Reason.BAD_LENGTH}.get(exc.kind, Reason.BAD_FRAMING)
            # CRC was good: seq and type can be echoed
            trusted = exc.seq is not None and exc.ftype is not None
            self._nack(t_s, exc.seq if exc.seq is not None and trusted else 0xFFFF,
                       exc.ftype if exc.ftype is not None and trusted else 0xFF, reason)
            return
        t = cmd.TYPE
        if t not in COMMAND_TYPES:
            self._nack(t_s, cmd.seq, t, Reason.UNKNOWN_TYPE)
            return
        ack = lambda: self._send(Ack, t_s, cmd_seq=cmd.seq, cmd_type=t)  # noqa: E731
        if t == FrameType.PING:
            ack()
        elif t == FrameType.GET_INFO:
            self._send(Info, t_s, fw_version=FW_VERSION, protocol=self.protocol_version, board_id=BOARD_ID, channels=4,
                       rate_hz=int(round(self.rate_hz)), streaming=int(self.streaming),
                       cal_status=self.cal_status, offsets=tuple(self.cal_offsets),
                       scales=tuple(float(s) for s in self.cal_scales))
            ack()
        elif t == FrameType.GET_DIAG:
            self._diag(t_s)
            ack()
        elif t == FrameType.TARE:
            if not 1 <= cmd.n_samples <= 1024:
                self._nack(t_s, cmd.seq, t, Reason.OUT_OF_RANGE)
            elif self._tare is not None:
                self._nack(t_s, cmd.seq, t, Reason.BUSY)
            else:
                self._tare = {"sum": np.zeros(4), "n": 0, "target": cmd.n_samples, "cmd_seq": cmd.seq}
        elif t == FrameType.SET_SCALE:
            s = cmd.counts_per_n
            if cmd.channel > 3 or not math.isfinite(s) or not 1.0 <= abs(s) <= 1e7:
                self._nack(t_s, cmd.seq, t, Reason.OUT_OF_RANGE)
            else:
                self.cal_scales[cmd.channel] = s
                self.cal_status = CalStatus.UNSAVED
                ack()
        elif t == FrameType.SAVE_CAL:
            self.eeprom = {"offsets": list(self.cal_offsets), "scales": list(self.cal_scales)}
            self.cal_status = CalStatus.LOADED
            ack()
        elif t == FrameType.LOAD_CAL:
            if self.load_calibration():
                ack()
            else:
                self._nack(t_s, cmd.seq, t, Reason.CAL_INVALID)
        elif t == FrameType.START:
            rate = cmd.rate_hz or self.native_rate_hz
            if not RATE_MIN_HZ <= rate <= RATE_MAX_HZ:
                self._nack(t_s, cmd.seq, t, Reason.OUT_OF_RANGE)
            else:
                if not self.streaming or rate != self.rate_hz:
                    self._next_sample_s = t_s + 1.0 / rate
                self.rate_hz, self.streaming = float(rate), True
                ack()
        elif t == FrameType.STOP:
            self.streaming = False
            ack()
        elif t == FrameType.RESET_DIAG:
            self.reset_diagnostics()
            ack()
