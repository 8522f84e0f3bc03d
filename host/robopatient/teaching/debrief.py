"""The debrief of one exam, computed from its frames: coverage, order, force, pain, answer, score.

A region counts as examined lightly when the hand spent `dwell_s` in it (summed) with a force
from `touch_min_n` to `light_max_n`; deeply with at least `deep_min_n`. The tender area is
"examined last" when, in each band where it was examined, it was reached after every other
region examined in that band (TEACHING.md: start away from the painful area, palpate it last);
None when the case has no tender area or every region is tender. The score (0..100) is the
weighted mean of: light coverage, deep coverage, order, force (1 within the safe limit, falling
linearly to 0 at `excess_zero_s` above it) and the answer (weights in `teaching.score_*`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robopatient.config import TeachingConfig
from robopatient.teaching.abdomen import REGION_TITLES, REGIONS
from robopatient.teaching.cases import Case

MAX_GAP_S = 0.1  # a longer gap between frames (link lost) does not count as time in a region


@dataclass
class ExamFrames:
    t_s: np.ndarray  # since the exam began
    force_n: np.ndarray
    cop_mm: np.ndarray  # (n, 2)
    region: np.ndarray  # index into REGIONS, -1 off
    pain: np.ndarray

    @staticmethod
    def empty() -> "ExamFrames":
        return ExamFrames(np.empty(0), np.empty(0), np.empty((0, 2)), np.empty(0, dtype=np.int64), np.empty(0))


def frame_durations(t: np.ndarray, t_before: float | None = None) -> np.ndarray:
    """Time each frame stands for (since the frame before it, `t_before` for the first; the
    very first frame counts 0), gaps capped at MAX_GAP_S. The same for the live coverage and
    the debrief, so they agree."""
    if len(t) == 0:
        return np.empty(0)
    return np.minimum(np.diff(t, prepend=t[0] if t_before is None else t_before), MAX_GAP_S)


def first_examined(t: np.ndarray, region: np.ndarray, in_band: np.ndarray, dwell_s: float) -> dict[int, float]:
    """Region index -> time at which its dwell in the band reached dwell_s."""
    dt = frame_durations(t)
    out = {}
    for r in range(len(REGIONS)):
        mask = in_band & (region == r)
        if not mask.any():
            continue
        cum = np.cumsum(np.where(mask, dt, 0.0))
        hit = np.flatnonzero(mask & (cum >= dwell_s - 1e-9))
        if len(hit):
            out[r] = float(t[hit[0]])
    return out


def bands(frames: ExamFrames, c: TeachingConfig) -> tuple[dict[int, float], dict[int, float]]:
    f = frames.force_n
    light = first_examined(frames.t_s, frames.region, (f >= c.touch_min_n) & (f <= c.light_max_n), c.dwell_s)
    deep = first_examined(frames.t_s, frames.region, f >= c.deep_min_n, c.dwell_s)
    return light, deep


def tender_last(tender: tuple[str, ...], light: dict[int, float], deep: dict[int, float]) -> bool | None:
    idx = {REGIONS.index(r) for r in tender}
    if not idx or len(idx) == len(REGIONS):
        return None
    examined = False
    for firsts in (light, deep):
        t_tender = [t for r, t in firsts.items() if r in idx]
        t_other = [t for r, t in firsts.items() if r not in idx]
        if t_tender:
            examined = True
            if t_other and min(t_tender) < max(t_other):
                return False
    return examined


def _downsample(rows: np.ndarray, points: int) -> list[list[float]]:
    if len(rows) > points:
        rows = rows[np.linspace(0, len(rows) - 1, points).round().astype(int)]
    return np.round(rows, 3).tolist()


@dataclass(frozen=True)
class Debrief:
    case: str
    case_title: str
    coverage: dict[str, Any]
    tender_regions: list[str]
    tender_examined_last: bool | None
    max_force_n: float
    time_above_limit_s: float
    pain_events: list[dict[str, Any]]
    pain_summary: dict[str, Any]  # count, peak, by_region (where the hand was: count)
    answer: dict[str, Any]
    duration_s: float
    score: float
    score_parts: dict[str, float]
    checklist: list[dict[str, Any]]
    path: list[list[float]]
    force: list[list[float]]
    bands: dict[str, float]
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "extra"}
        d.update(self.extra)
        return d

    def summary_text(self) -> str:
        cov = self.coverage
        lines = [f"Case: {self.case_title} ({self.case})   score {self.score:.0f}/100   "
                 f"duration {self.duration_s:.1f} s",
                 f"Light palpation: {len(cov['light'])}/9 regions; deep: {len(cov['deep'])}/9 "
                 f"(coverage {cov['fraction']:.0%})",
                 f"Maximum force {self.max_force_n:.1f} N; {self.time_above_limit_s:.1f} s above "
                 f"{self.bands['safe_limit_n']:g} N",
                 f"Pain events: {self.pain_summary['count']}"
                 + (f", peak {self.pain_summary['peak']:.0f}, at " + ", ".join(
                     f"{REGION_TITLES[r]} x{n}" for r, n in self.pain_summary["by_region"].items())
                    if self.pain_events else "")]
        a = self.answer
        named = "not answered" if not a["answered"] else (REGION_TITLES.get(a["named"], "no tenderness")
                                                            if a["named"] else "no tenderness")
        lines.append(f"Named: {named} -> {'correct' if a['correct'] else 'not correct'}; tender: "
                     + (", ".join(REGION_TITLES[r] for r in self.tender_regions) or "none"))
        for item in self.checklist:
            lines.append(f"  [{'x' if item['passed'] else ' '}] {item['item']}"
                         + ("" if item["passed"] else f" - {item['tip']}"))
        return "\n".join(lines)


def compute_debrief(case: Case, frames: ExamFrames, pain_events: list[dict[str, Any]], *, answered: bool,
                    named: str | None, config: TeachingConfig, duration_s: float | None = None) -> Debrief:
    c = config
    light, deep = bands(frames, c)
    light_names = [REGIONS[r] for r in sorted(light, key=lambda r: light[r])]
    deep_names = [REGIONS[r] for r in sorted(deep, key=lambda r: deep[r])]
    fraction = (len(light) + len(deep)) / (2 * len(REGIONS))
    tender = case.tender_regions
    order = tender_last(tender, light, deep)
    f = frames.force_n
    max_force = float(f.max()) if len(f) else 0.0
    above = float(frame_durations(frames.t_s)[f > c.safe_limit_n].sum()) if len(f) else 0.0
    correct = answered and ((named is None) if not tender else (named in tender))
    if duration_s is None:
        duration_s = float(frames.t_s[-1] - frames.t_s[0]) if len(frames.t_s) else 0.0
    parts = {"light": len(light) / len(REGIONS), "deep": len(deep) / len(REGIONS),
             "order": 1.0 if order is None else float(order),
             "force": max(0.0, 1.0 - above / c.excess_zero_s), "answer": float(correct)}
    weights = {"light": c.score_light, "deep": c.score_deep, "order": c.score_order, "force": c.score_force,
               "answer": c.score_answer}
    total_w = sum(weights.values()) or 1.0
    score = 100.0 * sum(weights[k] * parts[k] for k in parts) / total_w
    missing_light = [REGION_TITLES[r] for r in REGIONS if r not in light_names]
    missing_deep = [REGION_TITLES[r] for r in REGIONS if r not in deep_names]
    checklist = [
        {"item": "All regions palpated lightly", "passed": not missing_light,
         "tip": "Also palpate lightly: " + ", ".join(missing_light) if missing_light else ""},
        {"item": "All regions palpated deeply", "passed": not missing_deep,
         "tip": "Also palpate deeply: " + ", ".join(missing_deep) if missing_deep else ""},
        {"item": "Tender area examined last", "passed": order is not False,
         "tip": "" if order is not False else "Start away from the painful area and examine it last"},
        {"item": "Force within the safe limit", "passed": above == 0.0,
         "tip": "" if above == 0.0 else f"{above:.1f} s above {c.safe_limit_n:g} N (maximum "
                                        f"{max_force:.0f} N): press no harder than needed"},
        {"item": "Tender region named", "passed": bool(correct),
         "tip": "" if correct else ("The tender area: " + (", ".join(REGION_TITLES[r] for r in tender) or
                                                          "none (a normal abdomen)"))},
    ]
    touching = f >= c.touch_min_n
    path_rows = np.column_stack([frames.t_s, frames.cop_mm])[touching & np.isfinite(frames.cop_mm).all(axis=1)]
    return Debrief(
        case=case.name, case_title=case.title,
        coverage={"light": light_names, "deep": deep_names, "fraction": round(fraction, 4)},
        tender_regions=list(tender), tender_examined_last=order, max_force_n=round(max_force, 3),
        time_above_limit_s=round(above, 3), pain_events=pain_events,
        pain_summary={"count": len(pain_events), "peak": max((e["pain"] for e in pain_events), default=0.0),
                      "by_region": {r: sum(e["region"] == r for e in pain_events)
                                    for r in REGIONS if any(e["region"] == r for e in pain_events)}},
        answer={"named": named, "answered": answered, "correct": bool(correct)},
        duration_s=round(float(duration_s), 3), score=round(score, 2),
        score_parts={k: round(v, 4) for k, v in parts.items()}, checklist=checklist,
        path=_downsample(path_rows, c.debrief_points),
        force=_downsample(np.column_stack([frames.t_s, f]), c.debrief_points),
        bands={"touch_min_n": c.touch_min_n, "light_max_n": c.light_max_n, "deep_min_n": c.deep_min_n,
               "safe_limit_n": c.safe_limit_n})
