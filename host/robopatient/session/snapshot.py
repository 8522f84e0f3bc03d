"""What a display sees of a session at one instant: `SessionSnapshot`, built by a pure function.

The engine publishes one snapshot per iteration; the UI polls the latest at display rate. The
snapshot is immutable (its `policy` array is read-only), so any thread may read it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Protocol

import numpy as np

from robopatient.answers import Answer
from robopatient.blocks import SourceStatus
from robopatient.config import SessionConfig
from robopatient.session.machine import PROMPTS, Machine, State


class StopRuleView(Protocol):
    """What a snapshot shows of a voice's stop rule (learning.StopRule)."""

    @property
    def met(self) -> bool: ...

    @property
    def agrees_in_window(self) -> int: ...


@dataclass(frozen=True)
class SessionSnapshot:
    """What a display needs, at one instant. Immutable; `policy` is a read-only array."""

    t: float
    state: State  # a str enum: JSON and text show its value ("select")
    prompt: str
    voice: str
    voice_index: int
    n_voices: int
    seq: int  # 1-based position of the current (or next) trial in the session; 0 at the end
    total: int  # planned trials
    trial: int  # within the voice's familiarisation or main trials
    trials_in_phase: int
    familiarisation: bool
    block: int
    target_n: float
    track: int
    force_n: float  # latest filtered total
    reached: bool  # the target was reached this trial: the bar is red
    countdown_s: float | None  # time left in a timed state
    answer: Answer | None  # this trial's counted answer so far (None: none yet)
    last_answer: Answer | None  # the previous judged trial's (None before the first)
    completed: int  # committed valid trials
    stop_rule_met: bool  # for the current voice
    agrees_in_window: int
    forces_n: tuple[float, ...]
    policy: np.ndarray | None  # [force][amplitude][pitch] probabilities of the current voice's agent
    mapping: tuple[Any, ...]  # learning.MappingRow per force
    link: str  # LinkState value
    link_message: str
    paused_reason: str
    aborted: bool
    error: str
    folder: str


@dataclass(frozen=True)
class LearningView:
    """Learning state shown in snapshots, replaced whole by the engine's worker."""

    voice: str = ""
    policy: np.ndarray | None = None
    mapping: tuple[Any, ...] = ()


def build_snapshot(now: float, m: Machine, view: LearningView, stop_rules: Mapping[str, StopRuleView],
                   status: SourceStatus, c: SessionConfig, n_voices: int, completed: int,
                   folder: str) -> SessionSnapshot:
    """The snapshot of machine `m` at host time `now`, with the learning view and link status."""
    trial = m.current if m.state != State.END else None
    rec = m.record
    rule_voice = trial.voice if trial else view.voice
    rule = stop_rules.get(rule_voice)
    n_in_phase = 0
    if trial is not None:
        n_in_phase = c.familiarisation_trials if trial.familiarisation else c.trials_per_voice
    return SessionSnapshot(
        t=now, state=m.state, prompt=PROMPTS[m.state], voice=trial.voice if trial else "",
        voice_index=trial.voice_index if trial else n_voices - 1, n_voices=n_voices,
        seq=trial.seq if trial else 0, total=len(m.plan), trial=trial.trial if trial else 0,
        trials_in_phase=n_in_phase, familiarisation=bool(trial and trial.familiarisation),
        block=trial.block if trial else 0, target_n=trial.target_n if trial else float("nan"),
        track=trial.track if trial else 0, force_n=m.force_n,
        reached=bool(rec is not None and rec.crossing is not None),
        countdown_s=None if m.deadline is None else max(0.0, m.deadline - now),
        answer=rec.answer.value if rec is not None and rec.answer is not None else None,
        last_answer=m.last_answer, completed=completed,
        stop_rule_met=bool(rule and rule.met), agrees_in_window=rule.agrees_in_window if rule else 0,
        forces_n=tuple(c.targets_n),
        policy=view.policy if view.voice == rule_voice else None,
        mapping=view.mapping if view.voice == rule_voice else (),
        link=status.state.value, link_message=status.message, paused_reason=m.paused_reason,
        aborted=m.aborted, error=m.error, folder=folder)
