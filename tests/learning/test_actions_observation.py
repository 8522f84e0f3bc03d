import numpy as np
import pytest

from robopatient.answers import Answer
from robopatient.config import ConfigError, LearningConfig, config_from_dict
from robopatient.learning import action_space, build_observation, reward_for
from robopatient.learning.actions import amplitude_to_db


def test_discrete_index_order_matches_participant_tables():
    space = action_space(LearningConfig())
    assert space.n == 16 and space.shape == (4, 4)
    # index = amplitude level * 4 + pitch level, the order of p_agree[force][amplitude][pitch]
    assert space.values(0) == (1.0, 0.7)
    assert space.values(3) == (1.0, 1.3)
    assert space.values(4) == pytest.approx((1 / 3, 0.7))
    assert space.values(15) == pytest.approx((1 / 27, 1.3))
    with pytest.raises(ValueError, match="outside 0..15"):
        space.values(16)


def test_continuous_box_maps_corners_and_clips():
    space = action_space(LearningConfig(action_space="continuous"))
    amp, pitch = space.continuous_values(np.array([-1.0, -1.0]))
    assert pitch == pytest.approx(0.7) and amplitude_to_db(amp) == pytest.approx(-28.63)
    amp, pitch = space.continuous_values(np.array([5.0, 5.0]))  # clipped to the box
    assert pitch == pytest.approx(1.3) and amp == pytest.approx(1.0)


def test_grid_cells_of_continuous_actions():
    space = action_space(LearningConfig(action_space="continuous"))
    # the study's grid points sit at u = -1, -1/3, 1/3, 1 on both axes
    assert space.cell_of(np.array([-1.0, 1.0])) == 0  # pitch 0.7, 0 dB (amplitude 1)
    assert space.cell_of(np.array([1.0, -1.0])) == 15  # pitch 1.3, -28.6 dB
    assert space.cell_of(np.array([0.2, 0.2])) == 4 + 2  # amplitude 1/3, pitch 1.1
    amp_iv, pitch_iv = space.level_intervals()
    assert amp_iv[0][1] == np.inf and pitch_iv[0][0] == -np.inf


@pytest.mark.parametrize("kwargs, fragment", [
    ({"amplitudes": []}, r"learning.amplitudes: \[\] has 0 items; allowed at least 1 item"),
    ({"amplitudes": [1.0, 0.0]}, r"learning.amplitudes\[1\]: 0.0 is out of range"),
    ({"pitches": [-1.0]}, r"learning.pitches\[0\]: -1.0 is out of range"),
    ({"pitch_range": [0.7]}, "learning.pitch_range: .* allowed 2 items"),
])
def test_bad_action_config_is_refused_by_the_loader(kwargs, fragment):
    with pytest.raises(ConfigError, match=fragment):
        config_from_dict({"learning": kwargs})


def test_an_inverted_box_is_a_clear_error():
    with pytest.raises(ConfigError, match="learning.pitch_range: expected \\[low, high\\] with low < high"):
        action_space(config_from_dict({"learning": {"pitch_range": [1.3, 0.7]}}).learning)


def test_observation_modes_normalise_forces():
    c = LearningConfig()
    assert build_observation(5.0, None, c).tolist() == [-1.0]
    assert build_observation(20.0, 21.0, c).tolist() == [1.0]
    c = LearningConfig(observation="trigger_force")
    assert build_observation(5.0, 12.5, c).tolist() == [0.0]
    c = LearningConfig(observation="both")
    assert build_observation(5.0, 20.0, c).tolist() == [-1.0, 1.0]


def test_observation_needing_the_trigger_force_refuses_none():
    with pytest.raises(ValueError, match="needs the trigger force"):
        build_observation(10.0, None, LearningConfig(observation="both"))
    with pytest.raises(ValueError, match="finite"):
        build_observation(float("nan"), 10.0, LearningConfig())


def test_rewards_are_configurable():
    c = LearningConfig()
    assert [reward_for(a, c) for a in ("agree", "disagree", Answer.NONE)] == [1.0, 0.0, 0.5]
    c = LearningConfig(reward_agree=2.0, reward_disagree=-1.0, reward_no_answer=0.0)
    assert [reward_for(a, c) for a in ("agree", "disagree", Answer.NONE)] == [2.0, -1.0, 0.0]
    with pytest.raises(ValueError, match="answer must be"):
        reward_for("yes", c)
