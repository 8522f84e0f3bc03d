"""The force trace of an exam cut into presses: what the examiner did, press by press.

A press begins when the force rises to `touch_min_n` and ends when it falls below it. Of each
press: its onset and release, its peak and the region under the hand at the peak, its rise rate
(from 20 % to 80 % of its peak, so a slow approach or a hesitation at the top does not decide
it), its band (light: peak up to `light_max_n`; deep: peak from `deep_min_n`; else
intermediate), how long it was held in that band over that region, the most pain it caused and
the most pain felt where the hand was (not referred elsewhere: that region is tender).
A region counts as examined in a band by a press of that band held there at least `dwell_s`:
the ramp of a deep press is not light palpation, and a dab is not an examination.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from robopatient.config import TeachingConfig
from robopatient.teaching.abdomen import REGIONS

MAX_GAP_S = 0.1  # a longer gap between frames (link lost) does not count as time in a region
BANDS = ("light", "intermediate", "deep")


def frame_durations(t: np.ndarray, t_before: float | None = None) -> np.ndarray:
    """Time each frame stands for (since the frame before it, `t_before` for the first; the
    very first frame counts 0), gaps capped at MAX_GAP_S."""
    if len(t) == 0:
        return np.empty(0)
    return np.minimum(np.diff(t, prepend=t[0] if t_before is None else t_before), MAX_GAP_S)


@dataclass(frozen=True)
class Press:
    t_s: float  # onset
    t_peak_s: float
    t_end_s: float  # release (the last frame at or above touch_min_n)
    region: str | None  # under the hand at the peak; None off the phantom
    peak_n: float
    rise_n_per_s: float
    hold_s: float  # in its band, over its region
    band: str  # light, intermediate, deep
    peak_pain: float
    pain_here: float  # the most pain felt in the region under the hand

    def examines(self, dwell_s: float) -> bool:
        return self.band != "intermediate" and self.region is not None and self.hold_s >= dwell_s - 1e-9

    def to_dict(self) -> dict[str, Any]:
        return {"t_s": round(self.t_s, 3), "t_end_s": round(self.t_end_s, 3), "region": self.region,
                "peak_n": round(self.peak_n, 2), "rise_n_per_s": round(self.rise_n_per_s, 1),
                "hold_s": round(self.hold_s, 3), "band": self.band, "peak_pain": round(self.peak_pain, 1),
                "pain_here": round(self.pain_here, 1)}


def band_of(peak_n: float, c: TeachingConfig) -> str:
    if peak_n <= c.light_max_n:
        return "light"
    return "deep" if peak_n >= c.deep_min_n else "intermediate"


def _crossing(t: np.ndarray, f: np.ndarray, level: float) -> float:
    """Time at which the rising trace first reaches `level`, linearly interpolated."""
    i = int(np.argmax(f >= level))
    if i == 0:
        return float(t[0])
    f0, f1 = f[i - 1], f[i]
    return float(t[i - 1] + (t[i] - t[i - 1]) * (level - f0) / (f1 - f0))


def rise_rate(t: np.ndarray, f: np.ndarray) -> float:
    """N/s from 20 % to 80 % of the peak of one press's rising part (t, f up to its peak)."""
    peak = float(f.max())
    dt = _crossing(t, f, 0.8 * peak) - _crossing(t, f, 0.2 * peak)
    step = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    return 0.6 * peak / max(dt, step, 1e-3)  # one frame at least: a jump between two frames


def segment(t: np.ndarray, force: np.ndarray, region: np.ndarray, pain: np.ndarray,
            config: TeachingConfig, felt: np.ndarray | None = None) -> list[Press]:
    """The presses of a trace (frames since the exam began); `felt`: where each frame's pain is
    felt (index into REGIONS), None: under the hand."""
    c = config
    here = pain if felt is None else np.where(felt == region, pain, 0.0)
    on = force >= c.touch_min_n
    if not on.any():
        return []
    edges = np.diff(on.astype(np.int8), prepend=0, append=0)
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)  # [start, end)
    dt = frame_durations(t)
    out = []
    for a, b in zip(starts.tolist(), ends.tolist()):
        f = force[a:b]
        k = int(np.argmax(f))
        peak = float(f[k])
        band = band_of(peak, c)
        r = int(region[a + k])
        lo, hi = {"light": (c.touch_min_n, np.inf), "deep": (c.deep_min_n, np.inf),
                  "intermediate": (c.light_max_n, np.inf)}[band]
        held = (f >= lo) & (f <= hi) & (region[a:b] == r)
        # Time over the region in the band, the first frame of the press counting nothing.
        hold = float(dt[a + 1:b][held[1:]].sum())
        # The rise: from the frame before the onset (force below touch) to the peak.
        a0 = max(a - 1, 0)
        out.append(Press(float(t[a]), float(t[a + k]), float(t[b - 1]), REGIONS[r] if r >= 0 else None, peak,
                         rise_rate(t[a0:a + k + 1], force[a0:a + k + 1]), hold, band, float(pain[a:b].max()),
                         float(here[a:b].max())))
    return out


def examined(presses: list[Press], band: str, dwell_s: float) -> dict[str, float]:
    """Region -> onset of the first press that examined it in `band`."""
    out: dict[str, float] = {}
    for p in presses:
        if p.band == band and p.examines(dwell_s) and p.region not in out:
            out[p.region] = p.t_s  # type: ignore[index]  # examines() means a region
    return out
