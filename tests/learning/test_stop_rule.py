import pytest

from robopatient.answers import Answer
from robopatient.config import ConfigError, LearningConfig
from robopatient.learning import StopRule


def test_eight_agree_in_last_ten():
    rule = StopRule.from_config(LearningConfig())
    answers = ["agree"] * 7 + ["disagree", Answer.NONE]  # 7 of 9
    assert not any(rule.record(a) for a in answers)
    assert rule.record("agree")  # 8 of the last 10
    assert rule.met_at == 10
    assert rule.record("disagree")  # stays met


def test_old_answers_leave_the_window():
    rule = StopRule(window=10, min_agree=8)
    for a in ["agree"] * 7 + ["disagree"] * 3 + ["agree"] * 4:
        rule.record(a)
    # last 10: 3 agree, 3 disagree, 4 agree = 7
    assert not rule.met and rule.agrees_in_window == 7
    # only when the disagrees fall out: 2 disagree + 8 agree at trial 18
    assert [rule.record("agree") for _ in range(4)] == [False, False, False, True]
    assert rule.met_at == 18


def test_configurable_and_validated():
    rule = StopRule.from_config(LearningConfig(stop_window=3, stop_min_agree=2))
    rule.record("agree")
    assert rule.record("agree")
    with pytest.raises(ConfigError, match="min_agree <= window"):
        StopRule(window=5, min_agree=6)
    with pytest.raises(ValueError, match="answer must be"):
        rule.record("1")


def test_state_round_trip():
    rule = StopRule()
    for a in ["agree", "disagree", Answer.NONE, "agree"]:
        rule.record(a)
    copy = StopRule(window=3, min_agree=1)
    copy.load_state_dict(rule.state_dict())
    for a in ["agree"] * 6:
        assert copy.record(a) == rule.record(a)
    assert copy.met_at == rule.met_at == 10
