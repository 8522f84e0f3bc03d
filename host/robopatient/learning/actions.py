"""The action space: which pain-sound variant to play (amplitude factor x pitch factor).

Discrete (the study): the grid `amplitudes` x `pitches`, 16 actions; index = i_amp * n_pitch + i_pitch,
the same order as a participant file's `p_agree[force][amplitude][pitch]`.
Continuous: a 2-D box, pitch factor in `pitch_range` and amplitude in `amplitude_db_range` (dB);
agents work in normalised units u in [-1, 1]^2 (u[0] pitch, u[1] amplitude in dB, linear in dB
because the study's levels 1, 1/3, 1/9, 1/27 are equally spaced in dB).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robopatient.config import LearningConfig


def amplitude_to_db(amplitude: float) -> float:
    return 20.0 * math.log10(amplitude)


def db_to_amplitude(db: float) -> float:
    return 10.0 ** (db / 20.0)


@dataclass(frozen=True)
class ActionSpace:
    kind: str  # "discrete" | "continuous"
    amplitudes: tuple[float, ...]
    pitches: tuple[float, ...]
    pitch_range: tuple[float, float]
    amplitude_db_range: tuple[float, float]

    @property
    def n(self) -> int:
        """Number of discrete actions (also the grid used for heatmaps in continuous mode)."""
        return len(self.amplitudes) * len(self.pitches)

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.amplitudes), len(self.pitches)

    def split(self, index: int) -> tuple[int, int]:
        """Action index -> (amplitude level, pitch level)."""
        if not 0 <= index < self.n:
            raise ValueError(f"action index {index} outside 0..{self.n - 1}")
        return divmod(index, len(self.pitches))

    def values(self, index: int) -> tuple[float, float]:
        """Action index -> (amplitude factor, pitch factor)."""
        i_amp, i_pitch = self.split(index)
        return self.amplitudes[i_amp], self.pitches[i_pitch]

    def continuous_values(self, u: np.ndarray) -> tuple[float, float]:
        """Normalised u (clipped to [-1, 1]) -> (amplitude factor, pitch factor)."""
        u0, u1 = (float(v) for v in np.clip(np.asarray(u, dtype=float), -1.0, 1.0))
        p_lo, p_hi = self.pitch_range
        d_lo, d_hi = self.amplitude_db_range
        pitch = p_lo + (u0 + 1.0) * 0.5 * (p_hi - p_lo)
        db = d_lo + (u1 + 1.0) * 0.5 * (d_hi - d_lo)
        return db_to_amplitude(db), pitch

    def level_intervals(self) -> tuple[np.ndarray, np.ndarray]:
        """Per grid level, its cell [lo, hi) in normalised units: (amplitude [n_amp, 2], pitch
        [n_pitch, 2]), in level order. A cell reaches half-way to the neighbouring levels and
        the outer cells are open-ended; this turns continuous actions into grid cells (heatmaps)."""
        def intervals(levels: list[float], lo: float, hi: float) -> np.ndarray:
            u = 2.0 * (np.asarray(levels, float) - lo) / (hi - lo) - 1.0
            order = np.argsort(u)
            s = u[order]
            edges = np.concatenate([[-np.inf], (s[1:] + s[:-1]) / 2.0, [np.inf]])
            out = np.empty((len(u), 2))
            out[order] = np.stack([edges[:-1], edges[1:]], axis=1)
            return out
        return (intervals([amplitude_to_db(a) for a in self.amplitudes], *self.amplitude_db_range),
                intervals(list(self.pitches), *self.pitch_range))

    def cell_of(self, u: np.ndarray) -> int:
        """The discrete action whose grid cell holds the (clipped) continuous action u."""
        u0, u1 = np.clip(np.asarray(u, float), -1.0, 1.0)
        amp_iv, pitch_iv = self.level_intervals()
        i_amp = int(np.flatnonzero((amp_iv[:, 0] <= u1) & (u1 < amp_iv[:, 1]))[0])
        i_pitch = int(np.flatnonzero((pitch_iv[:, 0] <= u0) & (u0 < pitch_iv[:, 1]))[0])
        return i_amp * len(self.pitches) + i_pitch


def action_space(config: LearningConfig) -> ActionSpace:
    """The action space of `config` (checked: the grid and box are the loader's, robopatient.config)."""
    return ActionSpace(config.action_space, tuple(config.amplitudes), tuple(config.pitches),
                       (config.pitch_range[0], config.pitch_range[1]),
                       (config.amplitude_db_range[0], config.amplitude_db_range[1]))
