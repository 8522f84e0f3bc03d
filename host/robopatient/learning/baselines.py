"""Baselines to measure the PPO presets against.

- `random`: a uniform choice every trial - what the reference system effectively did (its agent
  was re-created every trial). It keeps answer tallies only to report a mapping; they never
  change its choices.
- `thompson`: Beta-Bernoulli Thompson sampling with one Beta posterior per action, shared
  across forces (the study's effects are mostly the same at every force). Rewards in between
  Agree and Disagree (no answer) count as fractional successes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robopatient.config import ConfigError, LearningConfig
from robopatient.learning.agent import Agent, Decision
from robopatient.learning.prior import Prior

_PROB_DRAWS = 512  # Monte-Carlo draws for Thompson's action probabilities (tables, heatmaps)


class _TallyAgent(Agent):
    """Shared by both baselines: a Beta(a, b) tally of (normalised) rewards per grid cell."""

    kind = "tally"
    _updates_policy = True  # what feedback() reports: does a tally change the choices?

    def __init__(self, config: LearningConfig, seed: int, name: str):
        super().__init__(config, seed, name)
        a0, b0 = config.thompson_prior
        if not (a0 > 0 and b0 > 0):
            raise ConfigError(f"learning.thompson_prior must be two numbers > 0, got {config.thompson_prior}")
        self.alpha = np.full(self.space.n, float(a0))
        self.beta = np.full(self.space.n, float(b0))
        self.rng = np.random.default_rng(self.seed)
        self.learned = 0

    def _success(self, reward: float) -> float:
        c = self.config
        span = c.reward_agree - c.reward_disagree
        return float(np.clip((reward - c.reward_disagree) / span, 0.0, 1.0)) if span else 0.5

    def _learn(self, decision: Decision, reward: float) -> bool:
        s = self._success(reward)  # continuous decisions carry their grid cell in `action`
        self.alpha[decision.action] += s
        self.beta[decision.action] += 1.0 - s
        self.learned += 1
        return self._updates_policy

    def _best_actions(self, forces, table):
        a = int(np.argmax(self.alpha / (self.alpha + self.beta)))  # greedy: the best posterior mean
        return [(a, *self.space.values(a)) for _ in forces]

    def _p_agree_estimates(self, forces, best):
        c = self.config
        means = self.alpha / (self.alpha + self.beta)
        return [self._reward_to_p(c.reward_disagree + means[a] * (c.reward_agree - c.reward_disagree))
                for a, _, _ in best]

    def state_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "name": self.name, "seed": self.seed, "alpha": self.alpha.tolist(),
                "beta": self.beta.tolist(), "rng": self.rng.bit_generator.state, "learned": self.learned,
                "prior_source": self.prior_source}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._check_state(state, self.kind)
        alpha, beta = np.asarray(state["alpha"], float), np.asarray(state["beta"], float)
        if alpha.shape != (self.space.n,) or beta.shape != (self.space.n,):
            raise ValueError(f"state has {alpha.shape} posteriors, this agent has {self.space.n} actions")
        self.alpha, self.beta = alpha, beta
        self.rng.bit_generator.state = state["rng"]
        self.learned = int(state["learned"])
        self.prior_source = state.get("prior_source")


class ThompsonAgent(_TallyAgent):
    kind = "thompson"

    def __init__(self, config: LearningConfig, seed: int, name: str = "thompson", prior: Prior | None = None):
        super().__init__(config, seed, name)
        if prior is not None:
            # The population's P(Agree) per sound as pseudo-answers (pooled over forces, like the tallies).
            table = prior.grid_table(None, list(self.space.amplitudes), list(self.space.pitches)).reshape(-1)
            k = config.thompson_prior_strength
            self.alpha += k * table
            self.beta += k * (1.0 - table)
            self.prior_source = prior.source()

    def _action_probs(self) -> np.ndarray:
        # Pure function of the posterior (its own fixed generator), so reading the policy never
        # disturbs the agent's random stream.
        draws = np.random.default_rng(0).beta(self.alpha, self.beta, size=(_PROB_DRAWS, self.space.n))
        return np.bincount(draws.argmax(axis=1), minlength=self.space.n) / _PROB_DRAWS

    def _choose(self, obs: np.ndarray) -> Decision:
        a = int(np.argmax(self.rng.beta(self.alpha, self.beta)))
        probs = self._action_probs()
        amp, pitch = self.space.values(a)
        return Decision(obs, amp, pitch, a, None, probs, math.log(max(probs[a], 1.0 / _PROB_DRAWS)),
                        float("nan"))

    def policy_table(self, forces: list[float]) -> np.ndarray:
        shape = self.space.shape
        return np.stack([self._action_probs().reshape(shape) for _ in forces])


class RandomAgent(_TallyAgent):
    kind = "random"
    _updates_policy = False

    def __init__(self, config: LearningConfig, seed: int, name: str = "random"):
        super().__init__(config, seed, name)

    def _choose(self, obs: np.ndarray) -> Decision:
        if self.space.kind == "continuous":
            u = self.rng.uniform(-1.0, 1.0, size=2).astype(np.float32)
            amp, pitch = self.space.continuous_values(u)
            return Decision(obs, amp, pitch, self.space.cell_of(u), u, None, math.log(0.25), float("nan"))
        a = int(self.rng.integers(self.space.n))
        amp, pitch = self.space.values(a)
        probs = np.full(self.space.n, 1.0 / self.space.n)
        return Decision(obs, amp, pitch, a, None, probs, math.log(probs[a]), float("nan"))

    def policy_table(self, forces: list[float]) -> np.ndarray:
        if self.space.kind == "discrete":
            cell = np.full(self.space.shape, 1.0 / self.space.n)
        else:  # uniform on [-1, 1]^2: a cell's share of the box
            amp_iv, pitch_iv = (np.clip(iv, -1.0, 1.0) for iv in self.space.level_intervals())
            cell = np.outer((amp_iv[:, 1] - amp_iv[:, 0]) / 2.0, (pitch_iv[:, 1] - pitch_iv[:, 0]) / 2.0)
        return np.stack([cell for _ in forces])
