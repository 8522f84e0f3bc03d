"""Run an agent against a simulated participant, trial by trial, as a session would.

Each trial: observe the target force, `act`, draw the participant's answer, `feedback` the
reward, record it for the stop rule. The score of a trial is the participant model's
P(Agree | answered) for the chosen sound - not the sampled answer, so runs compare with far
less noise. `normalisers` gives the oracle (best sound per force) and the random (mean over the
grid) levels that turn it into the normalised score (agent - random) / (oracle - random).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from robopatient.answers import Answer
from robopatient.config import LearningConfig
from robopatient.learning.actions import ActionSpace
from robopatient.learning.agent import Agent
from robopatient.learning.observation import build_observation
from robopatient.learning.participants import SimulatedParticipant, study_schedule
from robopatient.learning.rewards import reward_for
from robopatient.learning.stop_rule import StopRule

STUDY_TARGETS_N = [5.0, 10.0, 15.0, 20.0]


@dataclass
class EpisodeResult:
    forces: np.ndarray  # target force per trial
    actions: np.ndarray  # discrete action (grid cell) per trial
    p_agree: np.ndarray  # model P(Agree | answered) of the chosen sound per trial
    answers: list[Answer]
    stop_at: int | None  # trial at which the stop rule was first met
    act_s: list[float] = field(default_factory=list)
    update_s: list[float] = field(default_factory=list)  # feedback calls that ran an update
    diagnostics: list[dict[str, float]] = field(default_factory=list)  # agent.last_update per update


def trial_schedule(participant: SimulatedParticipant, n_trials: int, rng: np.random.Generator,
                   targets: list[float] = STUDY_TARGETS_N) -> list[float]:
    """The participant's own schedule (repeated if more trials are asked for), else a
    study-like random one."""
    base = participant.force_schedule or study_schedule(targets, rng)
    reps = -(-n_trials // len(base))
    return (list(base) * reps)[:n_trials]


def per_trial_normalisers(participant: SimulatedParticipant, schedule: list[float],
                          space: ActionSpace) -> tuple[np.ndarray, np.ndarray]:
    """Per trial of the schedule: the best and the mean grid P(Agree) at its force."""
    best, mean = {}, {}
    for f in set(schedule):
        p = [participant.p_agree(f, *space.values(a)) for a in range(space.n)]
        best[f], mean[f] = max(p), float(np.mean(p))
    return np.array([best[f] for f in schedule]), np.array([mean[f] for f in schedule])


def normalisers(participant: SimulatedParticipant, schedule: list[float],
                space: ActionSpace) -> tuple[float, float]:
    """(oracle_p, random_p): mean over the schedule of the best and of the mean grid P(Agree)."""
    best, mean = per_trial_normalisers(participant, schedule, space)
    return float(best.mean()), float(mean.mean())


def normalised_score(p_agree: float, oracle_p: float, random_p: float) -> float:
    return (p_agree - random_p) / (oracle_p - random_p)


def run_episode(agent: Agent, participant: SimulatedParticipant, schedule: list[float],
                config: LearningConfig, rng: np.random.Generator, timed: bool = False) -> EpisodeResult:
    stop = StopRule.from_config(config)
    n = len(schedule)
    actions, p_agree, answers = np.zeros(n, int), np.zeros(n), []
    act_s, update_s, diagnostics = [], [], []
    clock = time.perf_counter
    for t, force in enumerate(schedule):
        obs = build_observation(force, force, config)  # the sound fires when force = target
        t0 = clock()
        decision = agent.act(obs)
        t1 = clock()
        answer = participant.answer(force, decision.amplitude, decision.pitch, rng)
        t2 = clock()
        updated = agent.feedback(decision, reward_for(answer, config))
        t3 = clock()
        if timed:
            act_s.append(t1 - t0)
            if updated:
                update_s.append(t3 - t2)
        if updated and agent.last_update is not None:
            diagnostics.append(agent.last_update)
        actions[t] = decision.action
        p_agree[t] = participant.p_agree(force, decision.amplitude, decision.pitch)
        answers.append(answer)
        stop.record(answer)
    return EpisodeResult(np.asarray(schedule, float), actions, p_agree, answers, stop.met_at,
                         act_s, update_s, diagnostics)
