import json

import numpy as np
import pytest

from robopatient.answers import Answer
from robopatient.config import LearningConfig
from robopatient.learning import (
    ParametricParticipant,
    ParticipantFileError,
    SimulatedParticipant,
    action_space,
    load_participant,
    study_schedule,
)
from robopatient.learning.participants import participant_files
from robopatient.learning.simulate import normalisers


def _valid() -> dict:
    return {"schema": "robopatient.participant/1", "id": "T1", "voice": "male", "model": "additive",
            "forces_n": [5, 20], "amplitudes": [1, 0.333333], "pitches": [0.7, 1.3],
            "p_agree": [[[0.1, 0.2], [0.3, 0.4]], [[0.5, 0.6], [0.7, 0.8]]],
            "p_no_answer": 0.1, "force_schedule": [5, 20, 20]}


def _write(tmp_path, data) -> str:
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return str(path)


def test_all_shared_files_load_and_match_their_summaries(participants_dir):
    files = participant_files([participants_dir])
    assert len(files) == 12
    space = action_space(LearningConfig())
    for f in files:
        p = load_participant(f)
        assert isinstance(p, SimulatedParticipant)
        assert p.voice in ("male", "female") and len(p.force_schedule) == 120
        # our normalisers, computed from the table and schedule, equal the file's own numbers
        oracle, rand = normalisers(p, p.force_schedule, space)
        assert oracle == pytest.approx(p.oracle_p, abs=1e-9)
        assert rand == pytest.approx(p.random_p, abs=1e-9)


def test_grid_lookup_and_interpolation(tmp_path):
    p = load_participant(_write(tmp_path, _valid()))
    assert p.p_agree(20, 1 / 3, 1.3) == pytest.approx(0.8)  # 1/3 matches the file's 0.333333
    assert p.p_agree(12.5, 1.0, 0.7) == pytest.approx(0.3)  # half-way between 5 and 20 N
    assert p.p_agree(5, 1.0, 1.0) == pytest.approx(0.15)  # half-way in pitch
    assert p.p_agree(50, 1.0, 0.7) == pytest.approx(0.5)  # beyond the grid: the edge value


def test_answers_follow_the_model(tmp_path):
    p = load_participant(_write(tmp_path, _valid()))
    rng = np.random.default_rng(0)
    answers = [p.answer(20, 1 / 3, 1.3, rng) for _ in range(4000)]
    n_none = answers.count(Answer.NONE)
    assert n_none / 4000 == pytest.approx(0.1, abs=0.02)
    assert answers.count("agree") / (4000 - n_none) == pytest.approx(0.8, abs=0.03)


@pytest.mark.parametrize("change, field", [
    ({"schema": "robopatient.participant/2"}, "schema"),
    ({"id": None}, "id"),
    ({"voice": 3}, "voice"),
    ({"forces_n": []}, "forces_n"),
    ({"amplitudes": [1, -0.5]}, "amplitudes"),
    ({"p_agree": [[[0.1, 0.2]]]}, "p_agree"),
    ({"p_agree": [[[0.1, 1.2], [0.3, 0.4]], [[0.5, 0.6], [0.7, 0.8]]]}, "p_agree"),
    ({"p_agree": "high"}, "p_agree"),
    ({"p_no_answer": 1.0}, "p_no_answer"),
    ({"p_no_answer": "0.1"}, "p_no_answer"),
    ({"force_schedule": [5, 12]}, "force_schedule"),
    ({"oracle_p": 3}, "oracle_p"),
])
def test_bad_file_names_file_and_field(tmp_path, change, field):
    data = _valid()
    data.update(change)
    path = _write(tmp_path, data)
    with pytest.raises(ParticipantFileError) as e:
        load_participant(path)
    assert e.value.field == field
    assert path in str(e.value) and f"'{field}'" in str(e.value)


def test_missing_field_and_unreadable_files(tmp_path):
    data = _valid()
    del data["pitches"]
    with pytest.raises(ParticipantFileError, match="'pitches': missing"):
        load_participant(_write(tmp_path, data))
    with pytest.raises(ParticipantFileError, match="not valid JSON"):
        load_participant(_write(tmp_path, "{"))
    with pytest.raises(ParticipantFileError, match="cannot read"):
        load_participant(tmp_path / "absent.json")
    with pytest.raises(ParticipantFileError, match="JSON object"):
        load_participant(_write(tmp_path, "[1, 2]"))


def test_parametric_participant_prefers_what_it_is_told():
    p = ParametricParticipant(pitch_at=(0.7, 1.3), amplitude_db_at=(-28.63, 0.0), slope=6, lapse=0.1)
    assert p.force_schedule is None and isinstance(p, SimulatedParticipant)
    space = action_space(LearningConfig())
    best = {f: int(np.argmax([p.p_agree(f, *space.values(a)) for a in range(16)])) for f in (5, 20)}
    assert best == {5: 12, 20: 3}  # quiet and low at 5 N, loud and high at 20 N
    assert p.p_agree(5, 1 / 27, 0.7) == pytest.approx(0.95, abs=1e-3)  # 1 - lapse / 2 at the preference
    assert p.p_agree(20, 1 / 27, 0.7) == pytest.approx(0.05, abs=1e-3)  # far away: lapse / 2
    with pytest.raises(ValueError, match="lapse"):
        ParametricParticipant(lapse=1.5)


def test_study_schedule_has_blocks_of_ten():
    s = study_schedule([5, 10, 15, 20], np.random.default_rng(1))
    assert len(s) == 120
    blocks = [s[i:i + 10] for i in range(0, 120, 10)]
    assert all(len(set(b)) == 1 for b in blocks)
    assert sorted(b[0] for b in blocks) == [5] * 3 + [10] * 3 + [15] * 3 + [20] * 3
