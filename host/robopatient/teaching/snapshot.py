"""What a display sees of an exam at one instant: `ExamSnapshot`, built by the pure `build_snapshot`.

The engine publishes one snapshot per iteration; the UI polls the latest at display rate. The
snapshot is immutable, so any thread may read it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robopatient.blocks import SourceStatus
from robopatient.teaching.abdomen import REGIONS, AbdomenMap
from robopatient.teaching.cases import Case
from robopatient.teaching.debrief import Debrief
from robopatient.teaching.machine import ExamState


@dataclass(frozen=True)
class ExamSnapshot:
    state: ExamState
    t_s: float
    force_n: float
    pain: float  # smoothed as the face shows it
    cop_mm: tuple[float, float] | None
    body_uv: tuple[float, float] | None
    region: str | None
    covered_light: frozenset[str]
    covered_deep: frozenset[str]
    level: str | None  # the highest level latched (sounded and not yet re-armed)
    caption: str  # what the patient just did or said (caught the breath, coughed, pointed), or ""
    caption_t_s: float  # exam time of that caption
    pointing: tuple[str, ...]  # where the patient pointed when asked (regions), () before asking
    case_name: str
    case_title: str
    mode: str
    link: str
    link_message: str
    taring: bool
    folder: str
    error: str
    debrief: Debrief | None


def build_snapshot(*, state: ExamState, t_s: float, force_n: float, pos: tuple[float, float] | None,
                   region: int | None, pain: float, abdomen: AbdomenMap, covered: tuple[set[str], set[str]],
                   latched: np.ndarray, level_names: tuple[str, ...], case: Case, mode: str, status: SourceStatus,
                   taring: bool, folder: str, error: str, debrief: Debrief | None,
                   caption: tuple[str, float] = ("", 0.0), pointing: tuple[str, ...] = ()) -> ExamSnapshot:
    """The snapshot of the engine's latest frame (force, centre of pressure, region index) and state."""
    high = np.flatnonzero(latched)
    return ExamSnapshot(
        state=state, t_s=t_s, force_n=force_n, pain=pain, cop_mm=pos,
        body_uv=abdomen.to_body(*pos) if pos is not None else None,
        region=REGIONS[region] if region is not None and region >= 0 else None,
        covered_light=frozenset(covered[0]), covered_deep=frozenset(covered[1]),
        level=level_names[high[-1]] if len(high) else None, caption=caption[0], caption_t_s=caption[1],
        pointing=pointing,
        case_name=case.name, case_title=case.title, mode=mode, link=status.state.value,
        link_message=status.message, taring=taring, folder=folder, error=error, debrief=debrief)
