"""`make_agent`: one entry point for every agent name (PPO presets and baselines)."""

from __future__ import annotations

from robopatient.config import ConfigError, LearningConfig
from robopatient.learning.agent import Agent
from robopatient.learning.baselines import RandomAgent, ThompsonAgent
from robopatient.learning.prior import Prior, PriorFileError, load_prior

AGENT_NAMES = ("paper", "interactive", "thompson", "random")
PRIOR_AGENTS = ("paper", "interactive", "thompson")  # the agents that can start from a prior


def make_agent(config: LearningConfig, seed: int, name: str | None = None,
               prior: Prior | None = None) -> Agent:
    """A fresh agent `name` (default: config.agent) for one voice of one participant, started
    from `prior`, or else from the prior file `config.prior` if one is set."""
    name = config.agent if name is None else name
    if name not in AGENT_NAMES:
        raise ConfigError(f"unknown agent {name!r}; expected one of {', '.join(AGENT_NAMES)}")
    if prior is None and config.prior:
        try:
            prior = load_prior(config.prior)
        except PriorFileError as exc:
            raise ConfigError(f"learning.prior: {exc}") from exc
    if prior is not None:
        if name not in PRIOR_AGENTS:
            raise ConfigError(f"agent {name!r} cannot start from a population prior "
                              f"(learning.prior); agents that can: {', '.join(PRIOR_AGENTS)}")
        try:
            prior.grid_table(None, list(config.amplitudes), list(config.pitches))
        except ValueError as exc:
            raise ConfigError(f"learning.prior: {exc}") from exc
    if name in ("paper", "interactive"):
        import torch  # here, not at module level: the baselines need no torch (seconds to load)

        from robopatient.learning.ppo import PPOAgent
        if config.torch_threads > 0:
            # Tiny networks: thread hand-offs cost more than they save (see learning/README.md).
            torch.set_num_threads(config.torch_threads)
        return PPOAgent(config, seed, name, getattr(config, name), prior)
    if name == "thompson":
        return ThompsonAgent(config, seed, prior=prior)
    return RandomAgent(config, seed)
