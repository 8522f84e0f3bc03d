"""Learning: agents that pick the pain sound, simulated participants, and the benchmark.

Placeholder docstring; the full API is documented at the end of the work.
"""

from __future__ import annotations

from typing import Any

from robopatient.learning.actions import ActionSpace, action_space
from robopatient.learning.agent import Agent, Decision
from robopatient.learning.mapping import MappingRow, format_mapping, heatmap_data
from robopatient.learning.observation import build_observation, observation_size
from robopatient.learning.participants import (FileParticipant, ParametricParticipant,
                                               ParticipantFileError, SimulatedParticipant,
                                               load_participant, study_schedule)
from robopatient.learning.rewards import reward_for
from robopatient.learning.stop_rule import StopRule


def __getattr__(name: str) -> Any:
    # torch loads in ~1 s: import it only when an agent is made, so light users stay light.
    if name in ("make_agent", "AGENT_NAMES"):
        from robopatient.learning import agents
        return getattr(agents, name)
    raise AttributeError(f"module 'robopatient.learning' has no attribute {name!r}")
