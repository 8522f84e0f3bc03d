"""Protocol cues: short sine beeps the session plays (start of palpation, breaks).

Each cue is a list of (frequency Hz, duration s) tones separated by `GAP_S`; every tone has a
raised-cosine attack and release (no click) and the cue's peak is `CUE_PEAK` (-12 dBFS), low
enough that a cue over the loudest voice (peaks <= -6 dBFS) does not reach full scale.
"""

from __future__ import annotations

import numpy as np

CUE_PEAK = 0.25
GAP_S = 0.08
RAMP_S = 0.01

# name -> tones. Rising = "go", falling = "stop": the usual convention for audio prompts.
CUES: dict[str, tuple[tuple[float, float], ...]] = {
    "palpation_start": ((880.0, 0.15),),
    "break_start": ((880.0, 0.2), (660.0, 0.2), (440.0, 0.3)),
    "break_end": ((440.0, 0.15), (660.0, 0.15), (880.0, 0.25)),
    "voice_break_start": ((660.0, 0.25), (440.0, 0.25), (660.0, 0.25), (440.0, 0.4)),
    "session_end": ((880.0, 0.15), (660.0, 0.15), (440.0, 0.15), (330.0, 0.5)),
}


def tone(freq: float, duration_s: float, rate: float) -> np.ndarray:
    n = int(round(duration_s * rate))
    t = np.arange(n) / rate
    env = np.ones(n)
    r = min(n // 2, int(RAMP_S * rate))
    ramp = 0.5 - 0.5 * np.cos(np.pi * (np.arange(r) + 1) / (r + 1))
    env[:r] = ramp
    env[n - r:] = ramp[::-1]
    return np.sin(2 * np.pi * freq * t) * env


def render_cue(name: str, rate: float) -> np.ndarray:
    """The cue as float32 at `rate`; KeyError names the known cues."""
    if name not in CUES:
        raise KeyError(f"unknown cue {name!r}; cues: {', '.join(CUES)}")
    gap = np.zeros(int(round(GAP_S * rate)))
    parts: list[np.ndarray] = []
    for i, (freq, dur) in enumerate(CUES[name]):
        if i:
            parts.append(gap)
        parts.append(tone(freq, dur, rate))
    return (np.concatenate(parts) * CUE_PEAK).astype(np.float32)


def render_cues(rate: float) -> dict[str, np.ndarray]:
    return {name: render_cue(name, rate) for name in CUES}
