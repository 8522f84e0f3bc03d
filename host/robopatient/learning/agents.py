"""`make_agent`: one entry point for every agent name (PPO presets and baselines)."""

from __future__ import annotations

from robopatient.config import ConfigError, LearningConfig
from robopatient.learning.agent import Agent
from robopatient.learning.baselines import RandomAgent, ThompsonAgent

AGENT_NAMES = ("paper", "interactive", "thompson", "random")


def make_agent(config: LearningConfig, seed: int, name: str | None = None) -> Agent:
    """A fresh agent `name` (default: config.agent) for one voice of one participant."""
    name = config.agent if name is None else name
    if name in ("paper", "interactive"):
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
