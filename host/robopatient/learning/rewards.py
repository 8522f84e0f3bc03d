"""Reward of one answered trial: Agree 1, Disagree 0, no answer 0.5 (configurable)."""

from __future__ import annotations

from typing import Literal

from robopatient.config import LearningConfig

Answer = Literal["agree", "disagree"] | None


def reward_for(answer: Answer, config: LearningConfig) -> float:
    if answer == "agree":
        return config.reward_agree
    if answer == "disagree":
        return config.reward_disagree
    if answer is None:
        return config.reward_no_answer
    raise ValueError(f"answer must be 'agree', 'disagree' or None, got {answer!r}")
