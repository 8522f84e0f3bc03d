"""Streaming decoder: byte chunks of any size in, frames and counters out. Never raises.

Every byte fed ends up in exactly one of: a good frame (`bytes_ok`, including its delimiter),
a discarded run (`bytes_discarded`: bad frames, garbage, empty frames), or the pending buffer
(`bytes_pending`, the start of a frame still arriving). So
`bytes_total == bytes_ok + bytes_discarded + bytes_pending` at any moment.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from robopatient.protocol.frames import ERROR_KINDS, MAX_FRAME, Frame, FrameError, decode

# A run longer than this without a delimiter cannot be a frame: drop it so garbage
# (wrong baud rate, a device that is not ours) cannot grow the buffer without bound.
MAX_PENDING = 2 * (MAX_FRAME + 2)


@dataclass
class StreamStats:
    frames: int = 0
    crc_errors: int = 0
    framing_errors: int = 0  # cobs, short, version, type, length, overlong runs
    seq_gaps: int = 0  # frames missing according to the sequence numbers
    restarts: int = 0  # sequence went backwards: the board rebooted (not counted as gaps)
    bytes_total: int = 0
    bytes_ok: int = 0
    bytes_discarded: int = 0
    peer_version: int | None = None  # protocol version of the last frame refused for its version
    errors_by_kind: dict[str, int] = field(default_factory=lambda: {k: 0 for k in ERROR_KINDS + ("overlong",)})


class StreamDecoder:
    """Feed bytes with `feed(chunk)`; it returns the complete good frames in order."""

    def __init__(self) -> None:
        self.stats = StreamStats()
        self._buf = bytearray()
        self._last_seq: int | None = None
        self._syncing = False

    @property
    def bytes_pending(self) -> int:
        return len(self._buf)

    def reset_sequence(self) -> None:
        """Forget the last sequence number (after a reconnect the gap is reported by the source)."""
        self._last_seq = None

    def resync(self) -> None:
        """After opening a port on a board that is already streaming, the first packet may be the
        tail of a frame: if it does not decode, drop it without counting an error."""
        self._syncing = True

    def feed(self, chunk: bytes) -> list[Frame]:
        stats = self.stats
        stats.bytes_total += len(chunk)
        buf = self._buf
        buf += chunk
        if b"\x00" not in chunk:
            if len(buf) > MAX_PENDING:
                self._discard(len(buf), "overlong")
                buf.clear()
            return []
        *packets, rest = bytes(buf).split(b"\x00")
        buf[:] = rest
        frames: list[Frame] = []
        for packet in packets:
            if not packet:  # idle delimiter (the board sends one at boot to sync)
                stats.bytes_discarded += 1
                continue
            syncing, self._syncing = self._syncing, False
            try:
                frame = decode(packet)
            except FrameError as exc:
                if exc.kind == "version":
                    stats.peer_version = exc.version
                if syncing:  # the tail of a frame sent before we opened the port: not an error
                    stats.bytes_discarded += len(packet) + 1
                else:
                    self._discard(len(packet) + 1, exc.kind)
                continue
            stats.frames += 1
            stats.bytes_ok += len(packet) + 1
            if self._last_seq is not None:
                gap = (frame.seq - self._last_seq - 1) & 0xFFFF
                if gap >= 0x8000:  # half the range backwards: a reboot, not 30 000 lost frames
                    stats.restarts += 1
                else:
                    stats.seq_gaps += gap
            self._last_seq = frame.seq
            frames.append(frame)
        if len(buf) > MAX_PENDING:
            self._discard(len(buf), "overlong")
            buf.clear()
        return frames

    def _discard(self, n: int, kind: str) -> None:
        stats = self.stats
        stats.bytes_discarded += n
        stats.errors_by_kind[kind] += 1
        if kind == "crc":
            stats.crc_errors += 1
        else:
            stats.framing_errors += 1
