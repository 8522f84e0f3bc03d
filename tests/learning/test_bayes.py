"""The `bayes` agent: a Bayesian logistic model with a Laplace posterior, chosen by Bayes-UCB."""

import dataclasses
import json

import numpy as np
import pytest

from robopatient import cli
from robopatient.config import ConfigError, LearningConfig
from robopatient.learning import ParametricParticipant, action_space, build_observation, load_participant, make_agent
from robopatient.learning.bayes import laplace_fit, level_basis
from robopatient.learning.families import FAMILIES, family
from robopatient.learning.prior import Member, build_prior
from robopatient.learning.simulate import per_trial_normalisers, run_episode, trial_schedule
from robopatient.session import checkpoint

C = LearningConfig()
SPACE = action_space(C)
GRID = ((5.0, 10.0, 15.0, 20.0), tuple(C.amplitudes), tuple(C.pitches))
CLEAR = ParametricParticipant(id="clear", pitch_at=(1.1, 1.1), amplitude_db_at=(-9.54, -9.54),
                              slope=6.0, lapse=0.05)


def _best(participant, force):
    return int(np.argmax([participant.p_agree(force, *SPACE.values(a)) for a in range(SPACE.n)]))


def _episode(participant, seed, config=C, prior=None, trials=120):
    rng = np.random.default_rng(10_000 + seed)
    schedule = trial_schedule(participant, trials, rng)
    agent = make_agent(config, seed, "bayes", prior)
    return agent, schedule, run_episode(agent, participant, schedule, config, rng)


def test_the_level_basis_gives_every_level_an_effect_of_its_own():
    basis = level_basis(np.array([-1.0, -1 / 3, 1 / 3, 1.0]))
    full = np.hstack([np.ones((4, 1)), basis])
    assert np.allclose(full.T @ full, 4 * np.eye(4))  # orthogonal, RMS 1: any 4 level effects
    assert np.all(np.diff(basis[:, 0]) > 0) and basis[0, 1] > basis[1, 1]  # trend rises, curvature bends


def test_laplace_fit_recovers_a_logistic_model():
    rng = np.random.default_rng(0)
    x = np.hstack([np.ones((4000, 1)), rng.normal(size=(4000, 2))])
    truth = np.array([0.3, 1.0, -0.5])
    y = (rng.random(4000) < 1 / (1 + np.exp(-x @ truth))).astype(float)
    w, cov = laplace_fit(x, y, np.zeros(3), np.full(3, 1e-4), np.zeros(3))
    assert np.allclose(w, truth, atol=4 * np.sqrt(np.diag(cov)).max())
    assert np.all(np.linalg.eigvalsh(cov) > 0) and np.sqrt(cov[1, 1]) < 0.05


@pytest.mark.slow
def test_bayes_finds_the_clearly_best_sound():
    shares = []
    for seed in range(20):
        _, schedule, res = _episode(CLEAR, seed)
        shares.append(np.mean([res.actions[t] == _best(CLEAR, schedule[t]) for t in range(100, 120)]))
    # Measured, these 20 seeds: 15 (interactive: >= 18 of 20). The chosen curvature sd (0.25, best
    # on the study's files, whose optima sit mostly in corners) keeps a few seeds off this
    # middle-level optimum; with 0.5 all but one find it, with level_bonus 0.25 all 20 do
    # (learning/README.md).
    assert np.mean(np.array(shares) >= 0.8) >= 0.7, shares


@pytest.mark.slow
def test_bayes_finds_a_middle_loudness_whose_pitch_moves_with_force():
    # best amplitude 1/9 (a middle level) at every force; best pitch 0.7 at 5 N, 1.3 at 20 N.
    # Measured, these 10 seeds: late score 0.57 (interactive 0.47); middle loudness in 34 % of
    # the first 30 trials, 17 % without covering the levels first (cover_trials = 0).
    moving = ParametricParticipant(id="moving", pitch_at=(0.7, 1.3), amplitude_db_at=(-19.1, -19.1),
                                   slope=3.0, lapse=0.1)
    assert {_best(moving, f) for f in (5.0, 20.0)} == {8, 11}
    late, middle = [], []
    for seed in range(10):
        _, schedule, res = _episode(moving, seed)
        best, mean = per_trial_normalisers(moving, schedule, SPACE)
        late.append((res.p_agree[-20:].mean() - mean[-20:].mean()) / (best[-20:].mean() - mean[-20:].mean()))
        middle.append(np.mean([SPACE.split(a)[0] in (1, 2) for a in res.actions[:30]]))
    assert np.mean(late) > 0.45, late
    assert np.mean(middle) > 0.25, middle  # the middle loudness levels are heard early


def test_the_level_bonus_brings_back_levels_the_model_has_written_off():
    def levels_heard(bonus):
        config = dataclasses.replace(C, bayes=dataclasses.replace(C.bayes, cover_trials=0, level_bonus=bonus))
        agent, heard = make_agent(config, 0, "bayes"), []
        for _ in range(16):  # only the loudest, lowest sound is liked
            d = agent.act(build_observation(10.0, 10.0, config))
            heard.append(SPACE.split(d.action))
            agent.feedback(d, float(d.action == 0))
        return [len(set(axis)) for axis in zip(*heard)]

    assert levels_heard(0.0) == [2, 2]  # the model alone tries the corners only
    assert levels_heard(3.0) == [4, 4]  # the bonus brings every amplitude and pitch level in


def test_no_answers_teach_nothing():
    agent = make_agent(C, 0, "bayes")
    obs = build_observation(10.0, 10.0, C)
    d = agent.act(obs)
    assert agent.feedback(d, C.reward_agree) is True
    w, cov = agent.w.copy(), agent.cov.copy()
    for _ in range(5):
        assert agent.feedback(agent.act(obs), C.reward_no_answer) is False
    assert np.array_equal(agent.w, w) and np.array_equal(agent.cov, cov) and agent.no_answers == 5
    assert len(agent.actions) == 1


def _mirrored(member: Member) -> Member:
    return dataclasses.replace(member, p_agree=member.p_agree[:, ::-1, ::-1])


def test_the_population_prior_sets_the_spread_not_the_direction():
    rng = np.random.default_rng(1)
    z = rng.normal(0, 0.3, (4, 4, 4)) + np.linspace(-1.5, 1.5, 4)[None, :, None]  # strong loudness trend
    members = [Member(p, "male", (p,), None, 1 / (1 + np.exp(-z * s))) for p, s in (("A", 1), ("B", 0.5))]
    prior = build_prior(members, GRID)
    flipped = build_prior([_mirrored(m) for m in members], GRID)
    agent, other = make_agent(C, 0, "bayes", prior), make_agent(C, 0, "bayes", flipped)
    groups = agent.features.groups
    effects = [i for i, g in enumerate(groups) if g not in ("bias", "force")]
    assert np.all(agent.mean0[effects] == 0)  # no sound favoured at the start
    assert np.allclose(agent.prec0, other.prec0)  # liking loud or liking quiet: the same prior
    trend = [i for i, g in enumerate(groups) if g == "trend"]  # [amplitude, pitch]
    sd = 1 / np.sqrt(agent.prec0)
    assert sd[trend[0]] > 3 * sd[trend[1]]  # the population varies in loudness, hardly in pitch
    assert agent.prior_source is not None and agent.prior_source["persons"] == ["A", "B"]
    plain = make_agent(C, 0, "bayes")
    assert not np.allclose(plain.prec0, agent.prec0)


def test_a_resumed_agent_continues_exactly_and_the_state_is_plain_data():
    obs = [build_observation(f, f, C) for f in (5.0, 10.0, 15.0, 20.0)]

    def run(agent, n, seed):
        rng, actions = np.random.default_rng(seed), []
        for t in range(n):
            d = agent.act(obs[(t // 10) % 4])
            actions.append(d.action)
            u = rng.random()
            agent.feedback(d, 0.5 if u < 0.1 else float(u < (0.9 if d.action == 6 else 0.3)))
        return actions

    straight = make_agent(C, 3, "bayes")
    run(straight, 40, 5)
    state = straight.state_dict()
    json.dumps(state)  # nothing but JSON data
    back = checkpoint.loads(checkpoint.dumps(state))
    expected = run(straight, 60, 9)
    resumed = make_agent(C, 999, "bayes")  # another seed: everything comes from the state
    resumed.load_state_dict(back)
    assert run(resumed, 60, 9) == expected


def test_a_state_of_other_settings_or_damaged_is_refused():
    agent = make_agent(C, 0, "bayes")
    agent.feedback(agent.act(build_observation(5.0, 5.0, C)), 1.0)
    state = agent.state_dict()
    other = make_agent(dataclasses.replace(C, bayes=dataclasses.replace(C.bayes, z=0.5)), 0, "bayes")
    with pytest.raises(ValueError, match="other settings"):
        other.load_state_dict(state)
    for key, value in (("cov", [[1.0]]), ("w", [float("nan")] * len(state["w"])), ("actions", [99]),
                       ("agree", [0.5])):
        with pytest.raises(ValueError):
            make_agent(C, 0, "bayes").load_state_dict({**state, key: value})
    with pytest.raises(ValueError, match="not a bayes state"):
        agent.load_state_dict(make_agent(C, 0, "thompson").state_dict())


def test_bayes_is_a_discrete_agent_chosen_by_name():
    with pytest.raises(ConfigError, match="discrete"):
        make_agent(dataclasses.replace(C, action_space="continuous"), 0, "bayes")
    agent = make_agent(dataclasses.replace(C, agent="bayes"), 0)
    assert agent.name == "bayes" and type(agent).__name__ == "BayesAgent"


def test_the_learned_mapping_is_the_posterior_best_and_its_estimate():
    agent, _, _ = _episode(CLEAR, 3)
    table = agent.policy_table([5.0, 20.0])
    assert table.shape == (2, 4, 4) and np.allclose(table.sum(axis=(1, 2)), 1.0)
    rows = agent.learned_mapping([5.0, 10.0, 15.0, 20.0])
    assert [r.action for r in rows] == [6] * 4  # amplitude 1/3, pitch 1.1
    assert all(abs(r.p_agree_est - CLEAR.p_agree(r.force_n, r.amplitude, r.pitch)) < 0.15 for r in rows)


@pytest.mark.parametrize("kind", FAMILIES)
def test_the_robustness_families_are_valid_participants_of_the_studys_size(kind, tmp_path):
    assert cli.main(["learn", "family", "--family", kind, "--persons", "4", "--out", str(tmp_path)]) == 0
    files = sorted(tmp_path.glob("*.json"))
    assert len(files) == 8
    gaps, best = [], set()
    for f in files:
        p = load_participant(f)
        gaps.append(float((p.table.max(axis=(1, 2)) - p.table.mean(axis=(1, 2))).mean()))
        best |= {int(np.argmax(t)) for t in p.table}
    assert 0.05 < np.mean(gaps) < 0.4  # oracle - random as in the study (0.13..0.31)
    assert best & {5, 6, 9, 10}  # some prefer a middle sound
    assert family(kind, 4, 0) == family(kind, 4, 0) != family(kind, 4, 1)


def test_learn_family_bad_input(tmp_path, capsys):
    assert cli.main(["learn", "family", "--family", "peaked", "--persons", "0", "--out", str(tmp_path)]) == 2
    (tmp_path / "file").write_text("")
    assert cli.main(["learn", "family", "--family", "peaked", "--out", str(tmp_path / "file")]) == 2
    assert "cannot write" in capsys.readouterr().err


def test_a_session_says_it_ran_the_bayes_agent(tmp_path):
    from robopatient.clock import VirtualClock
    from robopatient.config import Config
    from robopatient.session import logs
    from robopatient.session.create import new_session
    from robopatient.sources import open_source
    config, clock = Config(), VirtualClock()
    config = dataclasses.replace(config, learning=dataclasses.replace(config.learning, agent="bayes"))
    source = open_source(config, "emulator", clock=clock)
    source.start()
    try:
        engine = new_session(config, source, "P1", data_dir=tmp_path, clock=clock)
        meta = logs.read_meta(engine.folder)
    finally:
        source.close()
    assert meta["agent"]["name"] == "bayes" and meta["agent"]["class"] == "BayesAgent"
    assert engine.config.learning.agent == "bayes"  # what the operator console shows
