"""What a force source hands out: raw sample blocks in the source's units, link state and status.

A leaf module (numpy only): sources produce these types, the signal pipeline consumes `RawBlock`,
the session and the UI read `LinkState` and `SourceStatus`, and none of them needs to import
another layer for it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np


class Units(enum.Enum):
    COUNTS = "counts"
    VOLTS = "volts"
    NEWTONS = "newtons"


class LinkState(enum.Enum):
    CONNECTING = "connecting"
    CONNECTED = "connected"
    DISCONNECTED = "disconnected"  # lost; reconnecting with back-off
    CLOSED = "closed"


@dataclass
class RawBlock:
    seq: np.ndarray  # (n,) device sequence numbers (int64, -1 where the source has none)
    t_device_s: np.ndarray  # (n,) device clock, unwrapped, seconds
    t_host_s: np.ndarray  # (n,) host monotonic clock at arrival, seconds
    values: np.ndarray  # (n, 4) per cell, in the source's units
    status: np.ndarray  # (n, 4) uint8 per-cell status bits (protocol.Status)
    board_total_n: np.ndarray  # (n,) the board's own calibrated total, NaN where absent

    def __len__(self) -> int:
        return len(self.t_device_s)

    @staticmethod
    def concat(blocks: list[RawBlock]) -> RawBlock:
        return RawBlock(*(np.concatenate([getattr(b, f) for b in blocks]) for f in
                          ("seq", "t_device_s", "t_host_s", "values", "status", "board_total_n")))


@dataclass(frozen=True)
class LinkEvent:
    t_host_s: float
    state: LinkState
    message: str = ""
    gap_s: float = 0.0  # on reconnect: time without data


@dataclass
class SourceStatus:
    name: str
    state: LinkState = LinkState.CONNECTING
    configured_rate_hz: float = 0.0
    rate_hz: float = 0.0  # measured over the last second of data
    frames: int = 0
    seq_gaps: int = 0
    restarts: int = 0  # board reboots seen in the stream (sequence and clock restarted)
    crc_errors: int = 0
    framing_errors: int = 0
    bytes_discarded: int = 0
    reconnects: int = 0
    gaps_s: list[float] = field(default_factory=list)  # data gaps caused by link loss
    faults: list[bool] = field(default_factory=lambda: [False] * 4)  # per cell, latest sample
    saturated: list[bool] = field(default_factory=lambda: [False] * 4)
    message: str = ""  # last error, for the operator
    board_protocol: int | None = None  # set when the board speaks another protocol version
    info: dict | None = None  # board INFO fields (the last one with a usable calibration)
    calibration_refused: int = 0  # INFO frames whose calibration was nonsense (scale 0, nan)
    diag: dict | None = None  # latest board DIAG fields
