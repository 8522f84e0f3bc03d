import numpy as np

from robopatient.analysis import quality as q
from robopatient.analysis.loading import load_paths
from robopatient.analysis.summary import summarise
from robopatient.config import Config


def _warnings(root, strict=True):
    return summarise(load_paths([root], strict=strict), Config()).warnings


def _kinds(warnings, session):
    return {w.kind: w.trials for w in warnings if w.session == session}


def test_each_problem_of_the_synthetic_study_is_flagged(study):
    w = _warnings(study)
    female = _kinds(w, "S1_Female")
    assert female[q.MOSTLY_MISSING] == (1, 2, 4, 5, 7, 9, 10)
    assert female[q.FLAT] == (4,)
    assert female[q.RESTING] == (5,)
    male = _kinds(w, "S1_Male")
    assert male == {q.SHORT: (2,), q.ANSWER_WITHOUT_SOUND: (3,)}
    assert _kinds(w, "S1_Male_Pilot") == {}  # clean data: no warnings
    assert any("7 of 10 answers are missing" in x.message for x in w)


def test_a_tare_offset_is_told_apart_from_contact_at_the_start(tmp_path, synth):
    offset = synth.ramp(1000, 100, 30) + 2.5  # never back on the 1 N floor
    synth.write_voice(tmp_path, 2, "Male", [(1, 5, 1, 1.0, 0.7, "1")], {1: offset})
    kinds = _kinds(_warnings(tmp_path), "S2_Male")
    assert kinds[q.NEVER_AT_FLOOR] == (1,)
    assert q.RESTING not in kinds  # it starts above the floor too, but that is the offset


def test_unreadable_trace_in_lenient_mode_is_a_warning(study):
    (study / "S1" / "Male" / "T7 S1.txt").write_text("Time   Palpation Force\n0.0 1.0\n0.1")
    w = _kinds(_warnings(study, strict=False), "S1_Male")
    assert q.UNREADABLE in w
    s = summarise(load_paths([study], strict=False), Config())
    row = next(r for r in s.records if r.session == "S1_Male" and r.trial == 7)
    assert not row.has_trace and row.reached is None and np.isnan(row.max_force_n)
    assert all(u["trial"] != 7 for u in s.unreached if u["session"] == "S1_Male")
