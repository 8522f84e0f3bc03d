"""What the participant window shows, as plain data, and how a session snapshot becomes it.

The window paints a `ParticipantView` and nothing else, so every screen can be rendered from a
hand-made view in tests and from the engine's `SessionSnapshot` in the kiosk (`participant_view`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from robopatient.answers import Answer

# Prompts per engine state; the texts are what the participant reads.
PROMPTS = {
    "idle": ("Welcome", "The session will start soon"),
    "tare": ("Calibration", "Please do not touch the abdomen"),
    "familiarisation": ("Practice", "Practice trials: press until you hear the sound"),
    "ready": ("Ready", ""),
    "palpate": ("Palpate", "Press until you hear the sound"),
    "trigger": ("Palpate", "Press until you hear the sound"),
    "select": ("Select", "Did the response fit your palpation?"),
    "learn": ("Select", ""),
    "break": ("Break", "Please relax"),
    "voice_switch": ("Break", "A new voice comes next"),
    "paused": ("Paused", "Please wait"),
    "end": ("Thank you", "The session is complete"),
}
ANSWER_TEXT = {Answer.AGREE: "Agree", Answer.DISAGREE: "Disagree", Answer.NONE: "No answer"}


@dataclass(frozen=True)
class MappingLine:
    """One row of the learned force-to-sound mapping, as shown at the end."""

    force_n: float
    amplitude: float
    pitch: float
    p_agree: float = math.nan
    voice: str = ""  # set when a session had several voices


@dataclass(frozen=True)
class ParticipantView:
    state: str = "idle"  # the engine state (keys of PROMPTS)
    prompt: str = ""  # big text; empty: the state's default prompt
    detail: str = ""  # the line under the prompt; empty: the state's default
    trial_text: str = ""  # e.g. "Trial 12 / 120"
    force_n: float = 0.0  # filtered force (bar length, face intensity)
    target_n: float | None = None  # bar marker; None: no target shown
    reached: bool = False  # the bar turns red once the target was reached this trial
    countdown_s: float | None = None  # decision window or break time left
    answer: Answer | None = None  # the answer given this trial (None: none yet)
    banner: str = ""  # e.g. the board is unplugged; empty: none
    mapping: tuple[MappingLine, ...] = field(default_factory=tuple)  # shown at the end

    @property
    def accepts_answer(self) -> bool:
        return self.state == "select" and self.answer is None

    def texts(self) -> tuple[str, str]:
        """(prompt, detail) actually shown."""
        prompt, detail = PROMPTS.get(self.state, (self.state.replace("_", " ").title(), ""))
        if self.answer is not None and self.state in ("select", "learn"):
            prompt, detail = ANSWER_TEXT.get(self.answer, self.answer), "Thank you"
        prompt, detail = self.prompt or prompt, self.detail or detail
        if self.countdown_s is not None and self.state in ("break", "voice_switch", "tare"):
            detail = f"{detail}   {format_countdown(self.countdown_s)}".strip()
        return prompt, detail


def format_countdown(seconds: float) -> str:
    s = max(0, int(math.ceil(seconds)))
    return f"{s // 60}:{s % 60:02d}"


def mapping_lines(rows: Any, voice: str = "") -> tuple[MappingLine, ...]:
    """learning.MappingRow (force_n, amplitude, pitch, p_agree_est) -> MappingLine."""
    return tuple(MappingLine(float(r.force_n), float(r.amplitude), float(r.pitch),
                             float(getattr(r, "p_agree_est", math.nan)), voice) for r in (rows or ()))


def mapping_title(ended: bool, agrees_in_window: int, prior_label: str = "", agent: str = "") -> str:
    """The operator's heading over the learned mapping; it names the agent that learned it and
    says when the agent did not start from scratch (the mapping then carries earlier
    participants' answers too)."""
    title = "End of session" if ended else f"Stop rule met ({agrees_in_window} Agree in the window)"
    title += f", agent {agent}" if agent else ""
    return f"{title}; the agent started from a {prior_label}" if prior_label else title


def participant_view(snap: Any, banner: str = "") -> ParticipantView:
    """The participant's view of an engine `SessionSnapshot` (robopatient.session.snapshot)."""
    state = snap.state
    trial_text = ""
    if snap.trial and snap.trials_in_phase:
        kind = "Practice" if snap.familiarisation else "Trial"
        trial_text = f"{kind} {snap.trial} / {snap.trials_in_phase}"
    shows_target = state in ("ready", "palpate", "trigger", "select", "learn")
    target = snap.target_n if shows_target and snap.target_n is not None and math.isfinite(snap.target_n) else None
    force = snap.force_n if math.isfinite(snap.force_n) else 0.0
    return ParticipantView(
        state=state,
        prompt="" if state in PROMPTS else snap.prompt,
        detail=snap.paused_reason.capitalize() if state == "paused" and snap.paused_reason else "",
        trial_text=trial_text,
        force_n=force,
        target_n=target,
        reached=bool(snap.reached) and shows_target,
        countdown_s=snap.countdown_s,
        answer=snap.answer if state in ("select", "learn") else None,
        banner=banner,
        mapping=mapping_lines(snap.mapping) if state == "end" else (),
    )
