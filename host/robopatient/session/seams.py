"""What the session engine needs of the parts it drives: the player, the pipeline and the agents.

The engine takes these as arguments (tests and benchmarks hand in their own); the product's
`audio.Player`, `signal.Pipeline` and `learning.Agent` fit them as they are. Typing the seams as
Protocols keeps the engine's contract in one place, checked by mypy where they are passed in.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from robopatient.blocks import RawBlock

if TYPE_CHECKING:  # names for the annotations only
    from robopatient.config import LearningConfig
    from robopatient.learning import Decision, MappingRow
    from robopatient.signal import ForceBlock


class SoundHandle(Protocol):
    """One requested sound (audio.Trigger): when it was asked for, and when it was heard."""

    t_trigger: float  # time.monotonic() of the trigger() call

    def onset_monotonic(self, timeout: float | None = 1.0) -> float | None: ...


class SessionPlayer(Protocol):
    """The sound output (audio.Player): variants rendered ahead, triggered without waiting."""

    @property
    def voice(self) -> str: ...

    def set_voice(self, voice: str) -> None: ...

    def prepare(self, track: int, amplitude: float, pitch: float) -> int: ...  # the variant id

    def trigger(self, variant_id: int) -> SoundHandle: ...

    def play_cue(self, name: str) -> SoundHandle: ...  # KeyError for a cue it does not have

    def close(self) -> None: ...


class CalibrationView(Protocol):
    def as_dict(self) -> dict[str, Any]: ...


class SessionPipeline(Protocol):
    """Raw samples to force (signal.Pipeline), with the tare the protocol starts."""

    @property
    def calibration(self) -> CalibrationView: ...

    @property
    def taring(self) -> bool: ...

    def process(self, raw: RawBlock) -> ForceBlock: ...

    def start_tare(self, duration_s: float | None = None) -> None: ...

    def reset_filters(self) -> None: ...


class SessionAgent(Protocol):
    """One voice's learner (learning.Agent)."""

    seed: int

    @property
    def prior_source(self) -> dict[str, Any] | None: ...  # the population prior it started from

    @property
    def last_update(self) -> dict[str, float] | None: ...  # PPO diagnostics of its latest update

    def act(self, obs: np.ndarray) -> Decision: ...

    def feedback(self, decision: Decision, reward: float) -> bool: ...  # True: the policy changed

    def policy_table(self, forces: list[float]) -> np.ndarray: ...

    def learned_mapping(self, forces: list[float]) -> list[MappingRow]: ...

    def state_dict(self) -> dict[str, Any] | None: ...  # None: never built, fresh from its seed

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


class AgentFactory(Protocol):
    """Makes a voice's agent (learning.make_agent): the config's agent, seeded."""

    def __call__(self, learning_config: LearningConfig, seed: int, name: str | None = None) -> SessionAgent: ...
