"""Pain intensity -> facial action units (FACS), and force -> intensity. Pure, no Qt.

The Prkachin-Solomon pain expression is a fixed set of action units (AU): brow lowering (AU4),
cheek raise and lid tightening (AU6/7), nose wrinkle and upper-lip raise (AU9/10) and eye
closure (AU43); a strong pain face also opens and stretches the mouth (AU20, AU25-27). They do
not all start together: the brow goes first, eye closure and the open mouth only at high pain.
Each unit's strength (0..1) is a smooth ramp of the intensity between its onset and saturation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ActionUnits:
    brow_lower: float = 0.0  # AU4: brows down and drawn together, vertical furrows
    cheek_raise: float = 0.0  # AU6/7: cheeks up, lower lids raised and tightened
    nose_wrinkle: float = 0.0  # AU9/10: nose wrinkle, upper lip raised, deep nasolabial folds
    eye_closure: float = 0.0  # AU43: upper lids down
    mouth_open: float = 0.0  # AU25/26/27: lips part, jaw drops
    lip_stretch: float = 0.0  # AU20: mouth corners pulled sideways


# (onset, saturation) in intensity units 0..100, per unit.
AU_RAMPS: dict[str, tuple[float, float]] = {
    "brow_lower": (3.0, 55.0),
    "cheek_raise": (12.0, 70.0),
    "nose_wrinkle": (25.0, 85.0),
    "eye_closure": (45.0, 100.0),
    "mouth_open": (40.0, 100.0),
    "lip_stretch": (20.0, 90.0),
}


def smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def action_units(intensity: float) -> ActionUnits:
    """The action-unit strengths of the pain face at `intensity` (0..100, clamped)."""
    i = min(max(float(intensity), 0.0), 100.0)
    return ActionUnits(**{name: smoothstep((i - lo) / (hi - lo)) for name, (lo, hi) in AU_RAMPS.items()})


def intensity_from_force(force_n: float, per_n: float = 5.0, max_intensity: float = 100.0) -> float:
    """PI = per_n x F, clamped to 0..max (the study: 5 x F, so 20 N is full pain)."""
    if not math.isfinite(force_n):
        return 0.0
    return min(max(per_n * force_n, 0.0), float(max_intensity))


def follow(current: float, target: float, dt_s: float, tau_s: float) -> float:
    """One display-rate step of a first-order follower: smooth, never overshoots, exact for tau 0."""
    if tau_s <= 0 or dt_s <= 0:
        return target if tau_s <= 0 else current
    return target + (current - target) * math.exp(-dt_s / tau_s)


def frame_index(intensity: float, n_frames: int, max_intensity: float = 100.0) -> int:
    """Which of n_frames (0 = neutral .. n-1 = full pain) shows `intensity`."""
    if n_frames <= 1:
        return 0
    x = min(max(intensity / max_intensity, 0.0), 1.0)
    return int(round(x * (n_frames - 1)))
