"""The trial protocol as an explicit state machine, driven by force frames, inputs and a clock.

States (State), events (Event) and transitions (TABLE: rows of (state, event, target), at the end
of this module, checked when it loads: robopatient.transitions) are data; each row's handler does
the side work of one transition and enters its target (a `Choice` when what happened decides;
entering a state the row does not name is refused). Events:

- TIMEOUT: the state's deadline passed (timed states: tare has none, learn and paused wait);
- CROSS: a frame of the palpation window reached the target (found per frame, in `feed`);
- ANSWER, PAUSE, RESUME, ABORT, LINK_LOST, LINK_BACK, TARED: `Input`s;
- PLANNED / COMMITTED: the worker finished preparing the next attempt / committing one;
- START (the engine begins), FAIL (a worker job failed: the session ends).

One trial: ready (ready_s) -> palpate (palpation_s; the sound fires on the first frame whose
filtered total reaches the target -> trigger, bar red, until the window ends) -> select
(decision_s; the first answer counts, later ones are logged) -> learn (the worker gives the
reward to the agent, writes the logs, prepares the next attempt) -> next. Before some trials:
voice_switch (voice_break_s), familiarisation (a practice prompt), break (break_s). A trial that
never reaches the target skips select and does not train (repeated if repeat_unreached). A link
loss, operator pause or abort during a trial makes it invalid: it is logged, then repeated once
the session continues; paused waits for the link and/or the operator.

The machine does no I/O: it calls an `Effects` object (the engine) to play sounds and cues,
start a tare, hand work to the worker and report events. Times are host-clock seconds; a state
entered on a timeout starts at the deadline, not at the moment it was noticed, so the protocol
timing is exact on a coarse virtual-clock step too.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Protocol

import numpy as np

from robopatient.answers import Answer
from robopatient.config import SessionConfig
from robopatient.session.schedule import MAIN, PlannedTrial
from robopatient.session.seams import SoundHandle
from robopatient.transitions import Choice, Table

if TYPE_CHECKING:
    from robopatient.learning import Decision
    from robopatient.signal import ForceBlock


class State(enum.StrEnum):  # prints as its value: logs, JSON and screens show "select"
    IDLE = "idle"
    TARE = "tare"
    FAMILIARISATION = "familiarisation"
    READY = "ready"
    PALPATE = "palpate"
    TRIGGER = "trigger"
    SELECT = "select"
    LEARN = "learn"
    BREAK = "break"
    VOICE_SWITCH = "voice_switch"
    PAUSED = "paused"
    END = "end"


class Event(str, enum.Enum):
    START = "start"
    TARED = "tared"
    PLANNED = "planned"
    COMMITTED = "committed"
    TIMEOUT = "timeout"
    CROSS = "cross"
    ANSWER = "answer"
    PAUSE = "pause"
    RESUME = "resume"
    ABORT = "abort"
    LINK_LOST = "link_lost"
    LINK_BACK = "link_back"
    FAIL = "fail"


TRIAL_STATES = (State.READY, State.PALPATE, State.TRIGGER, State.SELECT)
RESTING_STATES = (State.TARE, State.FAMILIARISATION, State.BREAK, State.VOICE_SWITCH)
# Sample phase codes, logged with every force sample of a trial.
PHASES = {State.READY: "ready", State.PALPATE: "palpate", State.TRIGGER: "trigger", State.SELECT: "select"}

PROMPTS = {
    State.IDLE: "", State.TARE: "Please do not touch the patient",
    State.FAMILIARISATION: "Practice trials", State.READY: "Get ready", State.PALPATE: "Palpate",
    State.TRIGGER: "Palpate", State.SELECT: "Select: agree or disagree", State.LEARN: "",
    State.BREAK: "Break", State.VOICE_SWITCH: "Break - a new voice follows",
    State.PAUSED: "Paused", State.END: "The session is over - thank you",
}

# Cues played on entering (first) and leaving (second) a resting state.
CUES = {State.BREAK: ("break_start", "break_end"), State.VOICE_SWITCH: ("voice_break_start", "break_end")}

@dataclass(frozen=True)
class Input:
    """Something that happened at host time `t`: an answer key, an operator command, a link change."""

    t: float
    kind: Event  # ANSWER, PAUSE, RESUME, ABORT, LINK_LOST, LINK_BACK, TARED
    key: str = ""  # answer: the key as typed
    value: Answer | None = None  # answer: agree or disagree (None for other inputs)
    message: str = ""


@dataclass
class Planned:
    """What the worker prepared for one attempt before it starts."""

    index: int  # into the plan
    attempt: int
    decision: Decision | None = None  # None for familiarisation or acting at the crossing
    amplitude: float | None = None
    pitch: float | None = None
    variant: int | None = None  # player variant id; None: choose at the crossing


@dataclass
class Crossing:
    seq: int
    t_device_s: float
    t_host_s: float
    force_n: float


@dataclass
class Attempt:
    """One attempt as it runs; handed to the worker when it ends."""

    trial: PlannedTrial
    attempt: int
    planned: Planned
    t_ready: float
    t_palpate: float = float("nan")
    t_end: float = float("nan")
    samples: list[tuple[ForceBlock, int, int, str]] = field(default_factory=list)  # (block, i, j, phase)
    crossing: Crossing | None = None
    sound: SoundHandle | None = None  # the player's handle of the pain sound
    t_sound_call: float = float("nan")
    decision: Decision | None = None
    amplitude: float | None = None
    pitch: float | None = None
    variant: int | None = None
    answer: Input | None = None
    later_answers: list[Input] = field(default_factory=list)
    early_answers: list[Input] = field(default_factory=list)
    flags: list[str] = field(default_factory=list)
    valid: bool = True

    @property
    def counted_answer(self) -> Answer:
        """The answer that counts: the first one in the decision window, else NONE."""
        return self.answer.value if self.answer is not None and self.answer.value else Answer.NONE

    @property
    def learns(self) -> bool:
        """Does this attempt train the agent: a valid main trial whose sound played."""
        return self.valid and self.trial.phase == MAIN and self.crossing is not None


class Effects(Protocol):
    """What the machine asks of the engine."""

    def play(self, record: Attempt, t: float) -> SoundHandle: ...  # the pain sound, now
    def choose_at_crossing(self, record: Attempt, force_n: float) -> None: ...  # sets decision, variant
    def cue(self, name: str, t: float) -> None: ...
    def tare(self, t: float) -> None: ...
    def prepare(self, index: int, attempt: int) -> None: ...  # async -> Machine.handle("planned")
    def commit(self, record: Attempt, next_pos: tuple[int, int] | None) -> None: ...  # async -> "committed"
    def event(self, kind: str, t: float, **data: Any) -> None: ...


class Machine:
    def __init__(self, config: SessionConfig, plan: list[PlannedTrial], effects: Effects,
                 start: tuple[int, int] | None = (0, 1)):
        self.config = config
        self.plan = plan
        self.fx = effects
        self.state = State.IDLE
        self.deadline: float | None = None
        self.entered = 0.0
        self.position = start  # (index into plan, attempt) of the next attempt; None: all done
        self.record: Attempt | None = None
        self.planned: Planned | None = None
        self.last_answer: Answer | None = None  # of the last judged trial (None before the first)
        self.force_n = float("nan")
        self.link_up = True
        self.hold = ""  # operator pause requested ("" = none)
        self.paused_reason = ""
        self.aborted = False
        self.error = ""
        self._tared = False
        self._before: list[str] = []  # resting states still due before the next trial
        self._resume_to: tuple[State, float | None] | None = None  # paused resting state, time left
        self._row: tuple[State, Event] | None = None  # the transition being handled

    # ---------------------------------------------------------------- driving

    def _running(self) -> Attempt:
        """The attempt a trial-state handler works on (the table calls them only during one)."""
        if self.record is None:
            raise RuntimeError(f"no attempt is running in state {self.state.value}")
        return self.record

    @property
    def current(self) -> PlannedTrial | None:
        """The trial running now, or the next one."""
        if self.record is not None:
            return self.record.trial
        return self.plan[self.position[0]] if self.position is not None else None

    def handle(self, event: Event | str, t: float, **data: Any) -> None:
        """Fire `event` at host time t (after any timeouts due by then)."""
        self.advance_time(t)
        self._dispatch(Event(event), t, **data)

    def _dispatch(self, event: Event, t: float, **data: Any) -> None:
        if event is Event.LINK_LOST:
            self.link_up = False
        elif event is Event.LINK_BACK:
            self.link_up = True
        handler = HANDLERS.get((self.state, event))
        if handler is None:  # not handled in this state (a link change only updates the flag above)
            return
        outer, self._row = self._row, (self.state, event)
        try:
            handler(self, t, **data)
        finally:
            self._row = outer

    def advance_time(self, t: float) -> None:
        """Fire every timeout due by t, in order."""
        while self.deadline is not None and t >= self.deadline:
            d = self.deadline
            self.deadline = None
            self._dispatch(Event.TIMEOUT, d)

    def feed(self, block: ForceBlock | None, inputs: list[Input], now: float) -> None:
        """Process a ForceBlock (or None) and inputs, merged in time order, then time up to now."""
        i, n = 0, (len(block) if block is not None else 0)
        for inp in sorted(inputs, key=lambda x: x.t):
            if block is not None and n:
                j = i + int(np.searchsorted(block.t_host_s[i:], inp.t, side="right"))
                self._frames(block, i, j)
                i = j
            self.handle(inp.kind, inp.t, inp=inp)
        if block is not None and n:
            self._frames(block, i, n)
            self.force_n = float(block.filtered_n[-1])
        self.advance_time(now)

    def _frames(self, block: ForceBlock, i: int, j: int) -> None:
        """Frames i..j-1, split at deadlines so each frame is judged in the state it arrived in."""
        while i < j:
            self.advance_time(float(block.t_host_s[i]))
            k = j  # after advance_time the deadline (if any) is later than frame i: k > i
            if self.deadline is not None:
                k = i + int(np.searchsorted(block.t_host_s[i:j], self.deadline, side="left"))
            rec = self.record
            if rec is not None and self.state in PHASES:
                if self.state == State.PALPATE:
                    f = block.filtered_n[i:k]
                    hits = np.flatnonzero((block.t_host_s[i:k] >= rec.t_palpate) & (f >= rec.trial.target_n))
                    if len(hits):
                        c = i + int(hits[0])
                        rec.samples.append((block, i, c + 1, PHASES[State.PALPATE]))
                        self._dispatch(Event.CROSS, float(block.t_host_s[c]), crossing=Crossing(
                            int(block.seq[c]), float(block.t_device_s[c]), float(block.t_host_s[c]),
                            float(block.filtered_n[c])))
                        i = c + 1
                        continue
                rec.samples.append((block, i, k, PHASES[self.state]))
            i = k

    # ---------------------------------------------------------------- state entry

    def _enter(self, state: State, t: float, duration: float | None = None) -> None:
        if self._row is not None:
            TABLE.check(*self._row, state)
        self.state = state
        self.entered = t
        self.deadline = None if duration is None else t + duration
        self.fx.event("state", t, state=state.value, seq=self.current.seq if self.current else None,
                      attempt=self.record.attempt if self.record else None)

    def _go_next(self, t: float) -> None:
        """After a commit, a tare or a pause: the next resting state, the next trial, or the end."""
        if self.aborted or self.position is None:
            if self.position is None and not self.aborted:
                self.fx.cue("session_end", t)
            self._enter(State.END, t)
            return
        if not self.link_up or self.hold:
            self.paused_reason = self.hold or "link lost"
            self._enter(State.PAUSED, t)
            return
        if self.planned is None or (self.planned.index, self.planned.attempt) != self.position:
            self.fx.prepare(*self.position)  # e.g. after a failed start: ask again, wait in learn
            self._enter(State.LEARN, t)
            return
        if self._before:
            self._rest(self._before.pop(0), t)
            return
        trial = self.plan[self.planned.index]
        self.record = Attempt(trial, self.planned.attempt, self.planned, t)
        self.planned = None
        self._enter(State.READY, t, self.config.ready_s)

    def _rest(self, what: str, t: float, remaining: float | None = None) -> None:
        c = self.config
        state, duration = {"break": (State.BREAK, c.break_s),
                           "voice_switch": (State.VOICE_SWITCH, c.voice_break_s),
                           "familiarisation": (State.FAMILIARISATION, c.familiarisation_intro_s)}[what]
        if state in CUES and remaining is None:  # a break resumed after a pause goes on silently
            self.fx.cue(CUES[state][0], t)
        self._enter(state, t, duration if remaining is None else remaining)

    # ---------------------------------------------------------------- handlers

    def _on_start(self, t: float, **_: Any) -> None:
        self._enter(State.TARE, t)
        if self.position is not None:
            self.fx.prepare(*self.position)
        self._begin_tare(t)

    def _begin_tare(self, t: float) -> None:
        self._tared = False
        if self.config.tare_at_start:
            self.fx.tare(t)
        else:  # no tare to wait for: as if it were done
            self._dispatch(Event.TARED, t)

    def _on_tared(self, t: float, **_: Any) -> None:
        self._tared = True
        if self.planned is not None or self.position is None:
            self._go_next(t)

    def _on_tare_planned(self, t: float, planned: Planned, **_: Any) -> None:
        self._set_planned(planned)
        if self._tared:
            self._go_next(t)

    def _on_planned(self, t: float, planned: Planned, **_: Any) -> None:
        """Prepared while paused (e.g. during a tare): keep it for when the session goes on."""
        self._set_planned(planned)

    def _set_planned(self, planned: Planned | None) -> None:
        self.planned = planned
        if planned is not None and planned.attempt == 1:
            self._before = list(self.plan[planned.index].before)

    def _on_rest_over(self, t: float, **_: Any) -> None:
        if self.state in CUES:
            self.fx.cue(CUES[self.state][1], t)
        self._go_next(t)

    def _on_palpation_start(self, t: float, **_: Any) -> None:
        self._running().t_palpate = t
        self.fx.cue("palpation_start", t)
        self._enter(State.PALPATE, t, self.config.palpation_s)

    def _on_cross(self, t: float, crossing: Crossing, **_: Any) -> None:
        rec = self._running()
        rec.crossing = crossing
        planned = rec.planned
        if planned.variant is None:
            self.fx.choose_at_crossing(rec, crossing.force_n)
        else:
            rec.decision, rec.amplitude, rec.pitch, rec.variant = (planned.decision, planned.amplitude,
                                                                  planned.pitch, planned.variant)
        rec.t_sound_call = t
        rec.sound = self.fx.play(rec, t)
        self.fx.event("trigger", t, seq=rec.trial.seq, attempt=rec.attempt, frame=crossing.seq,
                      t_device_s=crossing.t_device_s, force_n=crossing.force_n, amplitude=rec.amplitude,
                      pitch=rec.pitch)
        if self._row is not None:
            TABLE.check(*self._row, State.TRIGGER)
        self.state = State.TRIGGER  # the same palpation window: the deadline stays
        self.fx.event("state", t, state=State.TRIGGER.value, seq=rec.trial.seq, attempt=rec.attempt)

    def _on_unreached(self, t: float, **_: Any) -> None:
        rec = self._running()
        rec.flags.append("unreached")
        rec.decision, rec.amplitude, rec.pitch = rec.planned.decision, rec.planned.amplitude, rec.planned.pitch
        if self.config.repeat_unreached:
            rec.valid = False
            rec.flags.append("repeated")
        self._finish(t)

    def _on_select_start(self, t: float, **_: Any) -> None:
        self._enter(State.SELECT, t, self.config.decision_s)

    def _on_answer(self, t: float, inp: Input, **_: Any) -> None:
        rec = self._running()
        if rec.answer is None:
            rec.answer = inp
            self.fx.event("answer", t, seq=rec.trial.seq, key=inp.key, answer=inp.value, counted=True)
        else:
            rec.later_answers.append(inp)
            self.fx.event("answer", t, seq=rec.trial.seq, key=inp.key, answer=inp.value, counted=False)

    def _on_stray_answer(self, t: float, inp: Input, **_: Any) -> None:
        if self.record is not None:
            self.record.early_answers.append(inp)
        self.fx.event("answer", t, key=inp.key, answer=inp.value, counted=False, state=self.state.value,
                      seq=self.record.trial.seq if self.record else None)

    def _on_decided(self, t: float, **_: Any) -> None:
        self._finish(t)

    def _finish(self, t: float) -> None:
        rec = self._running()
        rec.t_end = t
        if rec.early_answers:
            rec.flags.append("early_key")
        if rec.later_answers:
            rec.flags.append("later_keys")
        if rec.valid and rec.crossing is not None:
            self.last_answer = rec.counted_answer
        index = rec.trial.seq - 1
        if rec.valid:
            next_pos = (index + 1, 1) if index + 1 < len(self.plan) else None
        else:
            next_pos = (index, rec.attempt + 1)
        self.position = next_pos
        self.record = None
        self._enter(State.LEARN, t)
        self.fx.commit(rec, next_pos)

    def _on_committed(self, t: float, planned: Planned | None = None, **_: Any) -> None:
        self._set_planned(planned)
        self._go_next(t)

    def _on_interrupt(self, t: float, inp: Input | None = None, **_: Any) -> None:
        kind = Event(inp.kind) if inp is not None else Event.ABORT
        reason = {Event.LINK_LOST: "disconnect", Event.PAUSE: "paused", Event.ABORT: "aborted"}[kind]
        if inp is not None and kind is Event.PAUSE:
            self.hold = inp.message or "paused by the operator"
        if kind is Event.ABORT:
            self.aborted = True
        rec = self._running()
        rec.valid = False
        rec.flags.append(reason)
        rec.decision = rec.decision or rec.planned.decision
        rec.amplitude = rec.amplitude if rec.amplitude is not None else rec.planned.amplitude
        rec.pitch = rec.pitch if rec.pitch is not None else rec.planned.pitch
        self._finish(t)

    def _on_suspend(self, t: float, inp: Input | None = None, **_: Any) -> None:
        """A link loss or pause in a resting state: keep the time left and wait."""
        if inp is not None and inp.kind == Event.PAUSE:
            self.hold = inp.message or "paused by the operator"
        remaining = None if self.deadline is None else max(0.0, self.deadline - t)
        self._resume_to = (self.state, remaining)
        self.paused_reason = self.hold or "link lost"
        self._enter(State.PAUSED, t)

    def _on_unpause(self, t: float, inp: Input | None = None, **_: Any) -> None:
        if inp is not None and inp.kind == Event.RESUME:
            self.hold = ""
        if self.hold or not self.link_up:
            self.paused_reason = self.hold or "link lost"
            return
        self.paused_reason = ""
        resume_to, self._resume_to = self._resume_to, None
        if resume_to is None:
            self._go_next(t)
        elif resume_to[0] == State.TARE:
            self._enter(State.TARE, t)
            self._begin_tare(t)
        else:
            what = {State.BREAK: "break", State.VOICE_SWITCH: "voice_switch",
                    State.FAMILIARISATION: "familiarisation"}[resume_to[0]]
            self._rest(what, t, resume_to[1])

    def _on_hold(self, t: float, inp: Input | None = None, **_: Any) -> None:
        """Pause outside a trial and a resting state (learn, tare...): pause before what comes next."""
        if self.state == State.END:
            return
        self.hold = (inp.message if inp else "") or "paused by the operator"
        if self.state == State.PAUSED:
            self.paused_reason = self.hold

    def _on_release(self, t: float, **_: Any) -> None:
        self.hold = ""

    def _on_abort(self, t: float, **_: Any) -> None:
        if self.state == State.END:
            return
        self.aborted = True
        if self.state != State.LEARN:  # in learn, the commit in progress ends the session
            self._enter(State.END, t)

    def _on_fail(self, t: float, message: str = "", **_: Any) -> None:
        self.error = message
        self.aborted = True
        self.record = None
        self._enter(State.END, t)

    # LINK_LOST / LINK_BACK / TARED with no row only update the flags (in _dispatch); the engine
    # logs link changes as events.


# Where the session goes after a commit, a tare or a pause (Machine._go_next).
NEXT = (State.END, State.PAUSED, State.LEARN, State.BREAK, State.VOICE_SWITCH, State.FAMILIARISATION, State.READY)
NEXT_RULE = ("end when the plan is done or aborted; paused while the link is down or the operator holds; "
             "learn until the next attempt is prepared; a break, voice switch or familiarisation due; else ready")
GO_ON = Choice("NEXT", NEXT_RULE, NEXT)
AFTER_TARE = Choice("AFTER_TARE", "stays until the next attempt is prepared (and the tare done), then NEXT",
                    (State.TARE, *NEXT))
UNPAUSE = Choice("UNPAUSE", "stays while still held or without the link; else back to the paused tare or "
                 "resting state (with the time it had left), else NEXT", (State.PAUSED, State.TARE, *NEXT))
Handler = Callable[..., None]
_S, _E, _M = State, Event, Machine
# (state, event, target, handler): the handler is a Machine method, called as handler(machine, t, **data).
ROWS: list[tuple[State, Event, State | Choice[State], Handler]] = [
    (_S.IDLE, _E.START, _S.TARE, _M._on_start),
    (_S.TARE, _E.TARED, AFTER_TARE, _M._on_tared),
    (_S.TARE, _E.PLANNED, AFTER_TARE, _M._on_tare_planned),
    (_S.FAMILIARISATION, _E.TIMEOUT, GO_ON, _M._on_rest_over),
    (_S.BREAK, _E.TIMEOUT, GO_ON, _M._on_rest_over),
    (_S.VOICE_SWITCH, _E.TIMEOUT, GO_ON, _M._on_rest_over),
    (_S.READY, _E.TIMEOUT, _S.PALPATE, _M._on_palpation_start),
    (_S.PALPATE, _E.CROSS, _S.TRIGGER, _M._on_cross),
    (_S.PALPATE, _E.TIMEOUT, _S.LEARN, _M._on_unreached),
    (_S.TRIGGER, _E.TIMEOUT, _S.SELECT, _M._on_select_start),
    (_S.SELECT, _E.ANSWER, _S.SELECT, _M._on_answer),
    (_S.SELECT, _E.TIMEOUT, _S.LEARN, _M._on_decided),
    (_S.LEARN, _E.COMMITTED, GO_ON, _M._on_committed),
    (_S.LEARN, _E.PLANNED, GO_ON, _M._on_committed),
    (_S.PAUSED, _E.RESUME, UNPAUSE, _M._on_unpause),
    (_S.PAUSED, _E.LINK_BACK, UNPAUSE, _M._on_unpause),
]
ROWS += [(s, e, _S.LEARN, _M._on_interrupt) for s in TRIAL_STATES for e in (_E.LINK_LOST, _E.PAUSE, _E.ABORT)]
ROWS += [(s, e, _S.PAUSED, _M._on_suspend) for s in RESTING_STATES for e in (_E.LINK_LOST, _E.PAUSE)]
# Events handled alike in every other state: a stray answer is logged, a pause outside a trial or
# a resting state holds before what comes next, a resume releases that hold, an abort ends the
# session (in learn: once the commit in progress is done), a failed job ends it, and an attempt
# prepared early is kept.
_ANY: list[tuple[Event, Handler]] = [(_E.ANSWER, _M._on_stray_answer), (_E.ABORT, _M._on_abort),
                                     (_E.PAUSE, _M._on_hold), (_E.RESUME, _M._on_release),
                                     (_E.FAIL, _M._on_fail), (_E.PLANNED, _M._on_planned)]
_HANDLED = {(r[0], r[1]) for r in ROWS}
for _event, _handler in _ANY:
    for _s in State:
        if (_s, _event) not in _HANDLED:
            _to = _S.END if _event is _E.FAIL or (_event is _E.ABORT and _s not in (_S.LEARN, _S.END)) else _s
            ROWS.append((_s, _event, _to, _handler))
TABLE: Table[State, Event] = Table([r[:3] for r in ROWS], initial=State.IDLE, final=(State.END,))
HANDLERS: dict[tuple[State, Event], Handler] = {(r[0], r[1]): r[3] for r in ROWS}
