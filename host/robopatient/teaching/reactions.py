"""How the patient reacts to pain: which level sound to play when, and the face's smoothing.

Levels (mild, moderate, severe by default): a level sounds when pain first rises through it;
it is then latched until pain falls `rearm_drop` below it; a new sound of the same or a lower
level waits `refractory_s` after the previous one (a level crossed meanwhile sounds when the
refractory time ends, if the pain is still above it), but a level above the last one sounded
plays at once: escalation is never held back (a patient whose pain doubles cries out). Several
levels crossed at once play the highest only, latching those below. A rebound plays the severe
sound at once, whatever the latches and the refractory time: it is the sign the trainee is testing.
"""

from __future__ import annotations

import math

import numpy as np

from robopatient.audio.bank import PAIN_LEVELS
from robopatient.teaching.abdomen import REGIONS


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
        self.last_level = -1  # index of the level last sounded

    def feed(self, t: np.ndarray, pain: np.ndarray) -> list[tuple[int, int]]:
        """(frame index, level index) of each level sound due in this block."""
        out: list[tuple[int, int]] = []
        if len(pain) == 0:
            return out
        rearm = self.thresholds - self.rearm_drop
        # Fast path (most frames): nothing above an unlatched level, nothing to re-arm.
        if not (pain.max() >= self.thresholds[~self.latched]).any() and not (pain.min() < rearm[self.latched]).any():
            return out
        # Frame by frame in plain Python: a few levels, and numpy's per-call cost would dominate.
        th, re, latched = self.thresholds.tolist(), rearm.tolist(), self.latched.tolist()
        levels = range(len(th) - 1, -1, -1)
        for i, (ti, p) in enumerate(zip(t.tolist(), pain.tolist())):
            latched = [lat and p >= r for lat, r in zip(latched, re)]
            top = next((k for k in levels if p >= th[k] and not latched[k]), -1)
            if top >= 0 and (ti - self.last_sound_t >= self.refractory_s or top > self.last_level):
                latched[: top + 1] = [True] * (top + 1)
                self.last_sound_t = ti
                self.last_level = top
                out.append((i, top))
        self.latched = np.array(latched, dtype=bool)
        return out

    def rebound(self, t: float) -> int:
        """A rebound: the severe level, sounded now."""
        return self.force(t, len(self.names) - 1)

    def force(self, t: float, level: int) -> int:
        """A sign the trainee is testing (a rebound, an inspiratory catch): `level` sounded now,
        whatever the latches and the refractory time; the levels up to it latch."""
        self.latched[: level + 1] = True
        self.last_sound_t = float(t)
        self.last_level = level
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


def due_sounds(levels: LevelTracker, t: np.ndarray, frames) -> list[tuple[int, int, str]]:
    """(frame index, level index, kind) of the sounds a block of PainFrames calls for, in order:
    level crossings, rebounds (which play the severe sound at once) and inspiratory catches."""
    due = [(i, lvl, "level") for i, lvl in levels.feed(t, frames.pain)]
    for i in frames.rebounds.tolist():
        due.append((i, levels.rebound(float(t[i])), "rebound"))
    for i in frames.catches:  # the catch of the breath (Murphy's sign): a short cry at once, moderate
        due.append((i, levels.force(float(t[i]), min(1, len(levels.names) - 1)), "catch"))
    due.sort()
    return due


def pain_event(model, frames, t: np.ndarray, cop: np.ndarray, i: int, level: str, kind: str) -> dict:
    """A pain event as the exam logs it: when, which level, where the hand was, where the pain
    was felt, and why (tenderness, referred, excess_force, rebound) with the sign it shows."""
    region, felt, term = int(frames.region[i]), int(frames.felt[i]), int(frames.term[i])
    cause = "rebound" if kind == "rebound" else (model.term_causes[term] if term >= 0 else None)
    sign = {"rebound": "rebound", "referred": "rovsing", "murphy": "murphy", "cough": "cough",  # referred: Rovsing's
            "percussion": "percussion", "guarding": "guarding"}.get(cause or "")
    x, y = (float(cop[i, 0]), float(cop[i, 1])) if np.isfinite(cop[i]).all() else (None, None)
    return {"t_s": round(float(t[i]), 4), "kind": kind, "level": level, "pain": round(float(frames.pain[i]), 2),
            "region": REGIONS[region] if region >= 0 else None, "felt_in": REGIONS[felt] if felt >= 0 else None,
            "cause": cause, "sign": sign, "x_mm": x, "y_mm": y}
