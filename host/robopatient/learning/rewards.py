"""Reward of one answered trial: Agree 1, Disagree 0, no answer 0.5 (configurable)."""

from __future__ import annotations

from robopatient.answers import Answer
from robopatient.config import LearningConfig


def reward_for(answer: Answer, config: LearningConfig) -> float:
    if answer == Answer.AGREE:
        return config.reward_agree
    if answer == Answer.DISAGREE:
        return config.reward_disagree
    if answer == Answer.NONE:
        return config.reward_no_answer
    raise ValueError(f"answer must be an Answer (agree, disagree, none), got {answer!r}")
