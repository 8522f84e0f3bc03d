import dataclasses
import math

import numpy as np
import pytest
import torch

from robopatient.config import ConfigError, LearningConfig, config_from_dict
from robopatient.learning import Decision, build_observation, make_agent
from robopatient.learning.ppo import clipped_surrogate_loss, entropy_coefficient

OBS = {f: build_observation(f, f, LearningConfig()) for f in (5.0, 10.0, 15.0, 20.0)}


def test_clipped_loss_equals_hand_computed_example():
    # ratios exp(logp - old) = 1.5, 0.5, 1.1, 0.7 with advantages +1, +1, -2, -2, clip 0.2:
    #   A>0, r=1.5 -> min(1.5, 1.2) * 1 = 1.2      A>0, r=0.5 -> min(0.5, 0.8) * 1 = 0.5
    #   A<0, r=1.1 -> min(-2.2, -2.2) = -2.2       A<0, r=0.7 -> min(-1.4, -1.6) = -1.6
    # loss = -mean(1.2, 0.5, -2.2, -1.6) = 0.525
    ratio = torch.tensor([1.5, 0.5, 1.1, 0.7])
    old = torch.tensor([-1.0, -2.0, -0.5, -3.0])
    loss = clipped_surrogate_loss(old + torch.log(ratio), old, torch.tensor([1.0, 1.0, -2.0, -2.0]), 0.2)
    assert loss.item() == pytest.approx(0.525, abs=1e-6)


def test_clipped_loss_stays_finite_for_huge_ratios():
    # a rare action whose probability rose from e-200 to ~1 within one update: exp(200) = inf
    loss = clipped_surrogate_loss(torch.tensor([0.0]), torch.tensor([-200.0]), torch.tensor([-1.0]), 0.2)
    assert torch.isfinite(loss) and loss.item() > 1e8


def test_entropy_schedule_is_linear_then_constant():
    p = LearningConfig().interactive
    assert entropy_coefficient(p, 0) == pytest.approx(p.entropy_start)
    assert entropy_coefficient(p, p.entropy_decay_trials // 2) == pytest.approx((p.entropy_start + p.entropy_end) / 2)
    assert entropy_coefficient(p, 10 * p.entropy_decay_trials) == pytest.approx(p.entropy_end)


def _run(agent, n, rng, answers=None):
    """Drive `agent` n trials against a fixed table; return the chosen actions."""
    actions = []
    for t in range(n):
        obs = OBS[(5.0, 10.0, 15.0, 20.0)[(t // 10) % 4]]
        d = agent.act(obs)
        actions.append(d.action)
        agent.feedback(d, float(rng.random() < (0.9 if d.action == 6 else 0.3)))
    return actions


@pytest.mark.parametrize("name", ["paper", "interactive", "thompson", "random"])
def test_seeded_runs_are_deterministic(name):
    c = LearningConfig()
    a = _run(make_agent(c, 7, name), 80, np.random.default_rng(1))
    b = _run(make_agent(c, 7, name), 80, np.random.default_rng(1))
    other = _run(make_agent(c, 8, name), 80, np.random.default_rng(1))
    assert a == b and a != other


@pytest.mark.parametrize("name, space", [("paper", "discrete"), ("interactive", "discrete"),
                                         ("interactive", "continuous"), ("thompson", "discrete"),
                                         ("random", "continuous")])
def test_checkpoint_and_resume_continue_exactly(name, space, tmp_path):
    c = LearningConfig(action_space=space)
    straight = make_agent(c, 3, name)
    first = _run(straight, 70, np.random.default_rng(5))  # paper: one update at 64, 6 in its buffer
    path = tmp_path / "agent.pt"
    torch.save(straight.state_dict(), path)
    expected = _run(straight, 60, np.random.default_rng(9))

    resumed = make_agent(c, 999, name)  # another seed: everything must come from the state
    resumed.load_state_dict(torch.load(path, weights_only=True))
    assert _run(resumed, 60, np.random.default_rng(9)) == expected
    assert first  # the run before the checkpoint made decisions


def test_paper_updates_once_64_transitions_are_collected():
    agent = make_agent(LearningConfig(), 0, "paper")
    flags = []
    for t in range(130):
        d = agent.act(OBS[5.0])
        flags.append(agent.feedback(d, 1.0))
    assert [i + 1 for i, f in enumerate(flags) if f] == [64, 128]
    assert len(agent.buffer) == 2  # cleared at each update


def test_interactive_updates_every_answer_over_a_sliding_window():
    c = LearningConfig()
    agent = make_agent(c, 0, "interactive")
    before = agent.policy_table([5.0])
    assert all(agent.feedback(agent.act(OBS[5.0]), 1.0) for _ in range(30))
    assert len(agent.buffer) == c.interactive.window
    assert not np.allclose(before, agent.policy_table([5.0]))


def test_act_learns_nothing():
    agent = make_agent(LearningConfig(), 0, "interactive")
    _run(agent, 20, np.random.default_rng(0))
    state = agent.state_dict()
    table = agent.policy_table([5.0, 20.0])
    for _ in range(10):
        agent.act(OBS[10.0])
    assert np.array_equal(table, agent.policy_table([5.0, 20.0]))
    assert len(agent.buffer) == len(state["buffer"]) and agent.updates == state["updates"]


@pytest.mark.parametrize("name", ["paper", "interactive"])
def test_decision_carries_probabilities_and_log_prob(name):
    d = make_agent(LearningConfig(), 0, name).act(OBS[15.0])
    assert d.probs.shape == (16,) and d.probs.sum() == pytest.approx(1.0, abs=1e-6)
    assert d.log_prob == pytest.approx(math.log(d.probs[d.action]), abs=1e-5)
    c = LearningConfig()
    assert (d.amplitude, d.pitch) == (c.amplitudes[d.action // 4], c.pitches[d.action % 4])
    assert math.isfinite(d.value)


def test_continuous_actions_stay_in_the_box_and_tables_sum_to_one():
    c = LearningConfig(action_space="continuous")
    agent = make_agent(c, 0, "interactive")
    for _ in range(50):
        d = agent.act(OBS[10.0])
        assert d.probs is None and d.u.shape == (2,)
        assert 0.7 <= d.pitch <= 1.3 and 10 ** (-28.63 / 20) - 1e-9 <= d.amplitude <= 1.0
        agent.feedback(d, 1.0)
    table = agent.policy_table([5.0, 20.0])
    assert table.shape == (2, 4, 4) and np.allclose(table.sum(axis=(1, 2)), 1.0)


def test_bad_feedback_is_refused_and_changes_nothing():
    agent = make_agent(LearningConfig(), 0, "interactive")
    d = agent.act(OBS[5.0])
    state = agent.state_dict()
    with pytest.raises(ValueError, match="finite number"):
        agent.feedback(d, float("nan"))
    with pytest.raises(TypeError, match="Decision"):
        agent.feedback({"action": 1}, 1.0)
    with pytest.raises(ValueError, match="non-finite log_prob"):
        agent.feedback(dataclasses.replace(d, log_prob=float("-inf")), 1.0)
    with pytest.raises(ValueError, match="discrete action"):
        agent.feedback(dataclasses.replace(d, action=16), 1.0)
    with pytest.raises(ValueError, match="observation must be 1"):
        agent.act(np.array([0.1, 0.2]))
    assert agent.buffer == state["buffer"] and agent.learned == 0


def test_decision_survives_a_log_round_trip():
    agent = make_agent(LearningConfig(), 0, "interactive")
    d = agent.act(OBS[20.0])
    again = Decision.from_dict(d.to_dict())
    assert again.action == d.action and again.log_prob == d.log_prob
    assert agent.feedback(again, 0.0)


def test_state_from_another_agent_or_preset_is_refused():
    c = LearningConfig()
    paper, interactive = make_agent(c, 0, "paper"), make_agent(c, 0, "interactive")
    with pytest.raises(ValueError, match="not a ppo state of agent 'interactive'"):
        interactive.load_state_dict(paper.state_dict())
    other = LearningConfig(interactive=dataclasses.replace(c.interactive, window=8))
    with pytest.raises(ValueError, match="other hyper-parameters"):
        make_agent(other, 0, "interactive").load_state_dict(interactive.state_dict())
    with pytest.raises(ValueError, match="not a thompson state"):
        make_agent(c, 0, "thompson").load_state_dict(make_agent(c, 0, "random").state_dict())


def test_bad_presets_and_names_are_config_errors():
    with pytest.raises(ConfigError, match="learning.interactive.epochs: 0 is out of range; allowed >= 1"):
        config_from_dict({"learning": {"interactive": {"window": 0, "epochs": 0}}})
    window = "learning.interactive.window, learning.interactive.update_every: a window of 8 must be 0 or >= "
    with pytest.raises(ConfigError, match=window):
        config_from_dict({"learning": {"interactive": {"window": 8, "update_every": 16}}})
    c = LearningConfig()  # the same preset built in code is refused by the agent
    c = dataclasses.replace(c, interactive=dataclasses.replace(c.interactive, window=8, update_every=16))
    with pytest.raises(ConfigError, match=window):
        make_agent(c, 0, "interactive")
    with pytest.raises(ConfigError, match="unknown agent 'ppo'"):
        make_agent(LearningConfig(), 0, "ppo")
    with pytest.raises(ConfigError, match="needs learning.action_space = 'discrete'"):
        make_agent(LearningConfig(action_space="continuous"), 0, "thompson")


def test_presets_load_from_toml_tables():
    cfg = config_from_dict({"learning": {"agent": "paper", "paper": {"lr": 0.001, "hidden": [32]}}})
    agent = make_agent(cfg.learning, 0)
    assert agent.name == "paper" and agent.preset.lr == 0.001
    assert agent.actor[0].out_features == 32
    assert cfg.learning.interactive == LearningConfig().interactive  # untouched
    # a partial [learning.interactive] table keeps the interactive defaults, not the paper ones
    cfg = config_from_dict({"learning": {"interactive": {"window": 32}}})
    expected = dataclasses.replace(LearningConfig().interactive, window=32)
    assert cfg.learning.interactive == expected and cfg.learning.interactive.lr != cfg.learning.paper.lr


def test_learned_mapping_rows_per_force():
    agent = make_agent(LearningConfig(), 0, "interactive")
    _run(agent, 60, np.random.default_rng(2))
    rows = agent.learned_mapping([5.0, 10.0, 15.0, 20.0])
    table = agent.policy_table([5.0, 10.0, 15.0, 20.0])
    for row, probs in zip(rows, table):
        assert row.action == int(np.argmax(probs))
        assert row.probability == pytest.approx(probs.max())
        assert 0.0 <= row.p_agree_est <= 1.0


def test_a_deferred_agent_builds_on_first_use_and_decides_like_a_fresh_one():
    from robopatient.learning.factory import DeferredAgent, deferred_agent
    c = LearningConfig()
    lazy = deferred_agent(c, 7, "interactive")
    assert isinstance(lazy, DeferredAgent) and lazy._agent is None
    assert lazy.state_dict() is None and lazy.seed == 7  # fresh: nothing built, nothing to save
    lazy.load_state_dict(None)
    eager = make_agent(c, 7, "interactive")
    obs = build_observation(10.0, None, c)
    assert lazy.act(obs).action == eager.act(obs).action  # built now, with the same seeded weights
    assert lazy._agent is not None and lazy.state_dict()["kind"] == "ppo"
    assert type(deferred_agent(c, 7, "thompson")).__name__ == "ThompsonAgent"  # no torch: built at once


def test_a_deferred_agent_given_a_state_takes_it_when_built():
    from robopatient.learning.factory import deferred_agent
    c = LearningConfig()
    trained = make_agent(c, 3, "interactive")
    obs = build_observation(15.0, None, c)
    for _ in range(5):
        trained.feedback(trained.act(obs), 1.0)
    saved = trained.state_dict()
    lazy = deferred_agent(c, 3, "interactive")
    lazy.load_state_dict(saved)
    assert lazy.state_dict() is saved  # not built yet: the pending state is what a checkpoint saves
    assert np.allclose(lazy.policy_table([15.0]), trained.policy_table([15.0]))
