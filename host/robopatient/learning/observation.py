"""What the agent sees: the trial's target force and/or the force at the trigger, normalised.

`observation = "target"` (default): the target force of the trial, known before it starts.
`"trigger_force"`: the force measured when the sound fired (the caller acts at the crossing).
`"both"`: [target, trigger force]. Forces are mapped (F - force_centre_n) / force_scale_n,
so the study's 5..20 N targets become -1..1 (networks learn best with inputs of order 1).
"""

from __future__ import annotations

import math

import numpy as np

from robopatient.config import ConfigError, LearningConfig


def observation_size(config: LearningConfig) -> int:
    return 2 if config.observation == "both" else 1


def normalise_force(force_n: float, config: LearningConfig) -> float:
    if config.force_scale_n <= 0:
        raise ConfigError(f"learning.force_scale_n must be > 0, got {config.force_scale_n}")
    return (force_n - config.force_centre_n) / config.force_scale_n


def build_observation(target_n: float, trigger_force_n: float | None,
                      config: LearningConfig) -> np.ndarray:
    """The observation vector (float32) for one trial."""
    if not math.isfinite(target_n):
        raise ValueError(f"target force must be finite, got {target_n}")
    if config.observation == "target":
        forces = [target_n]
    else:
        if trigger_force_n is None or not math.isfinite(trigger_force_n):
            raise ValueError(f"observation {config.observation!r} needs the trigger force, "
                             f"got {trigger_force_n!r}")
        forces = [trigger_force_n] if config.observation == "trigger_force" else [target_n, trigger_force_n]
    return np.array([normalise_force(f, config) for f in forces], dtype=np.float32)
