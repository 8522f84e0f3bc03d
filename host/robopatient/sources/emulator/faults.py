"""Wire faults injected between the emulated board and the host, counted, for soak runs.

`FaultyWire` wraps a byte transport (the in-process emulator's) and, frame by frame, drops a
sample frame or flips one of its bytes (so its CRC fails) with the given probabilities. It counts
what it did, so that a run can tell the frames its faults cost from frames lost anywhere else:
`lost outside the faults = decoder sequence gaps - dropped - corrupted`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from cobs import cobs

from robopatient.protocol import FrameType


@dataclass
class InjectedFaults:
    dropped: int = 0  # sample frames removed from the stream
    corrupted: int = 0  # sample frames with one byte flipped (the decoder's CRC check fails)


class FaultyWire:
    """A transport that damages sample frames on their way to the host."""

    def __init__(self, inner, p_drop: float = 0.0, p_corrupt: float = 0.0, seed: int = 0):
        self.inner = inner
        self.p_drop, self.p_corrupt = p_drop, p_corrupt
        self.rng = np.random.default_rng(seed)
        self.injected = InjectedFaults()
        self._tail = b""  # bytes of a frame not complete yet (faults act on whole frames)

    def open(self) -> None:
        self._tail = b""
        self.inner.open()

    def close(self) -> None:
        self.inner.close()

    def write(self, data: bytes) -> None:
        self.inner.write(data)

    def read(self, timeout: float) -> bytes:
        data = self._tail + self.inner.read(timeout)
        *packets, self._tail = data.split(b"\x00")
        if not packets:
            return b""
        out = []
        for packet in packets:
            if packet and _is_sample(packet):
                r = self.rng.random()
                if r < self.p_drop:
                    self.injected.dropped += 1
                    continue
                if r < self.p_drop + self.p_corrupt:
                    self.injected.corrupted += 1
                    packet = _flip(packet, int(self.rng.integers(1, len(packet))))
            out.append(packet)
        return b"\x00".join(out) + b"\x00"


def _is_sample(packet: bytes) -> bool:
    try:
        body = cobs.decode(packet)
    except cobs.DecodeError:
        return False
    return bool(body) and body[0] == FrameType.SAMPLE


def _flip(packet: bytes, i: int) -> bytes:
    """One byte changed, never to 0x00 (that would split the frame instead of corrupting it)."""
    b = packet[i] ^ 0x5A
    return packet[:i] + bytes([b or 0x01]) + packet[i + 1:]
