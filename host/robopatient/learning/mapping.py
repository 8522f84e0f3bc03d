"""The learned force-to-sound mapping: per target force the sound the agent would play now.

`MappingRow` is what `Agent.learned_mapping(forces)` returns; `format_mapping` prints it as
the table shown when the stop rule is met; `heatmap_data` packs `Agent.policy_table(forces)`
(probabilities over amplitude x pitch per force) as plain data for a plot or a JSON log.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class MappingRow:
    force_n: float
    action: int | None  # index into the discrete grid (the grid cell for continuous actions)
    amplitude: float  # linear factor
    pitch: float  # factor
    probability: float  # how likely the agent's policy is to play this grid cell now
    p_agree_est: float  # the agent's own estimate of P(Agree) for it (see Agent docs)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def format_mapping(rows: list[MappingRow]) -> str:
    lines = [f"{'force N':>8} {'action':>6} {'amp':>7} {'amp dB':>7} {'pitch':>6} {'P(play)':>8} {'P(Agree)':>9}"]
    for r in rows:
        action = "-" if r.action is None else str(r.action)
        lines.append(f"{r.force_n:8.1f} {action:>6} {r.amplitude:7.4f} {20 * np.log10(r.amplitude):7.1f} "
                     f"{r.pitch:6.2f} {r.probability:8.2f} {r.p_agree_est:9.2f}")
    return "\n".join(lines)


def heatmap_data(table: np.ndarray, forces: list[float], amplitudes: tuple[float, ...],
                 pitches: tuple[float, ...]) -> dict[str, Any]:
    """Plain data: `probabilities[force][amplitude][pitch]` with the axis values."""
    return {"forces_n": [float(f) for f in forces], "amplitudes": list(amplitudes),
            "pitches": list(pitches), "probabilities": np.asarray(table, float).round(6).tolist()}
