"""Learning: the agents that choose the pain sound, simulated participants, the benchmark.

Public API (what the session engine and the autopilot call)::

    from robopatient.learning import (make_agent, Decision, build_observation, reward_for,
                                      StopRule, load_participant, ParametricParticipant)

Agents (one per participant and voice)
    make_agent(config: LearningConfig, seed: int, name: str | None = None, prior: Prior | None = None) -> Agent
        name in AGENT_NAMES = ("paper", "interactive", "thompson", "bayes", "random"); default
        config.agent. `prior` (else the file config.prior, if set): a population prior the
        agent starts from (PRIOR_AGENTS; agent.prior_source then says which, for the session's
        metadata and the operator). PPO presets take their hyper-parameters from config.paper /
        config.interactive, bayes (bayes.py: a Bayesian logistic model, Laplace posterior,
        Bayes-UCB) from config.bayes. Thompson and bayes need the discrete action space
        (ConfigError otherwise).
    agent.act(obs: np.ndarray) -> Decision
        fast (median ~0.2 ms), learns nothing. Decision: obs, amplitude (linear factor),
        pitch (factor), action (index 0..15 = amplitude level * 4 + pitch level; for
        continuous actions the grid cell), u (continuous raw sample or None), probs (16
        probabilities or None for continuous), log_prob, value (critic V(obs); nan for the
        baselines). Decision.to_dict() / Decision.from_dict() for logs and resume.
    agent.feedback(decision: Decision, reward: float) -> bool
        stores the transition; True if the agent updated now (paper: every 64 transitions;
        interactive and thompson: every answer; bayes: every Agree or Disagree, a no-answer
        teaches it nothing; random: never). Familiarisation trials and
        trials without a sound simply never call it. Bad input raises and changes nothing.
    agent.state_dict() -> dict / agent.load_state_dict(state)
        networks, optimiser, buffer, random generator and counters; safe for torch.save and
        torch.load(weights_only=True); a resumed agent continues exactly. A state from another
        agent name or other hyper-parameters is refused (ValueError).
    agent.policy_table(forces: list[float]) -> np.ndarray [force][amplitude level][pitch level]
        probability of playing each grid cell now (heatmap data; mapping.heatmap_data packs it).
    agent.learned_mapping(forces: list[float]) -> list[MappingRow]
        per force the sound it would choose now: action, amplitude, pitch, probability and
        p_agree_est (PPO: the critic's expected reward there, rescaled to P(Agree); baselines:
        the Beta posterior mean of that action; bayes: the sound of the highest posterior mean
        P(Agree) at that force, and that mean). mapping.format_mapping(rows) prints the table.

Observation, reward, stop rule
    build_observation(target_n: float, trigger_force_n: float | None, config) -> np.ndarray
        per config.observation ("target" | "trigger_force" | "both"), (F - 12.5) / 7.5.
    reward_for(answer: answers.Answer, config) -> float   (1, 0, 0.5 by default)
    StopRule(window=10, min_agree=8) / StopRule.from_config(config)
        .record(answer) -> bool (met), .met, .met_at, .state_dict() / .load_state_dict()

Simulated participants (SimulatedParticipant protocol: id, voice, force_schedule, p_no_answer,
p_agree(force, amplitude, pitch) -> float, answer(force, amplitude, pitch, rng) -> answer)
    load_participant(path) -> FileParticipant   robopatient.participant/1; ParticipantFileError
        (a ValueError) names the file and the field.
    ParametricParticipant(pitch_at, amplitude_db_at, slope, lapse, p_no_answer, ...)
    study_schedule(targets, rng) -> 120 targets in blocks of 10.

Simulation and benchmark: simulate.run_episode(agent, participant, schedule, config, rng) and
`robopatient bench learn` (cli_bench.py; `--cv lopo` is the number learning choices are judged by).
Population prior (prior.py, format `robopatient.prior/1`): load_prior(path), build_prior(members,
grid), Prior.without(person); `robopatient learn prior` writes one from study data.
PPO agents keep the diagnostics of their latest update in agent.last_update (approx_kl,
clip_fraction, entropy, policy_loss, value_loss); the session logs them as "update" events.
Why the interactive preset and the prior's use look as they do: README.md.
"""

from __future__ import annotations

from robopatient.learning.actions import ActionSpace, action_space
from robopatient.learning.agent import Agent, Decision
from robopatient.learning.factory import AGENT_NAMES, PRIOR_AGENTS, make_agent  # torch loads only with a PPO agent
from robopatient.learning.mapping import MappingRow, format_mapping, heatmap_data
from robopatient.learning.observation import build_observation, observation_size
from robopatient.learning.participants import (
                                               FileParticipant,
                                               ParametricParticipant,
                                               ParticipantFileError,
                                               SimulatedParticipant,
                                               load_participant,
                                               study_schedule,
)
from robopatient.learning.prior import Prior, PriorFileError, load_prior
from robopatient.learning.rewards import reward_for
from robopatient.learning.stop_rule import StopRule

__all__ = ["AGENT_NAMES", "PRIOR_AGENTS", "Prior", "PriorFileError", "load_prior", "ActionSpace", "Agent",
           "Decision", "FileParticipant", "MappingRow",
           "ParametricParticipant", "ParticipantFileError", "SimulatedParticipant", "StopRule",
           "action_space", "build_observation", "format_mapping", "heatmap_data", "load_participant",
           "make_agent", "observation_size", "reward_for", "study_schedule"]

