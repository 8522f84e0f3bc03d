"""The one state-machine pattern: tables are checked when built, and the three machines' tables hold."""

from __future__ import annotations

import enum

import pytest

from robopatient.transitions import Choice, Table, TableError


class S(enum.Enum):
    A = "a"
    B = "b"
    C = "c"


class E(enum.Enum):
    GO = "go"
    BACK = "back"


def test_a_sound_table_answers_where_events_lead():
    t = Table([(S.A, E.GO, S.B), (S.B, E.GO, Choice("ON", "c unless back", (S.C, S.A))), (S.B, E.BACK, S.A)],
              initial=S.A, final=(S.C,))
    assert t.target(S.A, E.GO) is S.B and t.target(S.A, E.BACK) is None
    assert t.row(S.B, E.GO).targets == (S.C, S.A)
    t.check(S.B, E.GO, S.A)
    with pytest.raises(TableError, match="B on BACK -> C is not in the table"):
        t.check(S.B, E.BACK, S.C)
    with pytest.raises(TableError, match="a choice"):
        t.target(S.B, E.GO)
    assert "| B | GO | ON: C, A |" in t.markdown() and "- ON: c unless back." in t.markdown()


@pytest.mark.parametrize("rows, final, message", [
    ([(S.A, E.GO, S.B)], (S.B,), "unreachable from A: C"),
    ([(S.A, E.GO, S.B), (S.B, E.GO, S.C)], (), "no way out of C"),
    ([(S.A, E.GO, S.B), (S.B, E.GO, S.C), (S.C, E.GO, S.C)], (), "no way out of C"),  # a self-loop is no way out
    ([(S.A, E.GO, S.B), (S.A, E.GO, S.C)], (), "two rows"),
])
def test_a_broken_table_is_refused_when_built(rows, final, message):
    with pytest.raises(TableError, match=message):
        Table(rows, initial=S.A, final=final)


def test_the_study_exam_and_trainee_tables_name_every_handled_event():
    from robopatient.session import machine
    from robopatient.teaching.machine import TABLE as EXAM
    from robopatient.teaching.machine import ExamState
    from robopatient.ui.teach import flow

    assert set(machine.HANDLERS) == {(r.source, r.event) for r in machine.TABLE.rows}
    assert set(flow.HANDLERS) == {(r.source, r.event) for r in flow.TABLE.rows}
    assert machine.TABLE.final == {machine.State.END}
    assert EXAM.final == {ExamState.DEBRIEF, ExamState.ABORTED}
    # every trial state can be interrupted; every resting state can be paused
    for s in machine.TRIAL_STATES:
        assert machine.TABLE.row(s, machine.Event.LINK_LOST).targets == (machine.State.LEARN,)
    for s in machine.RESTING_STATES:
        assert machine.TABLE.row(s, machine.Event.PAUSE).targets == (machine.State.PAUSED,)


def test_the_study_machine_refuses_to_enter_a_state_its_table_does_not_name():
    from robopatient.session import machine

    m = machine.Machine.__new__(machine.Machine)  # only the entry check is exercised
    m._row = (machine.State.READY, machine.Event.TIMEOUT)  # READY times out into PALPATE only
    with pytest.raises(TableError, match="READY on TIMEOUT -> SELECT"):
        m._enter(machine.State.SELECT, 0.0)
