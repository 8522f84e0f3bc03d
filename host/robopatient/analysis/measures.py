"""Per-trial numbers from a force trace, and the flat per-trial table the analysis works on.

Definitions: a trial's maximum force is over its whole trace; it reached the target
when any sample is >= the target; the trigger time is the time of the first such sample,
counted from the trace's first sample (when the reference code played the sound, give or take
its 200-sample check). The resting level is the median over the first `rest_window_s`: before
contact it sits on the floor (1.00 N); well above it means contact at the start or a bad tare.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robopatient.analysis.loading import AGREE, NO_ANSWER, Session
from robopatient.reference_format import Trace


@dataclass(frozen=True)
class TraceMeasures:
    n_samples: int
    duration_s: float
    max_force_n: float
    min_force_n: float
    resting_n: float
    reached: bool
    trigger_time_s: float  # nan when the target was never reached


def measure_trace(trace: Trace, target_n: float, rest_window_s: float) -> TraceMeasures:
    t, f = trace.time_s, trace.force_n
    t0 = float(t[0])
    hits = np.flatnonzero(f >= target_n)
    rest = f[t < t0 + rest_window_s]
    return TraceMeasures(
        n_samples=int(f.size),
        duration_s=float(t[-1] - t0),
        max_force_n=float(f.max()),
        min_force_n=float(f.min()),
        resting_n=float(np.median(rest if rest.size else f[:1])),
        reached=bool(hits.size),
        trigger_time_s=float(t[hits[0]] - t0) if hits.size else math.nan,
    )


@dataclass(frozen=True)
class AnalysedTrial:
    """One row of the analysis: a trial with its session and its trace measures."""

    session: str
    participant: str
    voice: str
    pilot: bool
    index: int  # 0-based position in the session, in trial order
    trial: int
    target_n: float
    track: int
    amplitude: float
    pitch: float
    choice: str
    has_trace: bool
    n_samples: int
    duration_s: float
    max_force_n: float
    min_force_n: float
    resting_n: float
    reached: bool | None  # None when the trace is missing (loaded with strict=False)
    trigger_time_s: float


_NO_TRACE = TraceMeasures(0, math.nan, math.nan, math.nan, math.nan, False, math.nan)


def trial_records(sessions: list[Session], rest_window_s: float) -> list[AnalysedTrial]:
    out = []
    for s in sessions:
        for i, tr in enumerate(s.trials):
            m = _NO_TRACE if tr.trace is None else measure_trace(tr.trace, tr.target_n,
                                                                  rest_window_s)
            out.append(AnalysedTrial(
                s.id, s.participant, s.voice, s.pilot, i, tr.trial, tr.target_n, tr.track,
                tr.amplitude, tr.pitch, tr.choice, tr.trace is not None, m.n_samples,
                m.duration_s, m.max_force_n, m.min_force_n, m.resting_n,
                m.reached if tr.trace is not None else None, m.trigger_time_s))
    return out


def cumulative_agree(choices: Sequence[str | None]) -> np.ndarray:
    """P(Agree) after each trial: Agrees so far / answered so far (nan before the first answer)."""
    agree = np.cumsum([c == AGREE for c in choices], dtype=float)
    answered = np.cumsum([c != NO_ANSWER for c in choices], dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(answered > 0, agree / np.maximum(answered, 1), np.nan)
