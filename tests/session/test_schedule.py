"""Voice order, block schedule, familiarisation and seeds (session.schedule)."""

from __future__ import annotations

import dataclasses
from collections import Counter

import pytest

from robopatient.config import ConfigError, SessionConfig, config_from_dict
from robopatient.session.schedule import FAMILIARISATION, MAIN, build_plan, voice_order


def test_study_plan_has_the_studys_shape():
    plan = build_plan(SessionConfig(), "P3")
    assert len(plan) == 2 * (6 + 120)
    assert [t.seq for t in plan] == list(range(1, 253))
    for voice in ("male", "female"):
        fam = [t for t in plan if t.voice == voice and t.phase == FAMILIARISATION]
        main = [t for t in plan if t.voice == voice and t.phase == MAIN]
        assert [t.trial for t in fam] == list(range(1, 7)) and [t.trial for t in main] == list(range(1, 121))
        # The study's practice: tracks 1, 1, 2, 2, 3, 3 and the targets in cyclic order.
        assert [t.track for t in fam] == [1, 1, 2, 2, 3, 3]
        targets = [5.0, 10.0, 15.0, 20.0]
        k = targets.index(fam[0].target_n)
        assert [t.target_n for t in fam] == [targets[(k + i) % 4] for i in range(6)]
        # 12 blocks of 10, each one (track, target) pair, every pair once.
        blocks = [main[i:i + 10] for i in range(0, 120, 10)]
        pairs = [(b[0].track, b[0].target_n) for b in blocks]
        assert all({(t.track, t.target_n) for t in b} == {pairs[i]} for i, b in enumerate(blocks))
        assert sorted(pairs) == sorted((tr, f) for tr in (1, 2, 3) for f in targets)
        assert [b[0].block for b in blocks] == list(range(1, 13))
        assert main[60].before == ("break",) and all(not t.before for t in main if t.trial != 61)
    second = [t for t in plan if t.voice_index == 1]
    assert second[0].before == ("voice_switch", "familiarisation")
    assert plan[0].before == ("familiarisation",)


def test_voice_order_is_counterbalanced_by_participant_number():
    c = SessionConfig()
    assert voice_order(c, "P1") == ["male", "female"]
    assert voice_order(c, "P2") == ["female", "male"]
    assert voice_order(c, "S12") == ["female", "male"] and voice_order(c, "S7_b") == ["male", "female"]
    assert voice_order(dataclasses.replace(c, counterbalance=False), "P2") == ["male", "female"]
    assert voice_order(c, "P2", ["male", "female"]) == ["male", "female"]  # operator override


def test_bad_voice_order_and_participant_id_are_clear_errors():
    with pytest.raises(ConfigError, match="has no number"):
        voice_order(SessionConfig(), "alice")
    with pytest.raises(ConfigError, match="distinct voices of session.voices"):
        voice_order(SessionConfig(), "P1", ["male", "robot"])


def test_plan_is_seeded_per_participant_and_config_seed():
    a = build_plan(SessionConfig(), "P1")
    assert [t.to_dict() for t in a] == [t.to_dict() for t in build_plan(SessionConfig(), "P1")]
    assert [t.target_n for t in a] != [t.target_n for t in build_plan(SessionConfig(), "P3")]
    assert [t.target_n for t in a] != [t.target_n for t in build_plan(SessionConfig(seed=5), "P1")]
    # A voice keeps its schedule in either order: counterbalancing changes only the order.
    male_1 = [(t.track, t.target_n) for t in a if t.voice == "male"]
    b = build_plan(SessionConfig(), "P1", voices=["female", "male"])
    assert [(t.track, t.target_n) for t in b if t.voice == "male"] == male_1


def test_more_blocks_than_pairs_and_a_short_last_block():
    plan = build_plan(SessionConfig(voices=["male"], trials_per_voice=135, familiarisation_trials=0), "P1")
    main = [t for t in plan if t.phase == MAIN]
    assert len(main) == 135 and main[-1].block == 14
    counts = Counter((t.track, t.target_n) for t in main[:120])
    assert set(counts.values()) == {10}  # the first 12 blocks still use every pair once


@pytest.mark.parametrize("change, key", [
    (dict(trials_per_voice=0), "trials_per_voice"), (dict(block_size=0), "block_size"),
    (dict(targets_n=[]), "targets_n"), (dict(voices=["male", "male"]), "voices"),
    (dict(palpation_s=0.0), "palpation_s"), (dict(decision_s=-1.0), "decision_s"),
    (dict(answer_keys={"1": "yes"}), "answer_keys"), (dict(tracks=0), "tracks"),
])
def test_unusable_protocols_are_rejected_with_the_key(change, key):
    with pytest.raises(ConfigError, match=f"session.{key}"):
        config_from_dict({"session": change})
