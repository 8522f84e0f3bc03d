"""The one Agent interface shared by the PPO presets and the baselines.

A session calls `act(obs)` (fast, learns nothing) before or at the sound, keeps the returned
`Decision`, and later calls `feedback(decision, reward)` with the participant's answer; the
agent stores the transition and updates on its own schedule. Trials that must not train
(familiarisation, no sound) simply never call `feedback`.
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from robopatient.config import AgentName, LearningConfig, check_config
from robopatient.learning.actions import ActionSpace, action_space
from robopatient.learning.mapping import MappingRow
from robopatient.learning.observation import build_observation, observation_size


@dataclass(frozen=True)
class Decision:
    """What the agent chose for one trial, and what it needs to learn from the answer."""

    obs: np.ndarray  # the observation it acted on
    amplitude: float  # linear factor (1 = as recorded)
    pitch: float  # playback-rate factor
    action: int | None  # discrete action index (the grid cell for continuous actions)
    u: np.ndarray | None  # continuous only: the raw sample, normalised units, before clipping
    probs: np.ndarray | None  # discrete only: the policy's probabilities over all actions
    log_prob: float  # log-probability of the choice under the acting policy
    value: float  # critic estimate V(obs) (nan for the baselines)

    def to_dict(self) -> dict[str, Any]:
        """Plain data for logs (JSON-safe)."""
        return {"obs": self.obs.tolist(), "amplitude": self.amplitude, "pitch": self.pitch,
                "action": self.action, "u": None if self.u is None else self.u.tolist(),
                "probs": None if self.probs is None else self.probs.tolist(),
                "log_prob": self.log_prob, "value": self.value}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Decision":
        return cls(np.asarray(d["obs"], np.float32), float(d["amplitude"]), float(d["pitch"]),
                   None if d["action"] is None else int(d["action"]),
                   None if d["u"] is None else np.asarray(d["u"], np.float32),
                   None if d["probs"] is None else np.asarray(d["probs"], float),
                   float(d["log_prob"]), float(d["value"]))


class Agent(ABC):
    """Base of every agent. Subclasses implement `_choose`, `_learn`, `policy_table` and
    `_p_agree_estimates` plus state handling; the checks on inputs live here, once."""

    name: str

    def __init__(self, config: LearningConfig, seed: int, name: str):
        # The loader's checks, for the agent this is (a caller may build agents other than config.agent;
        # every agent's name is one of config.agent's choices).
        check_config(dataclasses.replace(config, agent=cast(AgentName, name)), "learning")
        self.config = config
        self.space: ActionSpace = action_space(config)
        self.seed = int(seed)
        self.name = name
        self.obs_size = observation_size(config)
        # Set when the agent started from a population prior: Prior.source() (path, sha256,
        # persons, label); recorded in a session's metadata and shown to the operator.
        self.prior_source: dict[str, Any] | None = None
        # PPO: diagnostics of the latest update (approx_kl, clip_fraction, entropy, policy_loss,
        # value_loss, as CleanRL logs them); None before the first update and for the baselines.
        self.last_update: dict[str, float] | None = None

    # ----------------------------------------------------------------- public interface

    def act(self, obs: np.ndarray) -> Decision:
        """Choose the sound for one trial. Learns nothing."""
        return self._choose(self._check_obs(obs))

    def feedback(self, decision: Decision, reward: float) -> bool:
        """Learn from the answer to `decision`. True if the agent updated now."""
        if not isinstance(decision, Decision):
            raise TypeError(f"feedback needs the Decision returned by act(), got {type(decision).__name__}")
        self._check_obs(decision.obs)
        if not isinstance(reward, (int, float)) or isinstance(reward, bool) or not math.isfinite(reward):
            raise ValueError(f"reward must be a finite number, got {reward!r}")
        if not math.isfinite(decision.log_prob):
            raise ValueError(f"decision has a non-finite log_prob {decision.log_prob!r}")
        if self.space.kind == "discrete" and not (decision.action is not None and 0 <= decision.action < self.space.n):
            raise ValueError(f"decision has no valid discrete action: {decision.action!r}")
        if self.space.kind == "continuous" and (decision.u is None or np.shape(decision.u) != (2,)):
            raise ValueError("decision has no continuous action u (was it made by a discrete agent?)")
        return self._learn(decision, float(reward))

    def observations(self, forces: list[float]) -> np.ndarray:
        """Observations for target forces (trigger force taken equal to the target)."""
        return np.stack([build_observation(f, f, self.config) for f in forces])

    @abstractmethod
    def policy_table(self, forces: list[float]) -> np.ndarray:
        """[force][amplitude level][pitch level]: probability of playing each grid cell now."""

    def learned_mapping(self, forces: list[float]) -> list[MappingRow]:
        """Per force, the sound the agent would choose now and its estimated P(Agree)."""
        table = self.policy_table(forces)
        rows = []
        best = self._best_actions(forces, table)
        p_est = self._p_agree_estimates(forces, best)
        for f, probs, (action, amp, pitch), p in zip(forces, table, best, p_est):
            cell = probs.reshape(-1)[action] if action is not None else float("nan")
            rows.append(MappingRow(float(f), action, amp, pitch, float(cell), float(p)))
        return rows

    @abstractmethod
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: model, optimiser, buffer, random state."""

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None: ...

    # ----------------------------------------------------------------- for subclasses

    @abstractmethod
    def _choose(self, obs: np.ndarray) -> Decision: ...

    @abstractmethod
    def _learn(self, decision: Decision, reward: float) -> bool: ...

    @abstractmethod
    def _p_agree_estimates(self, forces: list[float],
                           best: list[tuple[int | None, float, float]]) -> list[float]: ...

    def _best_actions(self, forces: list[float], table: np.ndarray) -> list[tuple[int | None, float, float]]:
        """(action, amplitude, pitch) per force: the most probable grid cell by default."""
        out: list[tuple[int | None, float, float]] = []
        for probs in table:
            a = int(np.argmax(probs.reshape(-1)))
            out.append((a, *self.space.values(a)))
        return out

    def _reward_to_p(self, expected_reward: float) -> float:
        """An expected reward on the configured scale -> the P(Agree) it corresponds to
        (no-answers, rewarded in between, pull it towards the middle)."""
        c = self.config
        span = c.reward_agree - c.reward_disagree
        return float(np.clip((expected_reward - c.reward_disagree) / span, 0.0, 1.0)) if span else float("nan")

    def _check_obs(self, obs: Any) -> np.ndarray:
        arr = np.asarray(obs, dtype=np.float32).reshape(-1)
        if arr.shape != (self.obs_size,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"observation must be {self.obs_size} finite number(s) "
                             f"(learning.observation = {self.config.observation!r}), got {obs!r}")
        return arr

    def _check_state(self, state: dict[str, Any], kind: str) -> None:
        if not isinstance(state, dict) or state.get("kind") != kind or state.get("name") != self.name:
            got = (state.get("kind"), state.get("name")) if isinstance(state, dict) else type(state).__name__
            raise ValueError(f"state is not a {kind} state of agent {self.name!r}: got {got}")
