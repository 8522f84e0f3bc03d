"""The callback's mixer: a few fixed playback slots summed into the output block.

Runs inside the audio callback, so it only indexes, slices and adds into buffers made at
construction (it never renders, resamples or allocates a block). Two buses: voices and cues.
Starting a sound with ``cut=True`` fades out the bus's sounding slots over `fade_frames` (a
raised-cosine ramp, so no click) while the new sound starts at once. When every slot is busy,
the slot closest to its end is dropped to make room (only under a burst of triggers).

Mixing never clips: sources leave headroom (voices peak <= -6 dBFS, cues <= -12 dBFS), and a
memoryless soft knee above `KNEE` maps any overlap peak into +-`CEILING` instead of clipping it.
"""

from __future__ import annotations

import numpy as np

VOICE = 0
CUE = 1
KNEE = 0.9
CEILING = 0.99  # the knee's asymptote: float32 rounding can never reach full scale


def soft_knee(x: np.ndarray, knee: float = KNEE, ceiling: float = CEILING) -> np.ndarray:
    """In place: identity up to `knee`, then knee + (ceiling - knee) * tanh(...) (slope 1 at
    the knee, never beyond `ceiling`). Returns x."""
    over = np.abs(x) > knee
    if over.any():
        v = x[over]
        room = ceiling - knee
        x[over] = np.sign(v) * (knee + room * np.tanh((np.abs(v) - knee) / room))
    return x


class Mixer:
    def __init__(self, fade_frames: int, slots: int = 8, max_frames: int = 8192) -> None:
        self.fade_frames = max(1, int(fade_frames))
        n = self.fade_frames
        # Fade-out gains 1 -> 0, excluding both end points.
        self._ramp = (0.5 + 0.5 * np.cos(np.pi * (np.arange(n) + 1) / (n + 1))).astype(np.float32)
        self._src: list[np.ndarray | None] = [None] * slots
        self._pos = [0] * slots
        self._bus = [VOICE] * slots
        self._fade = [0] * slots  # frames of fade-out left; 0 = not fading
        self._tmp = np.zeros(max_frames, np.float32)

    def active(self, bus: int | None = None) -> int:
        """Number of sounding slots (on `bus`, or all)."""
        return sum(1 for s, b in zip(self._src, self._bus) if s is not None and (bus is None or b == bus))

    def fade_out(self, bus: int | None = None) -> None:
        """Start the fade-out of every sounding slot on `bus` (None: all buses)."""
        for i, src in enumerate(self._src):
            if src is not None and self._fade[i] == 0 and (bus is None or self._bus[i] == bus):
                self._fade[i] = self.fade_frames

    def start(self, src: np.ndarray, bus: int, cut: bool) -> int:
        """Start `src` (float32, mono) at the next rendered frame; returns its slot."""
        if cut:
            self.fade_out(bus)
        slot = self._free_slot()
        self._src[slot] = src
        self._pos[slot] = 0
        self._bus[slot] = bus
        self._fade[slot] = 0
        return slot

    def _free_slot(self) -> int:
        best, best_left = 0, None
        for i, src in enumerate(self._src):
            if src is None:
                return i
            left = self._fade[i] if self._fade[i] else len(src) - self._pos[i]
            if best_left is None or left < best_left:
                best, best_left = i, left
        return best

    def render(self, out: np.ndarray) -> None:
        """Fill `out` (float32, 1-D) with the next len(out) frames of the mix."""
        frames = len(out)
        if frames > len(self._tmp):  # a host API asked for a bigger block than planned
            self._tmp = np.zeros(frames, np.float32)
        out.fill(0.0)
        tmp = self._tmp
        for i, src in enumerate(self._src):
            if src is None:
                continue
            pos = self._pos[i]
            n = min(frames, len(src) - pos)
            fade = self._fade[i]
            if fade:
                n = min(n, fade)
                k0 = self.fade_frames - fade
                np.multiply(src[pos:pos + n], self._ramp[k0:k0 + n], out=tmp[:n])
                out[:n] += tmp[:n]
                self._fade[i] = fade - n
                done = self._fade[i] == 0
            else:
                out[:n] += src[pos:pos + n]
                done = False
            self._pos[i] = pos + n
            if done or self._pos[i] >= len(src):
                self._src[i] = None
                self._fade[i] = 0
        peak = np.abs(out, out=tmp[:frames]).max() if frames else 0.0
        if peak > KNEE:
            soft_knee(out)
