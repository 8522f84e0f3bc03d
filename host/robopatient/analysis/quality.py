"""Data-quality warnings: what a researcher should look at before trusting the numbers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robopatient.analysis.loading import NO_ANSWER, Session
from robopatient.analysis.measures import AnalysedTrial
from robopatient.config import AnalysisConfig

MOSTLY_MISSING = "mostly-missing-answers"
FLAT = "flat-trace"
SHORT = "short-trace"
RESTING = "resting-above-floor"
NEVER_AT_FLOOR = "never-at-floor"
ANSWER_WITHOUT_SOUND = "answer-without-sound"
UNREADABLE = "unreadable-trace"
NON_FINITE = "non-finite-value"
SKIPPED_FOLDER = "skipped-folder"


@dataclass(frozen=True)
class QualityWarning:
    kind: str
    session: str
    trials: tuple[int, ...]
    message: str


def _trial_list(trials: list[int]) -> str:
    shown = ", ".join(map(str, trials[:12]))
    return shown + (f" and {len(trials) - 12} more" if len(trials) > 12 else "")


def session_warnings(session: Session, records: list[AnalysedTrial], cfg: AnalysisConfig,
                     floor_n: float) -> list[QualityWarning]:
    """Warnings for one session; `records` are that session's rows, in trial order."""
    out: list[QualityWarning] = []
    sid, n = session.id, len(records)

    def add(kind: str, trials: list[int], text: str) -> None:
        if trials:
            out.append(QualityWarning(kind, sid, tuple(trials),
                                      f"{sid}: {text} (trial {_trial_list(trials)})"))

    missing = [r.trial for r in records if r.choice == NO_ANSWER]
    if n and len(missing) / n > cfg.mostly_missing_fraction:
        add(MOSTLY_MISSING, missing, f"{len(missing)} of {n} answers are missing")
    traced = [r for r in records if r.has_trace]
    level = floor_n + cfg.floor_tolerance_n
    add(FLAT, [r.trial for r in traced if r.max_force_n < level],
        f"trace never leaves the floor (maximum < {level:g} N)")
    if traced:
        typical = float(np.median([r.n_samples for r in traced]))
        add(SHORT, [r.trial for r in traced if r.n_samples < cfg.short_trace_fraction * typical],
            f"trace shorter than {cfg.short_trace_fraction:.0%} of the session's median "
            f"length ({typical:g} samples)")
    # Above the floor at the start but back on it later: contact when recording began, not a
    # tare offset (that would keep the whole trace off the floor: NEVER_AT_FLOOR).
    resting = [r.trial for r in traced if r.resting_n > level >= r.min_force_n]
    add(RESTING, resting, f"{len(resting)} of {len(traced)} traces start above the floor "
                          f"(median of the first {cfg.rest_window_s:g} s > {level:g} N) and come "
                          "back to it later: already in contact when recording began")
    add(NEVER_AT_FLOOR, [r.trial for r in traced if r.min_force_n > level],
        f"trace never comes down to the floor (minimum > {level:g} N): a tare offset is likely")
    add(ANSWER_WITHOUT_SOUND, [r.trial for r in traced if not r.reached and r.choice != NO_ANSWER],
        "answered although the force never reached the target, so no sound should have played")
    for text in session.load_warnings:
        out.append(QualityWarning(UNREADABLE, sid, (), f"{sid}: {text}"))
    for text in session.excluded:
        out.append(QualityWarning(NON_FINITE, sid, (), f"{sid}: {text}"))
    return out
