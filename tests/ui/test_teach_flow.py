"""The trainee screen's flow (no Qt): transitions, effects, late events ignored, the idle timer."""

from __future__ import annotations

import pytest

from robopatient.ui.teach.flow import HANDLERS, TABLE, IdleTimer, Screen, TraineeFlow


class Effects:
    def __init__(self, accept: bool = True):
        self.accept = accept
        self.calls: list[tuple] = []

    def begin_exam(self, choice: str) -> bool:
        self.calls.append(("begin", choice))
        return self.accept

    def finish_examining(self) -> None:
        self.calls.append(("done",))

    def give_answer(self, region) -> None:
        self.calls.append(("answer", region))

    def end_exam(self) -> None:
        self.calls.append(("end",))


def test_a_whole_exam_by_touch():
    fx = Effects()
    flow = TraineeFlow(fx)
    assert flow.handle("choose", choice="appendicitis") and flow.screen is Screen.EXAM
    assert flow.handle("done") and flow.screen is Screen.ANSWER
    assert flow.handle("answer", region="right_iliac") and flow.screen is Screen.DEBRIEF
    assert flow.handle("finish") and flow.screen is Screen.START
    assert fx.calls == [("begin", "appendicitis"), ("done",), ("answer", "right_iliac"), ("end",)]


def test_a_refused_start_stays_on_the_start_screen():
    flow = TraineeFlow(Effects(accept=False))
    assert flow.handle("choose", choice="")
    assert flow.screen is Screen.START


def test_engine_states_move_the_screen_without_touches():
    fx = Effects()
    flow = TraineeFlow(fx)
    flow.handle("choose", choice="")
    assert flow.handle("engine_answering") and flow.screen is Screen.ANSWER
    assert flow.handle("engine_debrief") and flow.screen is Screen.DEBRIEF
    assert fx.calls == [("begin", "")]  # the engine moved itself: nothing asked of it


@pytest.mark.parametrize("event", ["done", "answer", "finish", "idle", "engine_debrief", "engine_aborted"])
def test_late_or_stray_events_on_the_start_screen_do_nothing(event):
    fx = Effects()
    flow = TraineeFlow(fx)
    assert not flow.handle(event)
    assert flow.screen is Screen.START and fx.calls == []


def test_a_second_answer_or_a_late_done_is_ignored():
    fx = Effects()
    flow = TraineeFlow(fx)
    for e, kw in (("choose", {"choice": "x"}), ("done", {}), ("answer", {"region": "umbilical"})):
        flow.handle(e, **kw)
    assert not flow.handle("answer", region="epigastric") and not flow.handle("done")
    assert fx.calls.count(("answer", "umbilical")) == 1 and ("answer", "epigastric") not in fx.calls


@pytest.mark.parametrize("screen", [Screen.EXAM, Screen.ANSWER, Screen.DEBRIEF])
def test_idle_returns_to_start_from_every_exam_screen_and_ends_the_exam(screen):
    fx = Effects()
    flow = TraineeFlow(fx)
    flow.screen = screen
    assert flow.handle("idle") and flow.screen is Screen.START
    assert fx.calls == [("end",)]


def test_an_aborted_exam_returns_to_start():
    fx = Effects()
    flow = TraineeFlow(fx)
    flow.handle("choose", choice="x")
    assert flow.handle("engine_aborted") and flow.screen is Screen.START and fx.calls[-1] == ("end",)


def test_every_transition_lands_on_a_screen():
    fx = Effects()
    for (screen, event), handler in HANDLERS.items():
        flow = TraineeFlow(fx)
        flow.screen = screen
        target = handler(flow)
        assert isinstance(target, Screen) and target in TABLE.row(screen, event).targets, (screen, event)


def test_idle_timer():
    t = IdleTimer(30.0, now=100.0)
    assert not t.expired(129.0) and t.remaining(110.0) == pytest.approx(20.0)
    t.touch(125.0)
    assert not t.expired(150.0) and t.expired(155.0)
