"""Do the agents learn? Small, seeded versions of the benchmark's claims (the 200-rep numbers
come from `robopatient bench learn`)."""

import numpy as np
import pytest

from robopatient.config import LearningConfig
from robopatient.learning import ParametricParticipant, action_space, load_participant, make_agent
from robopatient.learning.participants import participant_files
from robopatient.learning.simulate import normalised_score, normalisers, run_episode, trial_schedule

# One clearly best sound at every force: agreed with at 0.975; its neighbours on the grid at
# <= 0.53, the rest lower. (With a *different* best sound per force none of the agents -
# Thompson per force included - reaches 80 % in 120 trials: see learning/README.md.)
CLEAR = ParametricParticipant(id="clear", pitch_at=(1.1, 1.1), amplitude_db_at=(-9.54, -9.54),
                              slope=6.0, lapse=0.05)


def _best_share_last20(name: str, seed: int, participant=CLEAR) -> float:
    c = LearningConfig()
    space = action_space(c)
    rng = np.random.default_rng(10_000 + seed)
    schedule = trial_schedule(participant, 120, rng)
    best = {f: int(np.argmax([participant.p_agree(f, *space.values(a)) for a in range(space.n)]))
            for f in set(schedule)}
    res = run_episode(make_agent(c, seed, name), participant, schedule, c, rng)
    return float(np.mean([res.actions[t] == best[schedule[t]] for t in range(100, 120)]))


def test_clear_participant_is_what_the_test_claims():
    space = action_space(LearningConfig())
    p = sorted(CLEAR.p_agree(10.0, *space.values(a)) for a in range(16))
    assert p[-1] > 0.97 and p[-2] < 0.55


@pytest.mark.slow
def test_interactive_finds_the_clearly_best_sound():
    shares = [_best_share_last20("interactive", seed) for seed in range(20)]
    assert np.mean(np.array(shares) >= 0.8) >= 0.9, shares


def test_random_does_not_find_it():
    shares = [_best_share_last20("random", seed) for seed in range(5)]
    assert max(shares) < 0.4


@pytest.mark.slow
def test_on_the_study_participants_interactive_beats_paper(participants_dir):
    # 3 reps per file: the benchmark's 200 give the real numbers; here generous bounds.
    c = LearningConfig()
    space = action_space(c)
    scores = {"paper": [], "interactive": [], "thompson": []}
    for k, f in enumerate(participant_files([participants_dir])):
        p = load_participant(f)
        oracle, rand = normalisers(p, p.force_schedule, space)
        for rep in range(3):
            for name in scores:
                rng = np.random.default_rng([k, rep])  # same answers stream for every agent
                res = run_episode(make_agent(c, 100 * k + rep, name), p, p.force_schedule, c, rng)
                scores[name].append(normalised_score(res.p_agree.mean(), oracle, rand))
    mean = {n: float(np.mean(s)) for n, s in scores.items()}
    assert mean["interactive"] > 0.35, mean
    assert mean["interactive"] > mean["paper"] + 0.2, mean
    assert mean["thompson"] > mean["paper"], mean


@pytest.mark.parametrize("name", ["paper", "interactive", "thompson", "bayes"])
@pytest.mark.realtime
def test_act_and_update_are_fast(name):
    # Generous bounds (these machines stall); the benchmark reports the real medians.
    c = LearningConfig()
    res = run_episode(make_agent(c, 0, name), CLEAR, trial_schedule(CLEAR, 130, np.random.default_rng(0)),
                      c, np.random.default_rng(0), timed=True)
    assert np.median(res.act_s) < 0.02
    assert res.update_s and np.median(res.update_s) < 0.5


def test_thompson_learns_a_shared_best_action():
    c = LearningConfig()
    rng = np.random.default_rng(3)
    agent = make_agent(c, 0, "thompson")
    schedule = trial_schedule(CLEAR, 120, rng)
    res = run_episode(agent, CLEAR, schedule, c, rng)
    assert res.p_agree[-30:].mean() > res.p_agree[:30].mean() + 0.2
    row = agent.learned_mapping([10.0])[0]
    assert row.action == 6 and row.p_agree_est > 0.8  # amplitude 1/3, pitch 1.1
