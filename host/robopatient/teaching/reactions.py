"""How the patient reacts to pain: which level sound to play when, and the face's smoothing.

Levels (mild, moderate, severe by default): a level sounds when pain first rises through it;
it is then latched until pain falls `rearm_drop` below it; a new sound waits `refractory_s`
after the previous one (a level crossed meanwhile sounds when the refractory time ends, if the
pain is still above it). Several levels crossed at once play the highest only, latching those
below. A rebound plays the severe sound at once, whatever the latches and the refractory time:
it is the sign the trainee is testing.
"""

from __future__ import annotations

import math

import numpy as np

from robopatient.audio.bank import PAIN_LEVELS


class LevelTracker:
    def __init__(self, thresholds, rearm_drop: float = 10.0, refractory_s: float = 1.0,
                 names: tuple[str, ...] = PAIN_LEVELS):
        self.thresholds = np.asarray(thresholds, dtype=float)
        if len(self.thresholds) != len(names) or np.any(np.diff(self.thresholds) <= 0):
            raise ValueError(f"teaching.levels: {len(names)} increasing pain values ({', '.join(names)}), "
                             f"got {list(thresholds)}")
        self.names = names
        self.rearm_drop = rearm_drop
        self.refractory_s = refractory_s
        self.latched = np.zeros(len(names), dtype=bool)
        self.last_sound_t = -math.inf

    def feed(self, t: np.ndarray, pain: np.ndarray) -> list[tuple[int, int]]:
        """(frame index, level index) of each level sound due in this block."""
        out: list[tuple[int, int]] = []
        if len(pain) == 0:
            return out
        rearm = self.thresholds - self.rearm_drop
        # Fast path (most frames): nothing above an unlatched level, nothing to re-arm.
        if not (pain.max() >= self.thresholds[~self.latched]).any() and not (pain.min() < rearm[self.latched]).any():
            return out
        for i in range(len(pain)):
            p = pain[i]
            self.latched &= ~(p < rearm)
            due = np.flatnonzero((p >= self.thresholds) & ~self.latched)
            if len(due) and t[i] - self.last_sound_t >= self.refractory_s:
                top = int(due[-1])
                self.latched[: top + 1] = True
                self.last_sound_t = float(t[i])
                out.append((i, top))
        return out

    def rebound(self, t: float) -> int:
        """A rebound: the severe level, sounded now."""
        return self.force(t, len(self.names) - 1)

    def force(self, t: float, level: int) -> int:
        """A sign the trainee is testing (a rebound, an inspiratory catch): `level` sounded now,
        whatever the latches and the refractory time; the levels up to it latch."""
        self.latched[: level + 1] = True
        self.last_sound_t = float(t)
        return level


class Follower:
    """First-order follower over irregular frame times: the face's smoothing of pain
    (time constant `face.smoothing_s`, as in the study mode's face)."""

    def __init__(self, tau_s: float):
        self.tau_s = tau_s
        self.value = 0.0
        self._t: float | None = None

    def feed(self, t: np.ndarray, x: np.ndarray) -> float:
        for ti, xi in zip(t.tolist(), x.tolist()):
            dt = 0.0 if self._t is None else max(ti - self._t, 0.0)
            a = 1.0 if self.tau_s <= 0 else 1.0 - math.exp(-dt / self.tau_s)
            self.value += a * (xi - self.value)
            self._t = ti
        return self.value
