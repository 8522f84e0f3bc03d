"""The trainee screen's flow as an explicit state machine (no Qt, no engine: effects do the work).

Screens: START (choose a case or "surprise me") -> EXAM (face, gauge, map in practice) -> ANSWER
("where does it hurt?") -> DEBRIEF -> START. Events come from the trainee's touches ("choose",
"done", "answer", "finish"), from the exam engine's state ("engine_answering", "engine_debrief",
"engine_aborted") and from the idle timer ("idle"). TRANSITIONS maps (screen, event) to a handler
that asks the effects (the controller) to act on the engine and returns the next screen; an event
with no entry is ignored (a late tap, a stale engine state), so no screen can be left half-done.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from typing import Any, Protocol


class Screen(str, enum.Enum):
    START = "start"
    EXAM = "exam"
    ANSWER = "answer"
    DEBRIEF = "debrief"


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
TRANSITIONS: dict[tuple[Screen, str], Handler] = {
    (Screen.START, "choose"): _on_choose,
    (Screen.EXAM, "done"): _on_done,
    (Screen.EXAM, "engine_answering"): _to_answer,  # e.g. the scripted trainee said done
    (Screen.EXAM, "engine_debrief"): _to_debrief,
    (Screen.ANSWER, "answer"): _on_answer,
    (Screen.ANSWER, "engine_debrief"): _to_debrief,
    (Screen.DEBRIEF, "finish"): _leave,
    (Screen.EXAM, "engine_aborted"): _leave,  # the instructor aborted, or the engine failed
    (Screen.ANSWER, "engine_aborted"): _leave,
}
for _s in (Screen.EXAM, Screen.ANSWER, Screen.DEBRIEF):
    TRANSITIONS[(_s, "idle")] = _leave  # an unattended kiosk must not stay on someone's exam


class TraineeFlow:
    def __init__(self, effects: FlowEffects):
        self.effects = effects
        self.screen = Screen.START

    def handle(self, event: str, **data: Any) -> bool:
        """Apply one event; True if it had a transition (the screen may be the same)."""
        handler = TRANSITIONS.get((self.screen, event))
        if handler is None:
            return False
        self.screen = handler(self, **data)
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
