"""The trainee screen's flow as an explicit state machine (no Qt, no engine: effects do the work).

Screens: START (choose a case or "surprise me") -> EXAM (face, gauge, map in practice) -> ANSWER
("where does it hurt?") -> DEBRIEF -> START. Events (FlowEvent) come from the trainee's touches
(CHOOSE, DONE, ANSWER, FINISH), from the exam engine's state (ENGINE_ANSWERING, ENGINE_DEBRIEF,
ENGINE_ABORTED) and from the idle timer (IDLE). TABLE (robopatient.transitions) names the target
of each (screen, event); its handler (HANDLERS) asks the effects (the controller) to act on the
engine and returns the screen the table allows; an event with no row is ignored (a late tap, a
stale engine state), so no screen can be left half-done.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from typing import Any, Protocol

from robopatient.transitions import Choice, Table


class Screen(str, enum.Enum):
    START = "start"
    EXAM = "exam"
    ANSWER = "answer"
    DEBRIEF = "debrief"


class FlowEvent(str, enum.Enum):
    CHOOSE = "choose"  # a case, or "" for the surprise
    DONE = "done"
    ANSWER = "answer"  # the region that hurts (None: no tenderness)
    FINISH = "finish"  # the trainee leaves the debrief
    ENGINE_ANSWERING = "engine_answering"
    ENGINE_DEBRIEF = "engine_debrief"
    ENGINE_ABORTED = "engine_aborted"
    IDLE = "idle"  # nobody at the kiosk for kiosk.idle_return_s


class FlowEffects(Protocol):
    def begin_exam(self, choice: str) -> bool:
        """Start a new exam for the case choice (a case name, or "" for the surprise); False: refused."""

    def finish_examining(self) -> None:
        """The trainee pressed Done: the engine stops examining and asks for the answer."""

    def give_answer(self, region: str | None) -> None:
        """The named region (None: "no tenderness")."""

    def end_exam(self) -> None:
        """Leave the current exam: an unfinished one is aborted (and logged as such)."""


def _on_choose(flow: "TraineeFlow", choice: str = "", **_: Any) -> Screen:
    return Screen.EXAM if flow.effects.begin_exam(choice) else Screen.START


def _on_done(flow: "TraineeFlow", **_: Any) -> Screen:
    flow.effects.finish_examining()
    return Screen.ANSWER


def _on_answer(flow: "TraineeFlow", region: str | None = None, **_: Any) -> Screen:
    flow.effects.give_answer(region)
    return Screen.DEBRIEF


def _to_answer(flow: "TraineeFlow", **_: Any) -> Screen:
    return Screen.ANSWER


def _to_debrief(flow: "TraineeFlow", **_: Any) -> Screen:
    return Screen.DEBRIEF


def _leave(flow: "TraineeFlow", **_: Any) -> Screen:
    flow.effects.end_exam()
    return Screen.START


Handler = Callable[..., Screen]
_S, _E = Screen, FlowEvent
BEGIN = Choice("BEGIN", "the exam if it starts, else the start screen", (_S.EXAM, _S.START))
# (screen, event, target, handler)
ROWS: list[tuple[Screen, FlowEvent, Screen | Choice[Screen], Handler]] = [
    (_S.START, _E.CHOOSE, BEGIN, _on_choose),
    (_S.EXAM, _E.DONE, _S.ANSWER, _on_done),
    (_S.EXAM, _E.ENGINE_ANSWERING, _S.ANSWER, _to_answer),  # e.g. the scripted trainee said done
    (_S.EXAM, _E.ENGINE_DEBRIEF, _S.DEBRIEF, _to_debrief),
    (_S.ANSWER, _E.ANSWER, _S.DEBRIEF, _on_answer),
    (_S.ANSWER, _E.ENGINE_DEBRIEF, _S.DEBRIEF, _to_debrief),
    (_S.DEBRIEF, _E.FINISH, _S.START, _leave),
    (_S.EXAM, _E.ENGINE_ABORTED, _S.START, _leave),  # the instructor aborted, or the engine failed
    (_S.ANSWER, _E.ENGINE_ABORTED, _S.START, _leave),
]
# An unattended kiosk must not stay on someone's exam.
ROWS += [(s, _E.IDLE, _S.START, _leave) for s in (_S.EXAM, _S.ANSWER, _S.DEBRIEF)]
TABLE: Table[Screen, FlowEvent] = Table([r[:3] for r in ROWS], initial=Screen.START)
HANDLERS: dict[tuple[Screen, FlowEvent], Handler] = {(r[0], r[1]): r[3] for r in ROWS}


class TraineeFlow:
    def __init__(self, effects: FlowEffects):
        self.effects = effects
        self.screen = Screen.START

    def handle(self, event: FlowEvent | str, **data: Any) -> bool:
        """Apply one event; True if it had a transition (the screen may be the same)."""
        source, event = self.screen, FlowEvent(event)
        handler = HANDLERS.get((source, event))
        if handler is None:
            return False
        target = handler(self, **data)
        TABLE.check(source, event, target)
        self.screen = target
        return True


class IdleTimer:
    """Time since the last sign of a trainee (a touch, force above the activity level)."""

    def __init__(self, timeout_s: float, now: float = 0.0):
        self.timeout_s = timeout_s
        self.last = now

    def touch(self, now: float) -> None:
        self.last = now

    def remaining(self, now: float) -> float:
        return self.timeout_s - (now - self.last)

    def expired(self, now: float) -> bool:
        return self.remaining(now) <= 0
