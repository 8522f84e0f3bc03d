"""`make_agent`: one entry point for every agent name (PPO presets and baselines); `deferred_agent`:
the same agent, built on first use so that torch loads off the kiosk's start-up path."""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from robopatient.config import ConfigError, LearningConfig
from robopatient.learning.agent import Agent, Decision
from robopatient.learning.baselines import RandomAgent, ThompsonAgent
from robopatient.learning.mapping import MappingRow

AGENT_NAMES = ("paper", "interactive", "thompson", "random")
TORCH_AGENTS = ("paper", "interactive")


def make_agent(config: LearningConfig, seed: int, name: str | None = None) -> Agent:
    """A fresh agent `name` (default: config.agent) for one voice of one participant."""
    name = config.agent if name is None else name
    if name in TORCH_AGENTS:
        import torch  # here, not at module level: the baselines need no torch (seconds to load)

        from robopatient.learning.ppo import PPOAgent
        if config.torch_threads > 0:
            # Tiny networks: thread hand-offs cost more than they save (see learning/README.md).
            torch.set_num_threads(config.torch_threads)
        return PPOAgent(config, seed, name, getattr(config, name))
    if name == "thompson":
        return ThompsonAgent(config, seed)
    if name == "random":
        return RandomAgent(config, seed)
    raise ConfigError(f"unknown agent {name!r}; expected one of {', '.join(AGENT_NAMES)}")


class DeferredAgent:
    """A PPO agent built the first time it is used, on whichever thread uses it first.

    Importing torch takes seconds (2.5 s from the bundle); a session needs the agent only when
    it plans its first trial, on the session's worker thread, not while the kiosk draws its
    first frame. Until then the agent's state is the one it was given, or None: fresh from its
    seed (building it later gives the same weights, the init is seeded).
    """

    agent_class = "PPOAgent"

    def __init__(self, config: LearningConfig, seed: int, name: str):
        self.seed, self.name = seed, name
        self._args = (config, seed, name)
        self._agent: Agent | None = None
        self._pending: dict[str, Any] | None = None
        self._lock = threading.Lock()

    def _built(self) -> Agent:
        with self._lock:
            if self._agent is None:
                agent = make_agent(*self._args)
                if self._pending is not None:
                    agent.load_state_dict(self._pending)
                self._agent, self._pending = agent, None
            return self._agent

    def state_dict(self) -> dict[str, Any] | None:
        with self._lock:
            if self._agent is None:
                return self._pending
        return self._agent.state_dict()

    def load_state_dict(self, state: dict[str, Any] | None) -> None:
        with self._lock:
            if self._agent is None:
                self._pending = state
                return
        if state is not None:
            self._agent.load_state_dict(state)

    def act(self, obs: np.ndarray) -> Decision:
        return self._built().act(obs)

    def feedback(self, decision: Decision, reward: float) -> bool:
        return self._built().feedback(decision, reward)

    def policy_table(self, forces: list[float]) -> np.ndarray:
        return self._built().policy_table(forces)

    def learned_mapping(self, forces: list[float]) -> list[MappingRow]:
        return self._built().learned_mapping(forces)

    def __getattr__(self, attr: str) -> Any:  # everything else is the real agent's
        return getattr(self._built(), attr)


def deferred_agent(config: LearningConfig, seed: int, name: str | None = None) -> Agent | DeferredAgent:
    """`make_agent`, except that a torch agent is built on first use (see DeferredAgent)."""
    name = config.agent if name is None else name
    if name in TORCH_AGENTS:
        return DeferredAgent(config, seed, name)
    return make_agent(config, seed, name)
