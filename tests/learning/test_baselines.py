import numpy as np
import pytest

from robopatient.config import LearningConfig
from robopatient.learning import build_observation, make_agent

OBS = build_observation(10.0, 10.0, LearningConfig())


def test_random_is_uniform_and_never_updates():
    agent = make_agent(LearningConfig(), 0, "random")
    counts = np.zeros(16)
    for _ in range(3200):
        d = agent.act(OBS)
        counts[d.action] += 1
        assert agent.feedback(d, 1.0) is False
    assert counts.min() > 150 and counts.max() < 250
    assert np.allclose(agent.policy_table([5.0]), 1 / 16)


def test_random_continuous_table_is_the_cells_share_of_the_box():
    table = make_agent(LearningConfig(action_space="continuous"), 0, "random").policy_table([5.0])[0]
    # outer grid cells reach from the box edge half-way to the next level: 1/6 of each axis
    assert table.sum() == pytest.approx(1.0)
    # (the box edge -28.63 dB is 1/27 = -28.627 dB rounded)
    assert table[0, 0] == pytest.approx((1 / 6) ** 2, rel=1e-3) and table[1, 1] == pytest.approx((1 / 3) ** 2, rel=1e-3)


def test_thompson_probabilities_follow_the_posterior_without_touching_its_stream():
    agent = make_agent(LearningConfig(), 0, "thompson")
    for _ in range(40):
        d = agent.act(OBS)
        agent.feedback(d, 1.0 if d.action == 5 else 0.0)
    rng_state = agent.rng.bit_generator.state
    table = agent.policy_table([5.0, 20.0])
    assert agent.rng.bit_generator.state == rng_state
    assert np.allclose(table.sum(axis=(1, 2)), 1.0)
    assert table[0].reshape(-1).argmax() == 5 and table[0].reshape(-1)[5] > 0.5
    d = agent.act(OBS)
    assert d.probs.sum() == pytest.approx(1.0)


def test_no_answer_is_half_a_success():
    agent = make_agent(LearningConfig(), 0, "thompson")
    d = agent.act(OBS)
    agent.feedback(d, 0.5)
    assert agent.alpha[d.action] == pytest.approx(1.5) and agent.beta[d.action] == pytest.approx(1.5)


def test_baselines_do_not_load_torch():
    # A resumed thompson/random session must start without torch's seconds of import time.
    import subprocess
    import sys
    code = ("import sys; from robopatient.config import LearningConfig; import robopatient.learning as L; "
            "a = L.make_agent(LearningConfig(), 0, 'thompson'); a.feedback(a.act([0.0]), 1.0); "
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
