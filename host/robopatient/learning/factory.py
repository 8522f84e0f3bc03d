"""`make_agent`: one entry point for every agent name (PPO presets and baselines); `deferred_agent`:
the same agent, built on first use so that torch loads off the kiosk's start-up path."""

from __future__ import annotations

import dataclasses
import threading
import time
from typing import Any

import numpy as np

from robopatient.config import ConfigError, LearningConfig
from robopatient.learning.agent import Agent, Decision
from robopatient.learning.baselines import RandomAgent, ThompsonAgent
from robopatient.learning.bayes import BayesAgent
from robopatient.learning.mapping import MappingRow
from robopatient.learning.prior import Prior, PriorFileError, load_prior

AGENT_NAMES = ("paper", "interactive", "thompson", "bayes", "random")
TORCH_AGENTS = ("paper", "interactive")
PRIOR_AGENTS = ("paper", "interactive", "thompson", "bayes")  # the agents that can start from a prior


def _load_configured_prior(config: LearningConfig) -> Prior:
    try:
        return load_prior(config.prior)
    except PriorFileError as exc:
        raise ConfigError(f"learning.prior: {exc}") from exc


def make_agent(config: LearningConfig, seed: int, name: str | None = None,
               prior: Prior | None = None) -> Agent:
    """A fresh agent `name` (default: config.agent) for one voice of one participant, started
    from `prior`, or else from the prior file `config.prior` if one is set."""
    name = config.agent if name is None else name
    if name not in AGENT_NAMES:
        raise ConfigError(f"unknown agent {name!r}; expected one of {', '.join(AGENT_NAMES)}")
    if prior is None and config.prior:
        prior = _load_configured_prior(config)
    if prior is not None:
        if name not in PRIOR_AGENTS:
            raise ConfigError(f"agent {name!r} cannot start from a population prior "
                              f"(learning.prior); agents that can: {', '.join(PRIOR_AGENTS)}")
        try:
            prior.grid_table(None, list(config.amplitudes), list(config.pitches))
        except ValueError as exc:
            raise ConfigError(f"learning.prior: {exc}") from exc
    if name in TORCH_AGENTS:
        import torch  # here, not at module level: the baselines need no torch (seconds to load)

        from robopatient.learning.ppo import PPOAgent
        if config.torch_threads > 0:
            # Tiny networks: thread hand-offs cost more than they save (see learning/README.md).
            torch.set_num_threads(config.torch_threads)
        return PPOAgent(config, seed, name, getattr(config, name), prior)
    if name == "thompson":
        return ThompsonAgent(config, seed, prior=prior)
    if name == "bayes":
        return BayesAgent(config, seed, prior=prior)
    return RandomAgent(config, seed)


def preload(config: LearningConfig) -> float:
    """Import what the configured agent needs (torch for the PPO presets) here and now; the seconds it took.

    The kiosk calls this before its windows open. Importing torch takes seconds (2.5 s from the
    bundle) and, on whatever thread it runs, holds the interpreter for most of that time (its
    shared libraries load with the GIL held): done by the session's worker when the first trial
    is planned, it froze the participant window for 250-330 ms on a quiet machine (bench ui) and
    for seconds on a loaded one, deaf to Ctrl+C; done first, nobody is waiting for a frame."""
    if config.agent not in TORCH_AGENTS:
        return 0.0
    t0 = time.perf_counter()
    make_agent(dataclasses.replace(config, prior=""), 0)  # one throw-away agent: torch imports more on first use
    return time.perf_counter() - t0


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
        # which prior it will start from, known without building it (the file is plain JSON)
        self._prior_source = _load_configured_prior(config).source() if config.prior else None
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

    @property
    def prior_source(self) -> dict[str, Any] | None:
        """Agent.prior_source, without building the agent (a resumed one: from its state)."""
        with self._lock:
            if self._agent is not None:
                return self._agent.prior_source
            if self._pending is not None:
                return self._pending.get("prior_source")
            return self._prior_source

    @property
    def last_update(self) -> dict[str, float] | None:
        """Agent.last_update (PPO diagnostics); None until the agent is built and has learned."""
        with self._lock:
            return None if self._agent is None else self._agent.last_update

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
