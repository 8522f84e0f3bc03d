"""Frame codec for the board protocol, version 2 (firmware/PROTOCOL.md is the specification).

A frame before framing: header (type u8, version u8, seq u16, t_us u32), payload, CRC-16/CCITT-FALSE
(LE) over header and payload. On the wire each frame is COBS-encoded and followed by one 0x00.
Every layout lives in one table, `_LAYOUTS`, so the encoder and decoder cannot disagree.
"""

from __future__ import annotations

import binascii
import dataclasses
import enum
import struct
from dataclasses import dataclass
from typing import Any, ClassVar

from cobs import cobs  # maintained C implementation of COBS

PROTOCOL_VERSION = 2
HEADER = struct.Struct("<BBHI")
CRC = struct.Struct("<H")
MAX_FRAME = 254  # decoded bytes; every frame fits one COBS block
INT24_MIN, INT24_MAX = -(1 << 23), (1 << 23) - 1
RATE_MIN_HZ, RATE_MAX_HZ = 10, 1000


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor."""
    return binascii.crc_hqx(data, 0xFFFF)


class FrameType(enum.IntEnum):
    SAMPLE = 0x01
    DIAG = 0x02
    INFO = 0x03
    ACK = 0x04
    NACK = 0x05
    PING = 0x10
    GET_INFO = 0x11
    TARE = 0x12
    SET_SCALE = 0x13
    SAVE_CAL = 0x14
    LOAD_CAL = 0x15
    START = 0x16
    STOP = 0x17
    RESET_DIAG = 0x18
    GET_DIAG = 0x19


class Reason(enum.IntEnum):
    """Why a command was refused (NACK)."""

    UNKNOWN_TYPE = 0x01
    BAD_LENGTH = 0x02
    OUT_OF_RANGE = 0x03
    BUSY = 0x04
    BAD_VERSION = 0x05
    BAD_CRC = 0x06
    BAD_FRAMING = 0x07
    EEPROM_FAIL = 0x08
    CAL_INVALID = 0x09


class Status(enum.IntFlag):
    """Per-channel status bits; channel i uses bits 4i..4i+3 of the sample's status word."""

    NOT_READY = 0x1  # chip had no new conversion: count repeats the last one
    SATURATED = 0x2  # count at the 24-bit limit
    FAULT = 0x4  # chip not ready past the timeout (unplugged, unpowered)
    DESYNC = 0x8  # DOUT low during the gain pulses: the chip was out of step, the count is suspect


class CalStatus(enum.IntEnum):
    LOADED = 0  # calibration read from EEPROM, CRC good
    BLANK = 1  # EEPROM blank: defaults in use
    CORRUPT = 2  # layout version or CRC wrong: defaults in use
    UNSAVED = 3  # changed since the last save


class FrameError(ValueError):
    """One undecodable frame. `kind` is one of ERROR_KINDS.

    When the CRC was good (kinds version, type, length) the header can be trusted, and
    `ftype` and `seq` carry it so a board can address its NACK; `version` is the sender's
    protocol version for kind version (an old or newer board).
    """

    def __init__(self, kind: str, message: str, ftype: int | None = None, seq: int | None = None,
                 version: int | None = None):
        self.kind, self.ftype, self.seq, self.version = kind, ftype, seq, version
        super().__init__(f"{kind}: {message}")


ERROR_KINDS = ("cobs", "short", "crc", "version", "type", "length")


def pack_status(per_channel: list[int] | tuple[int, ...]) -> int:
    word = 0
    for i, s in enumerate(per_channel):
        word |= (int(s) & 0xF) << (4 * i)
    return word


# --------------------------------------------------------------------------- frame classes


@dataclass(frozen=True, slots=True)
class Frame:
    seq: int = 0
    t_us: int = 0
    TYPE: ClassVar[FrameType]


@dataclass(frozen=True, slots=True)
class Sample(Frame):
    counts: tuple[int, int, int, int] = (0, 0, 0, 0)  # raw signed 24-bit HX711 counts
    status: int = 0  # 4 bits per channel, see Status
    total_mn: int = 0  # board-calibrated total, milli-newtons
    TYPE: ClassVar[FrameType] = FrameType.SAMPLE


@dataclass(frozen=True, slots=True)
class Diag(Frame):
    rate_dhz: tuple[int, int, int, int] = (0, 0, 0, 0)  # measured samples/s per chip, 0.1 Hz
    good: tuple[int, int, int, int] = (0, 0, 0, 0)
    saturated: tuple[int, int, int, int] = (0, 0, 0, 0)
    fault: tuple[int, int, int, int] = (0, 0, 0, 0)
    frames_sent: int = 0
    uart_overruns: int = 0
    rx_errors: int = 0  # command frames dropped for bad CRC / framing
    worst_loop_us: int = 0
    uptime_s: int = 0
    reset_cause: int = 0  # MCUSR bits: 1 power-on, 2 external, 4 brown-out, 8 watchdog
    desync: tuple[int, int, int, int] = (0, 0, 0, 0)  # reads with DOUT low in the gain pulses, per chip
    TYPE: ClassVar[FrameType] = FrameType.DIAG


@dataclass(frozen=True, slots=True)
class Info(Frame):
    fw_version: tuple[int, int, int] = (0, 0, 0)
    protocol: int = PROTOCOL_VERSION
    board_id: int = 0
    channels: int = 4
    rate_hz: int = 80
    streaming: int = 0
    cal_status: int = CalStatus.BLANK
    offsets: tuple[int, int, int, int] = (0, 0, 0, 0)  # tare offsets, counts
    scales: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)  # counts per newton
    TYPE: ClassVar[FrameType] = FrameType.INFO


@dataclass(frozen=True, slots=True)
class Ack(Frame):
    cmd_seq: int = 0
    cmd_type: int = 0
    TYPE: ClassVar[FrameType] = FrameType.ACK


@dataclass(frozen=True, slots=True)
class Nack(Frame):
    cmd_seq: int = 0
    cmd_type: int = 0
    reason: int = 0
    TYPE: ClassVar[FrameType] = FrameType.NACK


@dataclass(frozen=True, slots=True)
class Ping(Frame):
    TYPE: ClassVar[FrameType] = FrameType.PING


@dataclass(frozen=True, slots=True)
class GetInfo(Frame):
    TYPE: ClassVar[FrameType] = FrameType.GET_INFO


@dataclass(frozen=True, slots=True)
class Tare(Frame):
    n_samples: int = 160  # 2 s at 80 Hz, the reference tare
    TYPE: ClassVar[FrameType] = FrameType.TARE


@dataclass(frozen=True, slots=True)
class SetScale(Frame):
    channel: int = 0
    counts_per_n: float = 1.0
    TYPE: ClassVar[FrameType] = FrameType.SET_SCALE


@dataclass(frozen=True, slots=True)
class SaveCal(Frame):
    TYPE: ClassVar[FrameType] = FrameType.SAVE_CAL


@dataclass(frozen=True, slots=True)
class LoadCal(Frame):
    TYPE: ClassVar[FrameType] = FrameType.LOAD_CAL


@dataclass(frozen=True, slots=True)
class Start(Frame):
    rate_hz: int = 0  # 0: the board's native rate
    TYPE: ClassVar[FrameType] = FrameType.START


@dataclass(frozen=True, slots=True)
class Stop(Frame):
    TYPE: ClassVar[FrameType] = FrameType.STOP


@dataclass(frozen=True, slots=True)
class ResetDiag(Frame):
    TYPE: ClassVar[FrameType] = FrameType.RESET_DIAG


@dataclass(frozen=True, slots=True)
class GetDiag(Frame):
    TYPE: ClassVar[FrameType] = FrameType.GET_DIAG


# --------------------------------------------------------------------------- payload layouts

# type -> (class, struct of the payload, field names in struct order; a tuple field takes
# as many struct slots as it has elements). Int24 counts are packed by hand: struct has no i24.
_LAYOUTS: dict[FrameType, tuple[type[Frame], struct.Struct, tuple[tuple[str, int], ...]]] = {
    FrameType.SAMPLE: (Sample, struct.Struct("<12sHi"), (("counts", 0), ("status", 1), ("total_mn", 1))),
    FrameType.DIAG: (Diag, struct.Struct("<4H4I4I4IIHHHIB4I"),
                     (("rate_dhz", 4), ("good", 4), ("saturated", 4), ("fault", 4), ("frames_sent", 1),
                      ("uart_overruns", 1), ("rx_errors", 1), ("worst_loop_us", 1), ("uptime_s", 1),
                      ("reset_cause", 1), ("desync", 4))),
    FrameType.INFO: (Info, struct.Struct("<3BBIBHBB4i4f"),
                     (("fw_version", 3), ("protocol", 1), ("board_id", 1), ("channels", 1),
                      ("rate_hz", 1), ("streaming", 1), ("cal_status", 1), ("offsets", 4),
                      ("scales", 4))),
    FrameType.ACK: (Ack, struct.Struct("<HB"), (("cmd_seq", 1), ("cmd_type", 1))),
    FrameType.NACK: (Nack, struct.Struct("<HBB"), (("cmd_seq", 1), ("cmd_type", 1), ("reason", 1))),
    FrameType.PING: (Ping, struct.Struct("<"), ()),
    FrameType.GET_INFO: (GetInfo, struct.Struct("<"), ()),
    FrameType.TARE: (Tare, struct.Struct("<H"), (("n_samples", 1),)),
    FrameType.SET_SCALE: (SetScale, struct.Struct("<Bf"), (("channel", 1), ("counts_per_n", 1))),
    FrameType.SAVE_CAL: (SaveCal, struct.Struct("<"), ()),
    FrameType.LOAD_CAL: (LoadCal, struct.Struct("<"), ()),
    FrameType.START: (Start, struct.Struct("<H"), (("rate_hz", 1),)),
    FrameType.STOP: (Stop, struct.Struct("<"), ()),
    FrameType.RESET_DIAG: (ResetDiag, struct.Struct("<"), ()),
    FrameType.GET_DIAG: (GetDiag, struct.Struct("<"), ()),
}
COMMAND_TYPES = frozenset(t for t in FrameType if t >= 0x10)


def _pack_i24(counts: tuple[int, ...]) -> bytes:
    out = bytearray()
    for c in counts:
        if not INT24_MIN <= c <= INT24_MAX:
            raise ValueError(f"count {c} outside the signed 24-bit range")
        out += (c & 0xFFFFFF).to_bytes(3, "little")
    return bytes(out)


def _unpack_i24(raw: bytes) -> tuple[int, int, int, int]:
    return tuple(int.from_bytes(raw[i:i + 3], "little", signed=True) for i in range(0, 12, 3))  # type: ignore[return-value]


def payload_bytes(frame: Frame) -> bytes:
    _, layout, fields = _LAYOUTS[frame.TYPE]
    values: list = []
    for name, width in fields:
        v = getattr(frame, name)
        if name == "counts":
            values.append(_pack_i24(v))
        elif width == 1:
            values.append(v)
        else:
            values.extend(v)
    return layout.pack(*values)


def frame_bytes(frame: Frame, version: int = PROTOCOL_VERSION) -> bytes:
    """The decoded frame (header, payload, CRC), before COBS. `version`: another protocol
    version only to play a board with other firmware (the emulator)."""
    body = HEADER.pack(frame.TYPE, version, frame.seq & 0xFFFF, frame.t_us & 0xFFFFFFFF)
    body += payload_bytes(frame)
    return body + CRC.pack(crc16(body))


def encode(frame: Frame, version: int = PROTOCOL_VERSION) -> bytes:
    """Wire bytes of one frame: COBS(frame) followed by the 0x00 delimiter."""
    return cobs.encode(frame_bytes(frame, version)) + b"\x00"


def decode_body(body: bytes, expected_version: int = PROTOCOL_VERSION) -> Frame:
    """Parse a COBS-decoded frame; raise FrameError(kind) if it is malformed."""
    if len(body) < HEADER.size + CRC.size:
        raise FrameError("short", f"{len(body)} bytes, a frame has at least {HEADER.size + CRC.size}")
    (crc,) = CRC.unpack_from(body, len(body) - CRC.size)
    if crc16(body[:-CRC.size]) != crc:
        raise FrameError("crc", "CRC-16 mismatch")
    ftype, version, seq, t_us = HEADER.unpack_from(body)
    if version != expected_version:
        raise FrameError("version", f"protocol version {version}, expected {expected_version}", ftype, seq,
                         version)
    try:
        cls, layout, fields = _LAYOUTS[FrameType(ftype)]
    except ValueError:
        raise FrameError("type", f"unknown frame type 0x{ftype:02x}", ftype, seq) from None
    payload = body[HEADER.size:-CRC.size]
    if len(payload) != layout.size:
        raise FrameError("length", f"{cls.__name__} payload is {layout.size} bytes, got {len(payload)}",
                         ftype, seq)
    raw = layout.unpack(payload)
    kwargs: dict = {}
    i = 0
    for name, width in fields:
        if name == "counts":
            kwargs[name] = _unpack_i24(raw[i])
            i += 1
        elif width == 1:
            kwargs[name] = raw[i]
            i += 1
        else:
            kwargs[name] = tuple(raw[i:i + width])
            i += width
    return cls(seq=seq, t_us=t_us, **kwargs)


def decode(packet: bytes, expected_version: int = PROTOCOL_VERSION) -> Frame:
    """Decode one COBS packet (without its 0x00 delimiter); raise FrameError if malformed."""
    if len(packet) > MAX_FRAME + 2:
        raise FrameError("cobs", f"{len(packet)} bytes between delimiters, at most {MAX_FRAME + 2}")
    try:
        body = cobs.decode(packet)
    except cobs.DecodeError as exc:
        raise FrameError("cobs", str(exc)) from None
    return decode_body(body, expected_version)


def fields_of(frame: Frame) -> dict:
    """Plain field values (for JSON, logs and the golden vectors)."""
    out = {"type": frame.TYPE.name, "seq": frame.seq, "t_us": frame.t_us}
    for f in dataclasses.fields(frame):
        if f.name not in out:
            v = getattr(frame, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
    return out


def frame_from_fields(values: dict) -> Frame:
    cls = _LAYOUTS[FrameType[values["type"]]][0]
    kwargs: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items() if k != "type"}
    return cls(**kwargs)
